#!/usr/bin/env bash
# The main job: install, build, and run `flowscene demo` (the embedded tornado scene
# through the reference ray caster, Blender and POV-Ray) into ./flowscene-demo.
# Extra arguments go to `flowscene demo`, e.g. --validation --size 640x480.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/bin/flowscene demo --out flowscene-demo "$@"
