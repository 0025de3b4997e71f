#!/usr/bin/env bash
# Bad input gets one clear line on stderr, exit code 2 (usage) or 1 (run time), and
# writes nothing. Usage: bad_input.sh FLOWSCENE WORKDIR
set -u
flowscene=$1
work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0

# expect_fail CODE PATTERN CMD...: CMD exits with CODE, prints one stderr line
# matching PATTERN, prints nothing on stdout, and leaves the folder empty.
expect_fail() {
  local code=$1 pattern=$2
  shift 2
  "$@" >stdout.txt 2>stderr.txt
  local rc=$?
  local lines
  lines=$(wc -l <stderr.txt)
  local problem=""
  [ "$rc" -eq "$code" ] || problem="exit code $rc, expected $code"
  [ "$lines" -eq 1 ] || problem="$problem; $lines stderr lines, expected 1"
  grep -Eq -- "$pattern" stderr.txt || problem="$problem; stderr does not match '$pattern'"
  [ -s stdout.txt ] && problem="$problem; wrote to stdout"
  rm -f stdout.txt stderr.txt
  local left
  left=$(ls -A)
  [ -z "$left" ] || problem="$problem; left files: $left"
  if [ -n "$problem" ]; then
    echo "FAIL: $*: $problem"
    failures=$((failures + 1))
    rm -rf ./* ./.[!.]* 2>/dev/null
  else
    echo "ok: $* -> $code"
  fi
}

cat >"$work/../typo.toml" <<'TOML'
name = "typo"
[camera]
fvo = 30
TOML
cat >"$work/../badfield.toml" <<'TOML'
field = "builtin:tornadoo"
TOML
cat >"$work/../badplane.toml" <<'TOML'
[[looks]]
type = "section"
axis = "z"
normal = [1, 1, 0]
TOML
cat >"$work/../badarrows.toml" <<'TOML'
[[looks]]
type = "arrows"
counts = [1, 8]
TOML
cat >"$work/../badlevels.toml" <<'TOML'
[[looks]]
type = "section"
levels = [0.1, 0.3, 0.2]
TOML

expect_fail 2 "unknown built-in field 'builtin:nope'" "$flowscene" sample builtin:nope 0 0 0
expect_fail 2 "option 'res' is not key=value" "$flowscene" sample 'builtin:tornado?res' 0 0 0
expect_fail 2 "'abc' is not a finite number" "$flowscene" sample 'builtin:tornado?res=abc' 0 0 0
expect_fail 2 "res must be an integer in \[2, 1024\], got 100000$" "$flowscene" sample 'builtin:tornado?res=100000' 0 0 0
expect_fail 1 "missing.vti: no such file" "$flowscene" sample missing.vti 0 0 0
expect_fail 1 "outside the domain" "$flowscene" sample builtin:tornado 2 0 0
expect_fail 2 "X: 'zero' is not a finite number" "$flowscene" sample builtin:tornado zero 0 0
expect_fail 2 "unknown backend 'nope'" "$flowscene" demo --out out --backends nope
expect_fail 2 "--size" "$flowscene" demo --out out --size 160by120
expect_fail 2 "" "$flowscene" demo --bogus
expect_fail 1 "missing.toml: cannot open scene file" "$flowscene" render missing.toml --out out
expect_fail 1 "typo.toml:line 3, key 'camera.fvo': unknown key \(did you mean 'fov'\?\)" \
  "$flowscene" render ../typo.toml --out out
expect_fail 1 "badfield.toml:line 1, key 'field': unknown built-in field 'builtin:tornadoo'" "$flowscene" render ../badfield.toml --out out
expect_fail 1 "badplane.toml:line 3, key 'looks\[0\].axis': give either axis and position or origin and normal" \
  "$flowscene" render ../badplane.toml --out out
expect_fail 1 "badarrows.toml:line 3, key 'looks\[0\].counts': needs 2 to 1000 arrows per direction" \
  "$flowscene" render ../badarrows.toml --out out
expect_fail 1 "badlevels.toml:line 3, key 'looks\[0\].levels': values must increase" "$flowscene" render ../badlevels.toml --out out
expect_fail 2 "--frames" "$flowscene" render ../badlevels.toml --frames 0 --out out
expect_fail 2 "unknown built-in" "$flowscene" trace builtin:nope --out curves.csv
expect_fail 2 "--step must be positive" "$flowscene" trace builtin:tornado --step -1 --out curves.csv
expect_fail 2 "unknown integrator 'rk5'" "$flowscene" trace builtin:tornado --integrator rk5 --out curves.csv
expect_fail 2 "--direction: expected forward, backward or both" "$flowscene" trace builtin:tornado --direction up --out c.csv
expect_fail 2 "--rtol must be in" "$flowscene" trace builtin:tornado --integrator dopri5 --rtol 2 --out c.csv
expect_fail 2 "--random count: expected a whole number" "$flowscene" trace builtin:tornado --random 0 --out c.csv
expect_fail 2 "--grid: expected NX,NY,NZ" "$flowscene" trace builtin:tornado --grid 3,3 --out c.csv
expect_fail 2 "excludes" "$flowscene" trace builtin:tornado --grid 3,3,3 --random 5 --out c.csv
printf 'x,y,z\n0.1,0.2,0.3\n0.5,oops,0.5\n' >"$work/../seeds.csv"
expect_fail 1 "seeds.csv:line 3: expected three numbers" "$flowscene" trace builtin:tornado --seeds ../seeds.csv --out c.csv
expect_fail 1 "missing.csv: cannot open seed file" "$flowscene" trace builtin:tornado --seeds missing.csv --out c.csv
# PLOT3D: a grid without its solution, a truncated grid (the byte it ends at), a bad override.
printf '\x00\x00\x00\x03\x00\x00\x00\x03\x00\x00\x00\x03' >"$work/../grid.xyz"
expect_fail 2 "holds no vectors; name its solution file with \?q=FILE" "$flowscene" info ../grid.xyz
printf 'x' >"$work/../sol.q"
expect_fail 1 "grid.xyz:byte 12: file ends at byte 12" "$flowscene" info '../grid.xyz?q=sol.q'
expect_fail 2 "endian" "$flowscene" info '../grid.xyz?q=sol.q&endian=middle'
expect_fail 1 "missing.q: no such file" "$flowscene" info '../grid.xyz?q=missing.q'
expect_fail 1 "missing.png: cannot read image" "$flowscene" compare missing.png missing2.png
expect_fail 1 "manifest.json: cannot open manifest" "$flowscene" reference manifest.json --out x.png
expect_fail 2 "reference: a ray-march step of 1e-09 voxels; it must lie within 0.01 .. 100" "$flowscene" reference manifest.json --out x.png --step 1e-9
expect_fail 2 "reference: a ray-march step of -1 voxels; it must lie within 0.01 .. 100" "$flowscene" reference manifest.json --out x.png --step -1

# The surface looks, the lens and the styles: each mistake named by file, line and key.
printf 'field = "builtin:tornado?res=16"\n[[looks]]\ntype = "isosurface"\nquantity = "speed"\nlevel = 99.0\n' >"$work/../isohigh.toml"
expect_fail 2 "isosurface 'iso_speed': level 99 is outside the values' range" "$flowscene" render ../isohigh.toml --out out
printf 'field = "builtin:tornado?res=16"\n[[looks]]\ntype = "isosurface"\nlevel = 0.5\nlevel_fraction = 0.5\n' >"$work/../isoboth.toml"
expect_fail 1 "isoboth.toml:line 5, key 'looks\[0\].level_fraction': give either level or level_fraction" \
  "$flowscene" render ../isoboth.toml --out out
printf 'field = "builtin:tornado?res=16"\n[camera]\naperture_radius = 0.1\nfstop = 2.8\n' >"$work/../lens.toml"
expect_fail 1 "lens.toml:line 4, key 'camera.fstop': give either aperture_radius or fstop" "$flowscene" render ../lens.toml --out out
printf 'field = "builtin:tornado?res=16"\n[camera]\nprojection = "orthographic"\naperture_radius = 0.1\n' >"$work/../orthodof.toml"
expect_fail 1 "orthodof.toml:line 4, key 'camera.aperture_radius': depth of field needs a perspective camera" \
  "$flowscene" render ../orthodof.toml --out out
printf 'field = "builtin:tornado?res=16"\n[render]\ndf3_bits = 12\n' >"$work/../bits.toml"
expect_fail 1 "bits.toml:line 3, key 'render.df3_bits': must be 8, 16 or 32" "$flowscene" render ../bits.toml --out out
printf 'field = "builtin:tornado?res=16"\n[[looks]]\ntype = "ribbon"\nstreamlines = "nope"\n' >"$work/../ribbon.toml"
expect_fail 1 "ribbon.toml:line 4, key 'looks\[0\].streamlines': no streamline set named 'nope'" "$flowscene" render ../ribbon.toml --out out
printf 'field = "builtin:tornado?res=16"\n[style]\ntonne = true\n' >"$work/../style.toml"
expect_fail 1 "style.toml:line 3, key 'style.tonne': unknown key \(did you mean 'tone'\?\)" "$flowscene" render ../style.toml --out out
# A newline from the file (a percent-escaped VECTORS name) stays inside the one line.
printf '# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\nPOINT_DATA 2\nVECTORS a%%0Ab int\n1 0 0 1 0 0\n' >"$work/../name.vtk"
expect_fail 1 "name.vtk:line 7: VECTORS a\?b are int" "$flowscene" trace ../name.vtk --random 4 --out c.csv
# A second WholeExtent after the pieces were checked against the first (it was an overflow).
printf '<VTKFile type="ImageData" version="1.0">\n<ImageData WholeExtent="0 1 0 0 0 0">\n<Piece Extent="0 1 0 0 0 0"><PointData><DataArray type="Float32" Name="v" NumberOfComponents="3" format="ascii">1 0 0 1 0 0</DataArray></PointData></Piece>\n</ImageData>\n<ImageData WholeExtent="0 9999 0 0 0 0"></ImageData></VTKFile>\n' >"$work/../twice.vti"
expect_fail 1 "twice.vti:line 5: a second <ImageData> element" "$flowscene" convert ../twice.vti out.vti
# Two looks' files with one name: refused before anything is computed or written.
printf 'field = "builtin:tornado?res=16"\n[streamlines.box]\nseeding = "rake"\ncount = 2\n[[looks]]\ntype = "box"\n[[looks]]\ntype = "tube"\nstreamlines = "box"\n' >"$work/../collide.toml"
expect_fail 2 "would both write curves/box.bin; rename one" "$flowscene" export ../collide.toml --out out
# Option values a fuzzer of the command line found: a newline inside a value
# split the parser's message in two; a huge thread count ran out of memory.
expect_fail 2 "^flowscene: Could not convert: --step = a\?b \(see flowscene --help\)$" \
  "$flowscene" trace "builtin:tornado?res=8" --step $'a\nb' --out out.csv
expect_fail 2 "--threads must be in 0..1024" "$flowscene" --threads 2147483647 info "builtin:tornado?res=8"
printf 'field = "builtin:tornado?res=8"\n' >"$work/../plain.toml"
expect_fail 2 "--out: the output folder must not be empty" "$flowscene" export ../plain.toml --out ""
# Work that would outgrow what the process may allocate (here under a 3 GB
# ulimit) is refused before any of it is allocated, not ended by std::bad_alloc.
# Skipped where a 3 GB limit cannot be set or flowscene cannot start under it.
if bash -c 'ulimit -v 3000000 && exec "$0" --help' "$flowscene" >/dev/null 2>&1; then
  expect_fail 2 "builtin:tornado: res=1024 needs 12.9 GB, more than the" \
    bash -c 'ulimit -v 3000000 && exec "$0" info "builtin:tornado?res=1024"' "$flowscene"
  printf 'field = "builtin:tornado?res=16"\n[[looks]]\ntype = "density_volume"\nvoxel_size = 0.001\n' >"$work/../fine_voxels.toml"
  expect_fail 2 "density volume: voxel_size 0.001 gives 1000x1000x1000 voxels, which need about 12.6 GB" \
    bash -c 'ulimit -v 3000000 && exec "$0" --threads 2 export ../fine_voxels.toml --out out' "$flowscene"
else
  echo "skipped: the memory-bound cases (no 3 GB ulimit here)"
  skipped=2
fi

total=$(($(grep -c '^ *expect_fail ' "$0") - ${skipped:-0}))
echo "$((total - failures)) passed, $failures failed"
[ "$failures" -eq 0 ]
