#!/usr/bin/env bash
# A transparent background in every renderer: RGBA images whose alpha is 0 where
# only the background shows, 1 behind a tube and the colour bar, in between
# through a volume; the three agree (premultiplied colour and alpha) against the
# reference. Usage: transparent.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
mkdir -p "$work"
cat > "$work/transparent.toml" <<'TOML'
name = "transparent"
field = "builtin:tornado?res=48"
[streamlines.s]
seeding = "random"
count = 12
rng_seed = 3
box_min = [0.3, 0.3, 0.1]
box_max = [0.7, 0.7, 0.5]
step = 0.005
max_steps = 200
[[looks]]
type = "tube"
streamlines = "s"
radius = 0.008
color_by = "speed"
[[looks]]
type = "scalar_volume"
quantity = "vorticity_magnitude"
voxel_size = 0.02
colormap = "magma"
emission = 4.0
absorption = 4.0
color_bar = true
[render]
transparent = true
background = [0.2, 0.3, 0.4]
TOML
"$flowscene" render "$work/transparent.toml" --validation --size 160x120 --out "$work/out" >/dev/null 2>&1
PYTHONPATH="$here" "$python" - "$work/out" <<'PY'
import json, os, sys
from known_points import read_png
out = sys.argv[1]
report = json.load(open(os.path.join(out, "report.json")))
for backend in ("blender", "povray"):
    r = report["renderers"][backend]
    assert "error" not in r, r
    assert r["psnr_vs_reference"] >= 35, (backend, r["psnr_vs_reference"])
for backend in ("reference", "blender", "povray"):
    _, _, alpha = read_png(os.path.join(out, backend + ".png"), channel=3)
    corner = max(alpha[y][x] for y in range(3) for x in range(3))
    assert corner == 0, (backend, "corner alpha", corner)
    bar = alpha[60][138]  # on the colour bar at the right (x from 135, the bar its first quarter)
    assert bar == 1, (backend, "colour bar alpha", bar)
    partial = sum(1 for row in alpha for a in row if 0.05 < a < 0.95)
    assert partial > 100, (backend, "no partly covered pixels (the volume)", partial)
    print(backend, "alpha ok:", partial, "partly covered pixels")
print("transparent: ok", {b: round(report["renderers"][b]["psnr_vs_reference"], 1) for b in ("blender", "povray")})
PY
