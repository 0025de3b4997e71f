#!/usr/bin/env bash
# `flowscene accuracy --render`: the reference caster's image error against its
# converged image (step 1/32 voxel) falls as the ray-march step shrinks, from 2
# voxels to 1/8, and the sweep writes its table and plot; for a scalar volume and
# for a trace volume, whose step the sweep sets too.
# Usage: accuracy_render.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
mkdir -p "$work"
cat > "$work/volume.toml" <<'TOML'
name = "step_sweep"
field = "builtin:tornado?res=32"
[[looks]]
type = "scalar_volume"
quantity = "vorticity_magnitude"
voxel_size = 0.03125
colormap = "magma"
emission = 4.0
absorption = 4.0
[render]
samples = 1
TOML
cat > "$work/trace.toml" <<'TOML'
name = "trace_step_sweep"
field = "builtin:tornado?res=32&time=0"
[streamlines.even]
seeding = "evenly"
d_sep = 0.08
integrator = "rk4"
step = 0.01
[[looks]]
type = "trace_volume"
streamlines = "even"
voxel_size = 0.015625
radius = 0.03
appearance = "strokes"
emission = 20
absorption = 20
[camera]
position = [2.1, -1.6, 1.5]
look_at = [0.5, 0.5, 0.45]
fov = 38
[render]
samples = 1
TOML
for scene in volume trace; do
"$flowscene" accuracy --render "$work/$scene.toml" --size 64x48 --out "$work/out_$scene" >/dev/null 2>&1
"$python" - "$work/out_$scene" <<'PY'
import json, os, sys
out = sys.argv[1]
j = json.load(open(os.path.join(out, "accuracy_render.json")))
rows = [r for r in j["rows"] if r["renderer"] == "reference"]
steps = [r["value"] for r in rows]
assert steps == [2, 1, 0.5, 0.25, 0.125, 0.03125], steps
errors = [r["rmse"] for r in rows]
assert errors[-1] == 0, errors  # the converged image against itself
for coarse, fine in zip(errors[:-2], errors[1:-1]):
    assert fine <= coarse * 1.05, errors  # a finer step is never clearly worse
assert errors[0] > 4 * errors[4] > 0, errors  # 16x finer: clearly better
assert all(r["seconds"] > 0 for r in rows), rows
assert os.path.getsize(os.path.join(out, "accuracy_render.svg")) > 500
print("accuracy --render: ok", j["scene"], ["%.2e" % e for e in errors])
PY
done
