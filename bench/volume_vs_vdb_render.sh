#!/usr/bin/env bash
# The reference ray caster against OpenVDB's vdb_render on the same grid: the
# tornado's speed density on a 256^3 lattice (44% of voxels active), 512x512
# pixels, one ray per pixel, step 0.5 voxel, no shadows (vdb_render: no scattering
# and no shadow gain). Prints each command and its wall-clock seconds (best of 3),
# then the stage times each program reports.
# Usage: bench/volume_vs_vdb_render.sh [FLOWSCENE] [WORKDIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
flowscene=${1:-$here/../build/bin/flowscene}
work=${2:-${TMPDIR:-/tmp}/flowscene_volume_bench}
rm -rf "$work"
mkdir -p "$work"
cat > "$work/scene.toml" <<'TOML'
name = "volume_benchmark"
field = "builtin:tornado?res=128"
[[looks]]
type = "density_volume"
voxel_size = 0.00390625
low = 0.3
emission = 3.0
absorption = 4.0
step_voxels = 0.5
[camera]
position = [0.5, -1.6, 0.5]
look_at = [0.5, 0.5, 0.5]
fov = 40
[render]
width = 512
height = 512
samples = 1
validation = true
TOML
"$flowscene" export "$work/scene.toml" --out "$work/out" >/dev/null
best() {  # best LABEL COMMAND...: the fastest of three runs
  local label=$1
  shift
  local best_ns=0
  for _ in 1 2 3; do
    local t0 t1
    t0=$(date +%s%N)
    "$@" >/dev/null 2>&1
    t1=$(date +%s%N)
    if [ "$best_ns" = 0 ] || [ $((t1 - t0)) -lt "$best_ns" ]; then best_ns=$((t1 - t0)); fi
  done
  printf '%-12s %d.%03d s   %s\n' "$label" $((best_ns / 1000000000)) $((best_ns / 1000000 % 1000)) "$*"
}
best reference "$flowscene" reference "$work/out/manifest.json" --out "$work/reference.png" --size 512x512 --step 0.5
# vdb_render's camera: the same position, looking at the same point, z up, 40 degrees.
best vdb_render vdb_render "$work/out/volumes/density.vdb" "$work/vdb_render.png" -res 512x512 -step 0.5 \
  -translate 0.5,-1.6,0.5 -lookat 0.5,0.5,0.5 -up 0,0,1 -fov 40 -absorb 4,4,4 -scatter 0,0,0 -gain 0 -cpus 0
# The stages each program reports itself: the reference's load and render, and
# vdb_render's reading and ray-tracing (its -v timings).
"$flowscene" reference "$work/out/manifest.json" --out "$work/reference.png" --size 512x512 --step 0.5
vdb_render "$work/out/volumes/density.vdb" "$work/vdb_render.png" -res 512x512 -step 0.5 \
  -translate 0.5,-1.6,0.5 -lookat 0.5,0.5,0.5 -up 0,0,1 -fov 40 -absorb 4,4,4 -scatter 0,0,0 -gain 0 -cpus 0 -v 2>&1 |
  grep "completed in"
