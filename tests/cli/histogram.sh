#!/usr/bin/env bash
# `flowscene histogram`: the counts add up to the voxels, the range brackets the
# analytic extremes, and bad input leaves no files. Usage: histogram.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
mkdir -p "$work"
"$flowscene" histogram "builtin:abc?res=32" --quantity helicity --bins 16 --out "$work/h.svg" >/dev/null
grep -q "<svg" "$work/h.svg"
"$python" - "$work/h.json" <<'PY'
import json, math, sys
h = json.load(open(sys.argv[1]))
assert h["quantity"] == "helicity"
assert sum(h["counts"]) == h["samples"] == 64 ** 3, (sum(h["counts"]), h["samples"])
assert len(h["bin_edges"]) == len(h["counts"]) + 1
# ABC is Beltrami: helicity = |v|^2, which lies in [0, (sqrt3 + sqrt2 + 1)^2 = 17.1];
# on the 32^3 grid the range stays within 5% of that.
assert -0.5 < h["min"] < 0.5 and 9.0 < h["max"] < 17.1 * 1.05, (h["min"], h["max"])
print("histogram ok:", h["min"], h["max"])
PY
# Bad input: exit 2, one message, nothing written.
for args in "--quantity vorticty --out $work/bad.svg" "--bins 0 --out $work/bad.svg" "--out $work/bad.png" \
    "--quantity perturbation_speed --free-stream 1,2 --out $work/bad.svg"; do
  set +e
  # shellcheck disable=SC2086
  msg=$("$flowscene" histogram "builtin:abc?res=8" $args 2>&1 >/dev/null)
  rc=$?
  set -e
  test "$rc" = 2 || { echo "histogram $args: exit $rc, want 2"; exit 1; }
  test "$(printf '%s\n' "$msg" | wc -l)" = 1 || { echo "histogram $args: want one line, got: $msg"; exit 1; }
  test ! -e "$work/bad.svg" && test ! -e "$work/bad.png"
done
echo "histogram cli ok"
