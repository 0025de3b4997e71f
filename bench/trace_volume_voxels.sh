#!/usr/bin/env bash
# Error against cost for a trace volume's voxel size (seed 003's trace volumes
# approximate each thick line by the voxels it covers). The tornado_trace example
# is exported and rendered by the reference (320x240, the same ray-march step in
# voxels) at voxel sizes from 1/32 to 1/256 of the unit box; each image is
# compared with the finest one. The table gives the trace-volume stage's seconds
# (voxelization; the lines are the same at every size), the .vdb bytes, the
# covered voxels, the reference's render seconds and the error against 1/256.
# The lines' radius is 0.012, so at 1/32 it is under half a voxel.
# Usage: bench/trace_volume_voxels.sh [FLOWSCENE] [WORKDIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
flowscene=${1:-$here/../build/bin/flowscene}
work=${2:-${TMPDIR:-/tmp}/flowscene_trace_voxels_bench}
example=$here/../examples/tornado_trace.toml
voxels="0.03125 0.015625 0.0078125 0.00390625"
rm -rf "$work"
mkdir -p "$work"
for voxel in $voxels; do
  sed -e "s|^voxel_size = .*|voxel_size = $voxel|" "$example" > "$work/trace_$voxel.toml"
  "$flowscene" render "$work/trace_$voxel.toml" --backends reference --size 320x240 \
    --out "$work/out_$voxel" >"$work/log_$voxel.txt" 2>&1 || { cat "$work/log_$voxel.txt" >&2; exit 1; }
done
finest=$work/out_0.00390625/reference.png
for voxel in $voxels; do
  "$flowscene" compare --json "$work/out_$voxel/reference.png" "$finest" > "$work/compare_$voxel.json"
done
python3 - "$work" $voxels <<'PY'
import json, os, sys
work, voxels = sys.argv[1], sys.argv[2:]
print("| voxel | trace-volume stage s | .vdb bytes | covered voxels | render s | RMS error | PSNR vs 1/256 |")
print("|---|---|---|---|---|---|---|")
for voxel in voxels:
    r = json.load(open(os.path.join(work, "out_" + voxel, "report.json")))
    c = json.load(open(os.path.join(work, "compare_" + voxel + ".json")))
    tv = r["trace_volumes"][0]
    psnr = c["psnr"] if c["rmse"] > 0 else float("inf")
    print("| 1/%d | %.2f | %d | %d | %.2f | %.2e | %.1f dB |" % (
        round(1 / float(voxel)), r["stage_seconds"]["trace volume"], tv["file_bytes"], tv["covered_voxels"],
        r["renderers"]["reference"]["seconds"], c["rmse"], psnr))
PY
