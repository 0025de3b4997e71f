#!/usr/bin/env bash
# Trace volumes (seed 003): a new appearance, depth-cue settings, emission, clip
# planes or animation shift change only the manifest and the texture: every .vdb
# stays byte-identical. The plan names exactly the files the export writes, and
# `render --frames 2` shifts trace_param by half a period per frame.
# Usage: trace_volume.sh FLOWSCENE WORKDIR PYTHON EXAMPLES
set -eu
flowscene=$1
work=$2
python=$3
examples=$4
rm -rf "$work"
mkdir -p "$work"
base="$work/base.toml"
# A smaller copy of the example (fewer lines, a coarser lattice) so the test is quick.
sed -e 's/^d_sep = .*/d_sep = 0.09/' -e 's/^voxel_size = .*/voxel_size = 0.015625/' -e 's/^radius = .*/radius = 0.02/' \
  "$examples/tornado_trace.toml" > "$base"
# The same scene with another 2D appearance and other render-time settings.
sed -e 's/^appearance = "lic"/appearance = "strokes"\nparam_shift = 0.3\nclip_planes = [[1.0, 0.0, 0.0, -0.2]]/' \
  -e 's/^emission = 30/emission = 12/' "$base" > "$work/strokes.toml"
"$flowscene" export "$base" --out "$work/a" >/dev/null
"$flowscene" export "$work/strokes.toml" --out "$work/b" >/dev/null
for f in "$work"/a/volumes/*.vdb; do
  cmp "$f" "$work/b/volumes/$(basename "$f")"
done
if cmp -s "$work/a/appearance/trace.png" "$work/b/appearance/trace.png"; then
  echo "FAIL: the appearance texture did not change"; exit 1
fi
"$flowscene" plan "$base" > "$work/plan.txt"
# Two frames of an animated look: the grids stay, v shifts by 1/2.
sed -e 's/^appearance = "lic"/appearance = "lic"\nanimate = true/' "$base" > "$work/animated.toml"
"$flowscene" render "$work/animated.toml" --frames 2 --backends reference --size 64x48 --out "$work/frames" >/dev/null
"$python" - "$work" <<'PY'
import json, os, sys
work = sys.argv[1]
a = json.load(open(os.path.join(work, "a", "manifest.json")))["trace_volumes"][0]
b = json.load(open(os.path.join(work, "b", "manifest.json")))["trace_volumes"][0]
assert a["grids"] == b["grids"] == {"trace_id": "trace_id", "trace_param": "trace_param", "alpha": "alpha"}, a["grids"]
assert a["appearance"]["param_shift"] == 0 and abs(b["appearance"]["param_shift"] - 0.3) < 1e-12, b["appearance"]
assert b["clip_planes"] == [[1.0, 0.0, 0.0, -0.2]] and b["emission"] == 12.0, b
# The plan lists every file the export wrote.
written = sorted(os.path.relpath(os.path.join(d, f), os.path.join(work, "a"))
                 for d, _, files in os.walk(os.path.join(work, "a")) for f in files if f != "report.json")
plan = open(os.path.join(work, "plan.txt")).read()
for f in written:
    assert f in plan, (f, plan)
assert "no normal grid" in plan and "no speed grid" in plan and "no trace_id2 grid" in plan, plan
shifts = []
for frame in (1, 2):
    folder = os.path.join(work, "frames", "frames", "%04d" % frame)
    shifts.append(json.load(open(os.path.join(folder, "manifest.json")))["trace_volumes"][0]["appearance"]["param_shift"])
    assert os.path.isfile(os.path.join(work, "frames", "reference_%04d.png" % frame))
assert shifts == [0.0, 0.5], shifts
f1 = open(os.path.join(work, "frames", "frames", "0001", "volumes", "trace.vdb"), "rb").read()
f2 = open(os.path.join(work, "frames", "frames", "0002", "volumes", "trace.vdb"), "rb").read()
assert f1 == f2, "the animation changed the grids"
print("ok: grids byte-identical across appearances and frames; plan lists", len(written), "files")
PY
# A manifest that names a grid the file lacks: one line naming the file and the
# grid, exit code 1, no image.
"$python" - "$work" <<'PY'
import json, os, sys
work = sys.argv[1]
m = json.load(open(os.path.join(work, "a", "manifest.json")))
m["trace_volumes"][0]["grids"]["trace_param"] = "no_such_grid"
json.dump(m, open(os.path.join(work, "a", "missing_grid.json"), "w"))
PY
set +e
"$flowscene" reference "$work/a/missing_grid.json" --out "$work/missing.png" 2>"$work/missing.err" >/dev/null
rc=$?
set -e
[ "$rc" -eq 1 ] || { echo "FAIL: a missing grid exits $rc, expected 1"; exit 1; }
[ "$(wc -l <"$work/missing.err")" -eq 1 ] || { echo "FAIL: a missing grid printed:"; cat "$work/missing.err"; exit 1; }
grep -q "trace.vdb.*grid 'no_such_grid'.*no such grid" "$work/missing.err" || { echo "FAIL: unclear message:"; cat "$work/missing.err"; exit 1; }
[ ! -e "$work/missing.png" ] || { echo "FAIL: an image was written for a missing grid"; exit 1; }
echo "ok: a missing grid is named: $(cat "$work/missing.err")"
