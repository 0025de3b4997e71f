#!/usr/bin/env bash
# `sample` prints the interpolated vector; `trace` writes CSV and a report whose
# counts agree with the CSV. Usage: sample_and_trace.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work" && mkdir -p "$work"

# Rigid rotation about z through (0.5, 0.5): v(0.8, 0.5, z) = (0, 0.3, 0); the field
# is linear, so trilinear interpolation reproduces it to float rounding.
out=$("$flowscene" sample 'builtin:rotation?res=17' 0.8 0.5 0.25)
"$python" - "$out" <<'PY'
import sys
v = [float(t) for t in sys.argv[1].split()]
assert len(v) == 3 and abs(v[0]) < 1e-6 and abs(v[1] - 0.3) < 1e-6 and abs(v[2]) < 1e-6, v
PY

"$flowscene" trace 'builtin:tornado?res=32' --random 25:9 --step 0.01 --max-steps 300 \
  --out "$work/curves.csv" --report "$work/report.json"
"$python" - "$work/curves.csv" "$work/report.json" <<'PY'
import csv, json, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
report = json.load(open(sys.argv[2]))
assert list(rows[0].keys()) == ["curve", "x", "y", "z", "arclength", "speed"], rows[0].keys()
assert report["curves"] == 25 and report["points"] == len(rows), report
assert sum(report["termination"].values()) == 25, report["termination"]
for key in ("curves", "points", "steps", "rejected_steps", "evaluations", "seconds", "threads", "termination"):
    assert key in report, key
assert all(math.isfinite(float(r[k])) for r in rows for k in ("x", "y", "z", "arclength", "speed"))
assert all(0 <= float(r[k]) <= 1 for r in rows for k in ("x", "y", "z"))
print(f"trace: {report['curves']} curves, {report['points']} points, termination {report['termination']}")
PY
