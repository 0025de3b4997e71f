#!/usr/bin/env bash
# Same inputs, same bytes: the reference image and traced curves are identical with
# one and with two threads. Usage: reference_deterministic.sh FLOWSCENE EXPORTED_DIR
set -eu
flowscene=$1
dir=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$flowscene" --threads 1 reference "$dir/manifest.json" --out "$tmp/one.png"
"$flowscene" --threads 2 reference "$dir/manifest.json" --out "$tmp/two.png"
cmp "$tmp/one.png" "$tmp/two.png"
"$flowscene" --threads 1 trace 'builtin:tornado?res=48' --random 200:3 --step 0.004 --out "$tmp/one.csv"
"$flowscene" --threads 2 trace 'builtin:tornado?res=48' --random 200:3 --step 0.004 --out "$tmp/two.csv"
cmp "$tmp/one.csv" "$tmp/two.csv"
for method in dopri5 cellface euler; do
  "$flowscene" --threads 1 trace 'builtin:abc?res=24' --grid 4,4,4 --integrator $method --direction both --out "$tmp/m1.vtp"
  "$flowscene" --threads 2 trace 'builtin:abc?res=24' --grid 4,4,4 --integrator $method --direction both --out "$tmp/m2.vtp"
  cmp "$tmp/m1.vtp" "$tmp/m2.vtp"
done
"$flowscene" --threads 1 trace 'builtin:abc?res=24' --evenly 0.9 --step 0.05 --out "$tmp/e1.csv"
"$flowscene" --threads 2 trace 'builtin:abc?res=24' --evenly 0.9 --step 0.05 --out "$tmp/e2.csv"
cmp "$tmp/e1.csv" "$tmp/e2.csv"
echo "reference image and traced curves (rk4, dopri5, cellface, euler, evenly spaced) identical for 1 and 2 threads"

# Every exported file (manifest, curves, .vdb, POV-Ray scene, df3) and the reference
# image: byte-identical for 1 and 2 threads (report.json holds timings, so it differs).
"$flowscene" --threads 1 demo --validation --size 64x48 --backends reference --out "$tmp/e1" >/dev/null
"$flowscene" --threads 2 demo --validation --size 64x48 --backends reference --out "$tmp/e2" >/dev/null
diff -r --exclude=report.json "$tmp/e1" "$tmp/e2"
echo "exported scenes identical for 1 and 2 threads"

# Converted fields too: OpenVDB's random file UUID is replaced by a content hash.
"$flowscene" convert 'builtin:tornado?res=12' "$tmp/a.vdb"
"$flowscene" convert 'builtin:tornado?res=12' "$tmp/b.vdb"
cmp "$tmp/a.vdb" "$tmp/b.vdb"
echo "converted .vdb files identical"

# Two trace volumes over a lit section: their looks, their shadows and the
# section's light give the same image for 1 and 2 threads.
cat > "$tmp/traces.toml" <<'TOML'
name = "two_traces"
field = "builtin:tornado?res=32&time=0"
[streamlines.core]
seeding = "random"
count = 12
rng_seed = 3
box_min = [0.3, 0.3, 0.1]
box_max = [0.7, 0.7, 0.6]
step = 0.01
max_steps = 100
[[looks]]
type = "trace_volume"
name = "tubes"
streamlines = "core"
voxel_size = 0.015625
radius = 0.02
appearance = "streamtube"
depth_cue = "lighting"
[[looks]]
type = "trace_volume"
name = "strokes"
streamlines = "core"
voxel_size = 0.03125
radius = 0.04
appearance = "strokes"
[[looks]]
type = "section"
axis = "z"
position = 0.02
color_bar = false
[light]
direction = [0.35, 0.5, -1.0]
[render]
width = 64
height = 48
samples = 4
TOML
"$flowscene" --threads 1 render "$tmp/traces.toml" --backends reference --out "$tmp/t1" >/dev/null
"$flowscene" --threads 2 render "$tmp/traces.toml" --backends reference --out "$tmp/t2" >/dev/null
cmp "$tmp/t1/reference.png" "$tmp/t2/reference.png"
# The whole export too: the tuple atlases' OpenEXR blocks are compressed on one
# thread per core, and written in order.
ls "$tmp/t1/volumes/"*_tuples.exr >/dev/null
diff -r --exclude=report.json "$tmp/t1" "$tmp/t2"
echo "two trace volumes with shadows: reference images and exports identical for 1 and 2 threads"
