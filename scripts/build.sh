#!/usr/bin/env bash
# Installs the Debian packages (scripts/install-deps.sh), then configures and builds
# flowscene into ./build (Release, Ninja). The binary lands in build/bin/flowscene.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build --parallel "$(nproc)"
