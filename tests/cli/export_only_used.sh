#!/usr/bin/env bash
# A scene writes only the grids its looks use: list the files and the grids in
# them (OpenVDB's vdb_print) for several scenes. Usage: export_only_used.sh FLOWSCENE WORKDIR EXAMPLES_DIR
set -eu
flowscene=$1
work=$2
examples=$3
rm -rf "$work"
mkdir -p "$work"

# grids FILE: the grid names in a .vdb, one per line, sorted.
grids() { vdb_print "$1" | awk '{print $1}' | sort; }
expect() {  # expect WHAT GOT WANT
  if [ "$2" != "$3" ]; then
    echo "FAIL $1: got [$2], want [$3]"
    exit 1
  fi
}

# Tubes only: no volume files at all.
cat > "$work/tubes.toml" <<'TOML'
field = "builtin:tornado?res=24"
[streamlines.s]
count = 4
[[looks]]
type = "tube"
streamlines = "s"
TOML
"$flowscene" export "$work/tubes.toml" --out "$work/tubes" >/dev/null
expect "tubes-only volumes" "$(ls "$work/tubes/volumes" 2>/dev/null | tr '\n' ' ')" ""

# The demo: a density look only, so one file with one grid named density.
"$flowscene" demo --backends reference --size 32x24 --out "$work/demo" >/dev/null
expect "demo volume files" "$(ls "$work/demo/volumes" | tr '\n' ' ')" "density.vdb "
expect "demo grids" "$(grids "$work/demo/volumes/density.vdb" | tr '\n' ' ')" "density "

# Helicity: one helicity grid; no velocity, vorticity, density or LIC grid.
"$flowscene" export "$examples/tornado_helicity.toml" --out "$work/helicity" >/dev/null
expect "helicity volume files" "$(ls "$work/helicity/volumes" | tr '\n' ' ')" "helicity.vdb "
expect "helicity grids" "$(grids "$work/helicity/volumes/helicity.vdb" | tr '\n' ' ')" "helicity "

# Two volume looks: two files, one grid each, and the manifest lists exactly them.
cat > "$work/two.toml" <<'TOML'
field = "builtin:tornado?res=24"
[[looks]]
type = "scalar_volume"
quantity = "q_criterion"
voxel_size = 0.05
[[looks]]
type = "scalar_volume"
quantity = "lic"
voxel_size = 0.05
lic_length = 4
TOML
"$flowscene" export "$work/two.toml" --out "$work/two" >/dev/null
expect "two volume files" "$(ls "$work/two/volumes" | tr '\n' ' ')" "lic.vdb q_criterion.vdb "
expect "q grids" "$(grids "$work/two/volumes/q_criterion.vdb" | tr '\n' ' ')" "q_criterion "
expect "lic grids" "$(grids "$work/two/volumes/lic.vdb" | tr '\n' ' ')" "lic "
expect "manifest volumes" "$(grep -o '"file": "volumes/[a-z_]*.vdb"' "$work/two/manifest.json" | sort | tr '\n' ' ')" \
  '"file": "volumes/lic.vdb" "file": "volumes/q_criterion.vdb" '
# A vector volume: its magnitude and colour grids in one file, and the legend.
"$flowscene" export "$examples/tornado_hls.toml" --out "$work/hls" >/dev/null
expect "hls volume files" "$(ls "$work/hls/volumes" | tr '\n' ' ')" "hls_velocity.vdb "
expect "hls grids" "$(grids "$work/hls/volumes/hls_velocity.vdb" | tr '\n' ' ')" "hls_velocity hls_velocity_color "
test -s "$work/hls/legend_hls_velocity.png"
echo "export writes only what the looks use"
