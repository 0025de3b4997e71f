#!/usr/bin/env bash
# `flowscene accuracy` writes accuracy.json with the documented rows and a plot,
# and its numbers behave as the methods' orders say. Usage: accuracy.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
"$flowscene" accuracy --seeds 32 --out "$work" >/dev/null
test -s "$work/accuracy.svg"
grep -q "<svg" "$work/accuracy.svg"
"$python" - "$work/accuracy.json" <<'PY'
import json, math, sys
report = json.load(open(sys.argv[1]))
rows = report["rows"]
keys = {"field", "integrator", "setting", "max_error", "mean_error", "evaluations", "seconds"}
assert all(keys <= set(r) for r in rows), "missing keys"
assert {r["field"] for r in rows} == {"rotation", "helix", "abc", "abc (analytic)", "tornado"}
assert {r["integrator"] for r in rows} == {"euler", "rk4", "dopri5", "dopri5 (no face stops)", "cellface"}
assert all(math.isfinite(r["max_error"]) and r["max_error"] >= r["mean_error"] >= 0 for r in rows)
def errors(field, method):
    return [r["max_error"] for r in rows if r["field"] == field and r["integrator"] == method]
# RK4 on exact circles: each halving of h divides the error by ~16 (at least 8 here).
rk4 = errors("rotation", "rk4")
assert all(a / b > 8 for a, b in zip(rk4[1:4], rk4[2:5])), rk4
# Euler is first order: halving h roughly halves the error on the helix.
eu = errors("helix", "euler")
assert all(1.5 < a / b < 2.5 for a, b in zip(eu, eu[1:])), eu
# dopri5 meets tighter tolerances with smaller errors on the exact fields.
d5 = errors("helix", "dopri5")
assert d5[-1] < 1e-8 and d5[0] > d5[-1] * 1e4, d5
# On ABC's formula (smooth everywhere) RK4 is fourth order: halving h divides the
# error by ~16 (more than 10 here) until the reference's own error shows.
rk4 = errors("abc (analytic)", "rk4")
assert all(a / b > 10 for a, b in zip(rk4[1:5], rk4[2:5])), rk4
# Fifth order pays there: at rtol 1e-8, dopri5 needs less than half of RK4's
# evaluations for the same max error (0.19 measured with 256 curves).
cmp = [c for c in report["comparisons"]
       if c["field"] == "abc (analytic)" and c["dopri5"] == "dopri5 rtol=1e-08" and c["metric"] == "max_error"]
assert len(cmp) == 1 and 0 < cmp[0]["ratio_dopri5_over_rk4"] < 0.5, cmp
print("accuracy rows:", len(rows))
PY
