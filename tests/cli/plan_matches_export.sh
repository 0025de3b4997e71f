#!/usr/bin/env bash
# `flowscene plan SCENE --files` names exactly the files `flowscene export` writes
# (beside report.json and reference.png, which the command line adds), for every
# example, the demo and scenes that share or leave out streamline sets.
# Usage: plan_matches_export.sh FLOWSCENE WORKDIR EXAMPLES_DIR
set -eu
flowscene=$1
work=$2
examples=$3
rm -rf "$work"
mkdir -p "$work"

cat > "$work/shared_and_unused.toml" <<'TOML'
field = "builtin:tornado?res=24"
[streamlines.used]
count = 6
[streamlines.unused]
count = 6
[[looks]]
type = "tube"
streamlines = "used"
[[looks]]
type = "scalar_volume"
quantity = "line_density"
streamlines = "used"
voxel_size = 0.05
[[looks]]
type = "scalar_volume"
quantity = "line_density"
streamlines = "used"
voxel_size = 0.1
TOML

check() {  # check NAME SCENE_ARG EXPORT_COMMAND...
  local name=$1 scene=$2
  shift 2
  "$@" >/dev/null
  got=$(cd "$work/$name" && find . -type f ! -name report.json ! -name reference.png | sed 's|^\./||' | sort)
  want=$("$flowscene" plan "$scene" --files)
  if [ "$got" != "$want" ]; then
    echo "FAIL $name: export wrote"; echo "$got"; echo "plan says"; echo "$want"
    exit 1
  fi
  echo "ok $name: $(printf '%s\n' "$want" | wc -l) files"
}
for scene in "$examples"/*.toml "$work/shared_and_unused.toml"; do
  name=$(basename "$scene" .toml)
  # Examples on third-party data kept beside the checkout run only where it is.
  data=$(sed -n 's/^# requires_data = //p' "$scene")
  if [ -n "$data" ] && [ ! -e "$(dirname "$scene")/$data" ]; then
    echo "skip $name: $data is not there"
    continue
  fi
  check "$name" "$scene" "$flowscene" export "$scene" --out "$work/$name"
done
check demo demo "$flowscene" demo --backends reference --size 32x24 --out "$work/demo"
"$flowscene" plan "$work/shared_and_unused.toml" | grep -q "streamlines.unused: not traced, no look uses it"
"$flowscene" plan "$work/shared_and_unused.toml" | grep -q "line_density_2"
