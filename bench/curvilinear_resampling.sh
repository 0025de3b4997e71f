#!/usr/bin/env bash
# Error against cost for the one approximation between a curvilinear grid and the
# OpenVDB volumes Blender and POV-Ray draw: the voxel size of the resampling. For
# each voxel size the combustor example's density and helicity volumes are
# computed, exported and rendered by the reference (240x180); the table gives the
# volume stage's seconds, the .vdb bytes, the resampling error at the curvilinear
# cells' centres (RMS and max, relative to the value range) and the PSNR between
# the volume drawn from the exported grid and drawn on the cells themselves.
# Usage: bench/curvilinear_resampling.sh [FLOWSCENE] [WORKDIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
flowscene=${1:-$here/../build/bin/flowscene}
work=${2:-${TMPDIR:-/tmp}/flowscene_resampling_bench}
example=$here/../examples/combustor.toml
data=$here/../../shared/data/vtkdata/combxyz.bin
if [ ! -f "$data" ]; then
  echo "the combustor (../shared/data/vtkdata/combxyz.bin) is not beside the checkout" >&2
  exit 1
fi
rm -rf "$work"
mkdir -p "$work"
for voxel in 0.4 0.2 0.1 0.05; do
  # The example with its voxel size replaced, and its field path made absolute.
  sed -e "s|^voxel_size = .*|voxel_size = $voxel|" -e "s|^field = \"|field = \"$here/../examples/|" "$example" \
    > "$work/combustor_$voxel.toml"
  "$flowscene" render "$work/combustor_$voxel.toml" --backends reference --size 240x180 \
    --out "$work/out_$voxel" >"$work/log_$voxel.txt" 2>&1 || { cat "$work/log_$voxel.txt" >&2; exit 1; }
done
python3 - "$work" <<'PY'
import json, os, sys
work = sys.argv[1]
print("| voxel | volume stage s | volume | .vdb bytes | RMS / range | max / range | PSNR grid vs cells | cells render s |")
print("|---|---|---|---|---|---|---|---|")
for voxel in ("0.4", "0.2", "0.1", "0.05"):
    r = json.load(open(os.path.join(work, "out_" + voxel, "report.json")))
    images = {c["volume"]: c for c in r.get("resampling_images", [])}
    for v in r["volumes"]:
        e = v["resampling_error"]
        c = images.get(v["name"], {})
        print("| %s | %.2f | %s | %d | %.2e | %.2e | %.1f dB | %.2f |" % (
            voxel, r["stage_seconds"]["volume"], v["name"], v["file_bytes"], e["rms_relative"], e["max_relative"],
            c.get("psnr_grid_vs_cells", float("nan")), c.get("cells_seconds", float("nan"))))
PY
