"""Known points in all three renderers (issue 7): small tubes at chosen places,
rendered in validation mode by the reference, Blender and POV-Ray, for a
perspective, an orthographic and a lens-shifted camera. Each blob's intensity-weighted centre must
lie within half a pixel of the point's projection, computed here from the camera
conventions of docs/manifest.md, independently of the renderers.

Usage: known_points.py scenes WORKDIR   (writes WORKDIR/{perspective,orthographic,shifted}.toml)
       known_points.py check WORKDIR    (after `flowscene render` of each into WORKDIR/NAME)
The renders run from known_points.sh, not from here, so the renderers start from
the shell's environment rather than this interpreter's.
"""
import math
import os
import struct
import subprocess
import sys
import zlib


def read_png(path, channel=None):
    """8- or 16-bit RGB or RGBA PNG, non-interlaced: (width, height, rows of floats),
    each the mean of R, G, B, or the given channel (3: alpha, 1 without one)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat = 8, b""
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, color, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert color in (2, 6) and depth in (8, 16) and interlace == 0, (path, color, depth)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    channels = 3 if color == 2 else 4
    bpp = channels * depth // 8
    stride = width * bpp
    raw = zlib.decompress(idat)
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        prev = line
        scale = 255.0 if depth == 8 else 65535.0
        step = depth // 8
        values = [int.from_bytes(line[i:i + step], "big") / scale for i in range(0, stride, step)]
        if channel is None:
            rows.append([sum(values[x * channels:x * channels + 3]) / 3 for x in range(width)])
        elif channel < channels:
            rows.append([values[x * channels + channel] for x in range(width)])
        else:
            rows.append([1.0] * width)
    return width, height, rows


def project(camera, width, height, p):
    """docs/manifest.md's camera: fov (or ortho_width) spans the picture horizontally."""
    pos, look, up = camera["position"], camera["look_at"], camera["up"]
    sub = lambda a, b: [a[i] - b[i] for i in range(3)]
    dot = lambda a, b: sum(a[i] * b[i] for i in range(3))
    cross = lambda a, b: [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    norm = lambda a: [v / math.sqrt(dot(a, a)) for v in a]
    f = norm(sub(look, pos))
    r = norm(cross(f, up))
    u = cross(r, f)
    d = sub(p, pos)
    z = dot(d, f)
    if camera.get("projection") == "orthographic":
        half_w, scale = camera["ortho_width"] / 2, 1.0
    else:
        half_w, scale = math.tan(math.radians(camera["fov"]) / 2), z
    # Lens shift: fractions of the picture's larger side (Blender's convention).
    larger = 2 * half_w * max(width, height) / width
    sx = (dot(d, r) / scale - camera["shift"][0] * larger) / half_w
    sy = (dot(d, u) / scale - camera["shift"][1] * larger) / (half_w * height / width)
    return (sx + 1) * 0.5 * width, (1 - sy) * 0.5 * height


def blobs(rows, threshold=0.05):
    """Intensity-weighted centres of the connected bright regions."""
    h, w = len(rows), len(rows[0])
    seen = [[False] * w for _ in range(h)]
    out = []
    for y0 in range(h):
        for x0 in range(w):
            if seen[y0][x0] or rows[y0][x0] < threshold:
                continue
            stack, sx, sy, sw = [(x0, y0)], 0.0, 0.0, 0.0
            seen[y0][x0] = True
            while stack:
                x, y = stack.pop()
                v = rows[y][x]
                sx, sy, sw = sx + v * (x + 0.5), sy + v * (y + 0.5), sw + v
                for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                    if 0 <= nx < w and 0 <= ny < h and not seen[ny][nx] and rows[ny][nx] >= threshold:
                        seen[ny][nx] = True
                        stack.append((nx, ny))
            out.append((sx / sw, sy / sw))
    return out


SEEDS = [(0.2, 0.3, 0.25), (0.8, 0.25, 0.7), (0.35, 0.75, 0.85), (0.7, 0.7, 0.15)]
WIDTH, HEIGHT = 160, 120


CASES = ("perspective", "orthographic", "shifted")


def camera_of(case):
    """The shifted case: a perspective lens shifted by (0.12, -0.08) of the picture's width."""
    return {"position": [2.1, -1.6, 1.4], "look_at": [0.5, 0.5, 0.5], "up": [0, 0, 1], "fov": 38,
            "projection": "orthographic" if case == "orthographic" else "perspective", "ortho_width": 1.6,
            "shift": [0.12, -0.08] if case == "shifted" else [0, 0]}


def write_scenes(work):
    """Short tubes (0.006 long, radius 0.01) at four places: seeds of a rigid rotation,
    traced 0.006 forward, so each is a small round blob whose centre is 0.003 along
    the flow from its seed."""
    os.makedirs(work, exist_ok=True)
    for projection in CASES:
        camera = camera_of(projection)
        sets = "".join(
            f"""
[streamlines.p{i}]
seeding = "rake"
rake_a = [{s[0]}, {s[1]}, {s[2]}]
rake_b = [{s[0]}, {s[1]}, {s[2]}]
count = 1
integrator = "rk4"
step = 0.001
max_length = 0.006

[[looks]]
type = "tube"
streamlines = "p{i}"
radius = 0.01
color_by = "constant"
color = [1, 1, 1]
""" for i, s in enumerate(SEEDS))
        with open(os.path.join(work, projection + ".toml"), "w") as f:
            f.write(f'name = "known_points_{projection}"\nfield = "builtin:rotation?res=16"\n{sets}\n'
                    f'[camera]\nposition = {camera["position"]}\nlook_at = {camera["look_at"]}\n'
                    f'up = {camera["up"]}\nfov = {camera["fov"]}\nprojection = "{camera["projection"]}"\n'
                    f'ortho_width = {camera["ortho_width"]}\nshift = {camera["shift"]}\n'
                    f'[render]\nwidth = {WIDTH}\nheight = {HEIGHT}\nsamples = 16\nbackground = [0, 0, 0]\n')


def check(work):
    failures = []
    for projection in CASES:
        camera = camera_of(projection)
        out = os.path.join(work, projection)
        # The blob centre: the seed moved 0.003 along the rotation's unit tangent.
        expected = []
        for s in SEEDS:
            v = (-(s[1] - 0.5), s[0] - 0.5, 0.0)
            n = math.hypot(*v)
            centre = [s[k] + 0.003 * v[k] / n for k in range(3)]
            expected.append(project(camera, WIDTH, HEIGHT, centre))
        for backend in ("reference", "blender", "povray"):
            _, _, rows = read_png(os.path.join(out, backend + ".png"))
            found = blobs(rows)
            if len(found) != len(SEEDS):
                failures.append(f"{projection} {backend}: {len(found)} blobs, expected {len(SEEDS)}")
                continue
            for ex, ey in expected:
                fx, fy = min(found, key=lambda b: (b[0] - ex) ** 2 + (b[1] - ey) ** 2)
                off = math.hypot(fx - ex, fy - ey)
                print(f"{projection:12s} {backend:9s} expected ({ex:7.2f}, {ey:7.2f}) found ({fx:7.2f}, {fy:7.2f}) "
                      f"off {off:.3f} px")
                if off > 0.5:
                    failures.append(f"{projection} {backend}: blob at ({fx:.2f}, {fy:.2f}), expected "
                                    f"({ex:.2f}, {ey:.2f}): {off:.2f} px off")
    if failures:
        print("\n".join(failures))
        sys.exit(1)
    print("known points: every blob within half a pixel in every renderer")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("scenes", "check"):
        sys.exit(__doc__)
    write_scenes(sys.argv[2]) if sys.argv[1] == "scenes" else check(sys.argv[2])
