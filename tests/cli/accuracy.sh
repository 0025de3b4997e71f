#!/usr/bin/env bash
# `flowscene accuracy` writes accuracy.json with the documented rows and a plot,
# and its numbers behave as the methods' orders say. Usage: accuracy.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
"$flowscene" accuracy --seeds 8 --out "$work" >/dev/null
test -s "$work/accuracy.svg"
grep -q "<svg" "$work/accuracy.svg"
"$python" - "$work/accuracy.json" <<'PY'
import json, math, sys
rows = json.load(open(sys.argv[1]))["rows"]
keys = {"field", "integrator", "setting", "max_error", "mean_error", "evaluations", "seconds"}
assert all(keys <= set(r) for r in rows), "missing keys"
assert {r["field"] for r in rows} == {"rotation", "helix", "abc", "tornado"}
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
print("accuracy rows:", len(rows))
PY
