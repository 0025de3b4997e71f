#!/usr/bin/env bash
# Exports the demo scene (no rendering) for the tests that read an exported scene.
# Usage: export_demo.sh FLOWSCENE OUTDIR
set -eu
rm -rf "$2"
"$1" demo --out "$2" --backends reference --validation --size 96x72 >/dev/null
test -f "$2/manifest.json"
