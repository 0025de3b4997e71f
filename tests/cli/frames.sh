#!/usr/bin/env bash
# `flowscene render --frames N`: an animated section sweeps along its normal, frame
# f of N at (f - 1/2) / N of the domain; each frame is exported into frames/NNNN
# and every backend's image is copied out as BACKEND_NNNN.png; the still section
# stays put. Usage: frames.sh FLOWSCENE WORKDIR PYTHON
set -eu
flowscene=$1
work=$2
python=$3
rm -rf "$work"
mkdir -p "$work"
cat > "$work/moving.toml" <<'TOML'
field = "builtin:tornado?res=24"
[[looks]]
type = "section"
axis = "z"
animate = true
resolution = 16
[[looks]]
type = "section"
axis = "x"
position = 0.1
resolution = 16
color_bar = false
[render]
width = 64
height = 48
TOML
"$flowscene" render "$work/moving.toml" --frames 3 --backends reference --out "$work/out" >/dev/null
"$python" - "$work/out" <<'PY'
import json, os, struct, sys
out = sys.argv[1]
report = json.load(open(os.path.join(out, "report.json")))
assert [f["frame"] for f in report["frames"]] == [1, 2, 3], report["frames"]
images = []
for f in (1, 2, 3):
    folder = os.path.join(out, "frames", "%04d" % f)
    png = os.path.join(out, "reference_%04d.png" % f)
    assert os.path.isfile(png), png
    images.append(open(png, "rb").read())
    manifest = json.load(open(os.path.join(folder, "manifest.json")))
    meshes = {m["name"]: m for m in manifest["meshes"]}
    def coords(name, axis):
        m = meshes[name]
        data = open(os.path.join(folder, m["file"]), "rb").read()
        n = m["vertices"]
        xyz = struct.unpack("<%df" % (3 * n), data[m["layout"]["positions"]:m["layout"]["positions"] + 12 * n])
        return set(xyz[axis::3])
    z = coords("section_z", 2)
    assert len(z) == 1 and abs(z.pop() - (f - 0.5) / 3) < 1e-6, (f, z)
    x = coords("section_x", 0)
    assert len(x) == 1 and abs(x.pop() - 0.1) < 1e-6, (f, x)
assert len(set(images)) == 3, "every frame should look different"
print("frames: 3 frames, the animated section at z = 1/6, 1/2, 5/6")
PY
