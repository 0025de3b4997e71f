#!/usr/bin/env bash
# render.print_inverted (seed 002's figures for paper): the finished picture is
# the ordinary one with every stored colour value v replaced by 1 - v (8-bit:
# 255 - v), so a dark background prints white.
# Usage: print_inverted.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
here=$(cd "$(dirname "$0")/../render" && pwd)
rm -rf "$work"
mkdir -p "$work"
scene='name = "print"
field = "builtin:tornado?res=32"
[[looks]]
type = "scalar_volume"
quantity = "vorticity_magnitude"
voxel_size = 0.03125
colormap = "magma"
color_bar = true
[render]
width = 80
height = 60
samples = 4
background = [0.02, 0.02, 0.03]'
printf '%s\n' "$scene" > "$work/screen.toml"
printf '%s\nprint_inverted = true\n' "$scene" > "$work/paper.toml"
"$flowscene" render "$work/screen.toml" --backends reference --out "$work/screen" >/dev/null 2>&1
"$flowscene" render "$work/paper.toml" --backends reference --out "$work/paper" >/dev/null 2>&1
PYTHONPATH="$here" "$python" - "$work" <<'PY'
import os, sys
from known_points import read_png
work = sys.argv[1]
for channel in (0, 1, 2):
    _, _, screen = read_png(os.path.join(work, "screen", "reference.png"), channel=channel)
    _, _, paper = read_png(os.path.join(work, "paper", "reference.png"), channel=channel)
    worst = max(abs(p - (1 - s)) for rs, rp in zip(screen, paper) for s, p in zip(rs, rp))
    assert worst < 0.5 / 255, (channel, worst)
assert paper[0][0] > 0.75, paper[0][0]  # the dark background (sRGB 0.15-0.19) prints light
print("print_inverted: ok")
PY
