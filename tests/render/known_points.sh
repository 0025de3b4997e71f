#!/usr/bin/env bash
# Known points in all three renderers, perspective, orthographic and with a lens
# shift: each small
# tube's image lies within half a pixel of its projection (known_points.py).
# Usage: known_points.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work"
"$python" "$here/known_points.py" scenes "$work"
for projection in perspective orthographic shifted; do
  "$flowscene" render "$work/$projection.toml" --validation --out "$work/$projection" >/dev/null
done
"$python" "$here/known_points.py" check "$work"
