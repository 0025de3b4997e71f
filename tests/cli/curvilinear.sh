#!/usr/bin/env bash
# A PLOT3D field through the command line: `info` and `trace` on the combustor,
# `convert` of the office structured grid to .vts and back, and the render
# report's resampling figures for the combustor example (each exported volume
# against the curvilinear interpolant at the cells' centres, and as pictures:
# the volume on the exported grid against the volume on the cells).
# Usage: curvilinear.sh FLOWSCENE WORKDIR PYTHON DATA_DIR EXAMPLES_DIR
set -eu
flowscene=$1
work=$2
python=$3
data=$4
examples=$5
if [ ! -f "$data/vtkdata/combxyz.bin" ]; then
  echo "skipped: $data/vtkdata/combxyz.bin is not beside the checkout"
  exit 0
fi
rm -rf "$work"
mkdir -p "$work"
field="$data/vtkdata/combxyz.bin?q=combq.bin"
"$flowscene" info "$field" > "$work/info.txt"
grep -q "curvilinear, 1 block 57x33x25" "$work/info.txt"
grep -q "big-endian, no record markers, single block, 3D, single precision" "$work/info.txt"
"$flowscene" trace "$field" --rake 2.37,-3.2,27.5:2.37,3.2,27.5:20 --integrator dopri5 --direction both \
  --out "$work/curves.csv" --report "$work/trace.json" >/dev/null
"$flowscene" convert "$data/vtkdata/office.binary.vtk" "$work/office.vts"
"$flowscene" info "$work/office.vts" | grep -q "curvilinear, 1 block 21x20x20"
"$flowscene" render "$examples/combustor.toml" --backends reference --size 160x120 --out "$work/render" >/dev/null 2>&1
"$python" - "$work" <<'PY'
import json, os, sys
work = sys.argv[1]
trace = json.load(open(os.path.join(work, "trace.json")))
# Every curve ends for a reason; seeds on the rake lie inside the warped grid.
assert trace["termination"]["seed_outside"] == 0, trace["termination"]
assert sum(trace["termination"].values()) == 40, trace["termination"]  # both directions
report = json.load(open(os.path.join(work, "render", "report.json")))
for v in report["volumes"]:
    r = v["resampling_error"]
    assert r["test_points"] > 10000, r
    # 0.2-unit voxels on cells of 0.1 to 0.68: under 1 % RMS of the value range.
    assert r["rms_relative"] < 0.01, (v["name"], r)
checks = {c["volume"]: c for c in report["resampling_images"]}
assert set(checks) == {"density", "helicity"}, checks
for name, c in checks.items():
    assert c["psnr_grid_vs_cells"] >= 35, (name, c)
    assert c["rays_lost"] < 0.001 * 160 * 120, (name, c)
    for image in (c["grid_image"], c["cells_image"]):
        assert os.path.isfile(os.path.join(work, "render", image)), image
print("curvilinear: ok", {n: round(c["psnr_grid_vs_cells"], 1) for n, c in checks.items()})
PY
