#!/usr/bin/env bash
# Installs every Debian 12 package flowscene needs to build, test and render.
# Idempotent: packages already present are left alone; safe to run repeatedly.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # core libraries, found as CMake imported targets
  libopenvdb-dev libnanovdb-dev libtbb-dev libembree-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev zlib1g-dev
  # images (PNG, OpenEXR) and the colour bars' labels (FreeType)
  libpng-dev libopenexr-dev libfreetype-dev
  # the executables' allocator (Debian's Blender uses it too); found with pkg-config
  libjemalloc-dev
  # OpenVDB's CMake module also looks for these development packages
  libboost-iostreams-dev libblosc-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # command-line tools used by tests and benchmarks
  libopenvdb-tools
  # the external production renderers
  blender povray povray-includes
  # the font colour bars are labelled in (found under the XDG data folders' fonts/)
  fonts-dejavu-core
  # Python for the add-on's pure parsing tests (numpy is what Blender uses too)
  python3 python3-numpy
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
