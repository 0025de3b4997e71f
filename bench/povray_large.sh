#!/usr/bin/env bash
# Scale targets for 15,000 streamlines: POV-Ray must parse and render the scene,
# and the reference must build its Embree BVH over the tubes in under 2 s.
# Exports 15,000 streamlines x 200 points of the ABC flow as tubes, once with every
# point (simplify_pixels = 0, 2.7 M segments) and once as the image needs them (the
# default 0.25 px), and renders each with POV-Ray at 320 x 240; prints POV-Ray's
# own parse and trace times, its peak memory and the file sizes, and the
# reference's load, BVH build and render times on the same scenes.
# Usage: bench/povray_large.sh [FLOWSCENE] [WORKDIR]
set -eu
here=$(cd "$(dirname "$0")" && pwd)
flowscene=${1:-$here/../build/bin/flowscene}
work=${2:-${TMPDIR:-/tmp}/flowscene_povray_large}
rm -rf "$work"
mkdir -p "$work"
for simplify in 0.25 0; do
  { cat "$here/abc_15000_tubes.toml"; cat <<TOML
[camera]
position = [15.0, -9.0, 10.0]
look_at = [3.14, 3.14, 3.14]
fov = 40
[render]
width = 320
height = 240
samples = 1
simplify_pixels = $simplify
TOML
  } > "$work/scene_$simplify.toml"
  "$flowscene" export "$work/scene_$simplify.toml" --out "$work/out_$simplify" >/dev/null
  points=$(grep -o '"points": [0-9]*' "$work/out_$simplify/manifest.json" | head -1 | grep -o '[0-9]*')
  echo "simplify_pixels $simplify: $points points, POV-Ray include $(du -h "$work/out_$simplify/povray/curves_many.inc" | cut -f1)"
  "$flowscene" reference "$work/out_$simplify/manifest.json" --out "$work/reference_$simplify.png" | sed 's/^/  /'
  ( cd "$work/out_$simplify/povray" &&
    /usr/bin/time -f "  povray: %e s wall, %M kB peak memory" \
      povray +Iscene.pov +O"$work/render_$simplify.png" +W320 +H240 -D +A0.0 +AM1 +R1 -J File_Gamma=sRGB 2>&1 |
    grep -E "Parse Time|Trace Time|povray: [0-9]|Total Time|Error" )
done
