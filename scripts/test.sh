#!/usr/bin/env bash
# Install, build, and run every test: unit (gtest), cli, addon (plain Python) and
# render (real Blender and POV-Ray against the reference). Extra arguments go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure "$@"
