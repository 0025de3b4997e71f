#!/usr/bin/env bash
# The add-on's scale targets: 15,000 streamlines x 200 points, and 10,000 arrows,
# imported headless.
# Exports such a scene (simplification off, so every point travels) and times
# the import in Blender. Usage: bench/blender_import.sh [FLOWSCENE] [WORKDIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
flowscene=${1:-$here/../build/bin/flowscene}
work=${2:-${TMPDIR:-/tmp}/flowscene_blender_import}
rm -rf "$work"
mkdir -p "$work"
{ cat "$here/abc_15000_tubes.toml"; printf '[render]\nsimplify_pixels = 0\n'; } > "$work/scene.toml"
"$flowscene" export "$work/scene.toml" --out "$work/out" >/dev/null
blender -b --factory-startup --python "$here/blender_import.py" -- "$work/out/manifest.json" 2>&1 | grep "flowscene import"
# The arrows issue's target: 10,000 arrows on a section, one instanced object.
cat > "$work/arrows.toml" <<'TOML'
name = "arrows_benchmark"
field = "builtin:tornado?res=64"
[[looks]]
type = "arrows"
axis = "z"
position = 0.5
counts = [100, 100]
TOML
"$flowscene" export "$work/arrows.toml" --out "$work/arrows" >/dev/null
blender -b --factory-startup --python "$here/blender_import.py" -- "$work/arrows/manifest.json" 2>&1 | grep "flowscene import"
