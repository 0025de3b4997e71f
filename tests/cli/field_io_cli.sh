#!/usr/bin/env bash
# `convert` writes every field file format, `info` describes the result, `sample`
# reads the same numbers back from each file as from the built-in it came from, and
# malformed files fail with exit code 1, one stderr line and no output left behind.
# Usage: field_io_cli.sh FLOWSCENE WORKDIR
set -u
flowscene=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
checks=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}
ok() {
  checks=$((checks + 1))
  echo "ok: $*"
}

field='builtin:tornado?res=16'
# Nodes, cell interiors and corners: each file must interpolate exactly like the built-in.
points=("0.5 0.5 0.5" "0.123 0.456 0.789" "0 0 0" "1 1 1" "0.2 0.9 0.35")
expected=()
for p in "${points[@]}"; do
  # shellcheck disable=SC2086
  expected+=("$("$flowscene" sample "$field" $p 2>&1)")
  [[ ${expected[-1]} =~ ^-?[0-9.e+-]+\ -?[0-9.e+-]+\ -?[0-9.e+-]+$ ]] || fail "sample $field $p: ${expected[-1]}"
done
for ext in vti vtk vdb raw vtr; do
  if ! "$flowscene" convert "$field" "out.$ext" >stdout.txt 2>stderr.txt; then
    fail "convert $field out.$ext: $(cat stderr.txt)"
    continue
  fi
  [ -s stdout.txt ] && fail "convert out.$ext wrote to stdout"
  [ -e "out.$ext.tmp" ] && fail "convert out.$ext left its temporary"
  ok "convert $field out.$ext"
  for n in "${!points[@]}"; do
    # shellcheck disable=SC2086
    b=$("$flowscene" sample "out.$ext" ${points[$n]} 2>&1)
    a=${expected[$n]}
    if [ "$a" != "$b" ]; then fail "sample out.$ext ${points[$n]}: '$b', built-in gives '$a'"; else checks=$((checks + 1)); fi
  done
done
[ -s out.raw.json ] || fail "convert out.raw wrote no sidecar out.raw.json"

info=$("$flowscene" info out.vti 2>&1)
for want in "VTK XML ImageData" "uniform 16 x 16 x 16" "storage  float32" "velocity" "|v|"; do
  if ! grep -qF -- "$want" <<<"$info"; then fail "info out.vti lacks '$want':"$'\n'"$info"; else checks=$((checks + 1)); fi
done
info=$("$flowscene" info "$field" 2>&1)
grep -q "^uniform 16x16x16" <<<"$info" && ok "info $field" || fail "info $field: $info"

# File to file: legacy VTK to VTI and back reads the same.
"$flowscene" convert out.vtk again.vti && [ "$("$flowscene" sample again.vti 0.3 0.3 0.3)" == \
  "$("$flowscene" sample "$field" 0.3 0.3 0.3)" ] && ok "convert out.vtk again.vti" || fail "convert out.vtk again.vti"

# expect_fail CODE PATTERN CMD...: exit code CODE, one stderr line matching PATTERN,
# nothing on stdout, and the folder bad/ holds the same files afterwards.
mkdir -p bad && cd bad || exit 1
expect_fail() {
  local code=$1 pattern=$2
  shift 2
  local before after
  before=$(ls -A)
  "$@" >../stdout.txt 2>../stderr.txt
  local rc=$?
  after=$(ls -A)
  local problem=""
  [ "$rc" -eq "$code" ] || problem="exit code $rc, expected $code"
  [ "$(wc -l <../stderr.txt)" -eq 1 ] || problem="$problem; $(wc -l <../stderr.txt) stderr lines, expected 1"
  grep -Eq -- "$pattern" ../stderr.txt || problem="$problem; stderr '$(cat ../stderr.txt)' does not match '$pattern'"
  [ -s ../stdout.txt ] && problem="$problem; wrote to stdout"
  [ "$before" == "$after" ] || problem="$problem; files changed: $after"
  if [ -n "$problem" ]; then fail "$*: $problem"; else ok "$* -> $code"; fi
}

printf '# vtk DataFile Version 3.0\ncut short\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 1\nPOINT_DATA 4\nVECTORS v float\n1 2 3\n4 5 6\n' >truncated.vtk
printf '2 1 1\n0 1\n0 0\n0 0\n1 2 3\n4 oops 6\n' >word.txt
head -c 600 ../out.vti >cut.vti
printf '{"dims": [16, 16, 16], "dtype": "float32", "spacng": [1, 1, 1]}' >typo.raw.json
cp ../out.raw typo.raw
printf '# vtk DataFile Version 2.0\nrect\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 2 1 1\nX_COORDINATES 2 float\n0 1e-6\nY_COORDINATES 1 float\n0\nZ_COORDINATES 1 float\n0\nPOINT_DATA 2\nVECTORS v float\n1 2 3 4 5 6\n' >rect.vtk

expect_fail 1 "truncated.vtk:line 9: VECTORS v: file ends after 6 of 12 values" "$flowscene" sample truncated.vtk 0 0 0
expect_fail 1 "truncated.vtk:line 9" "$flowscene" convert truncated.vtk out.vti
expect_fail 1 "word.txt:line 6: 'oops' is not a number" "$flowscene" convert word.txt out.vtk
expect_fail 1 "word.txt:line 6" "$flowscene" info word.txt
expect_fail 1 "cut.vti:byte [0-9]+: .*truncated" "$flowscene" convert cut.vti out.raw
expect_fail 1 "typo.raw.json:key 'spacng': unknown key" "$flowscene" convert typo.raw out.vti
expect_fail 2 "rect.vtk: unknown option 'bogus'" "$flowscene" info 'rect.vtk?bogus=1'
expect_fail 2 "out.vdb: OpenVDB grids are uniform" "$flowscene" convert rect.vtk out.vdb
expect_fail 2 "out.xyz: cannot tell the format" "$flowscene" convert "$field" out.xyz
expect_fail 1 "missing.vti: no such file" "$flowscene" convert missing.vti out.vtk

echo "$checks passed, $failures failed"
[ "$failures" -eq 0 ]
