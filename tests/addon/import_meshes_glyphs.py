"""Meshes, glyphs and overlays through the add-on in the real Blender: writes a small
scene (a face-coloured quad of two triangles, a point-coloured quad, 10,000 cone
glyphs, one overlay PNG),
imports it with File > Import > flowscene scene, checks what was built, renders a
64x48 picture with Cycles and checks its pixels.

    blender -b --factory-startup --python-exit-code 1 --python import_meshes_glyphs.py -- ADDON_DIR OUTDIR

ADDON_DIR holds the flowscene_importer package; OUTDIR receives the scene and render.png.
"""

import json
import math
import os
import struct
import sys
import time
import zlib

import bpy
import numpy as np

addon_dir, out_dir = (os.path.abspath(a) for a in sys.argv[sys.argv.index("--") + 1:][:2])
sys.dont_write_bytecode = True  # leave no __pycache__ in the source tree
sys.path.insert(0, addon_dir)

import flowscene_importer  # noqa: E402
from flowscene_importer.blender import build  # noqa: E402

W, H = 64, 48
CAMERA = {"type": "perspective", "position": [0.0, -4.0, 0.0], "look_at": [0.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0],
          "fov_horizontal_deg": 40.0}
BACKGROUND = (0.05, 0.05, 0.08)
# The picture plane y = 0 seen by that camera: world width and height.
VIEW_W = 2.0 * 4.0 * math.tan(math.radians(20.0))
VIEW_H = VIEW_W * H / W

RED, GREEN = (0.8, 0.05, 0.05), (0.05, 0.7, 0.1)
YELLOW = (0.6, 0.55, 0.02)
BLUE, ORANGE = (0.1, 0.2, 0.9), (0.9, 0.5, 0.05)
GRID = 100  # 100 x 100 = 10,000 glyphs
GLYPH_LENGTH = 0.06
CONE_SIDES, CONE_RADIUS = 12, 0.3

# The overlay: 12 x 40 pixels at columns 48..59, rows 4..43 of the picture.
OVERLAY_COL, OVERLAY_ROW, OW, OH = 48, 4, 12, 40
MAGENTA, CYAN, WHITE = (200, 40, 180, 255), (30, 200, 220, 255), (230, 230, 230, 255)
CLEAR, HALF_WHITE = (0, 0, 0, 0), (255, 255, 255, 128)


def overlay_pixel(c, r):
    """RGBA bytes of overlay pixel (column c, row r from the top)."""
    if r < OH // 2:
        return MAGENTA if c % 2 == 0 else CYAN
    if c < 6:
        return WHITE
    return HALF_WHITE if c == OW - 1 else CLEAR


def write_png(path, width, height, pixel):
    rows = b"".join(b"\0" + bytes(v for c in range(width) for v in pixel(c, r)) for r in range(height))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def write_mesh_file(path, positions, triangles, color):
    arrays = [np.asarray(positions, "<f4"), np.asarray(triangles, "<u4"), np.asarray(color, "<f4")]
    layout, offset = {"byte_order": "little"}, 0
    for key, a in zip(("positions", "triangles", "color"), arrays):
        layout[key] = offset
        offset += a.nbytes
    layout["total"] = offset
    with open(path, "wb") as f:
        for a in arrays:
            f.write(a.tobytes())
    return layout


def cone():
    """Unit glyph: a cone about +z, base radius CONE_RADIUS at z = 0, tip at z = 1."""
    ring = [(CONE_RADIUS * math.cos(2 * math.pi * i / CONE_SIDES), CONE_RADIUS * math.sin(2 * math.pi * i / CONE_SIDES),
             0.0) for i in range(CONE_SIDES)]
    positions = ring + [(0.0, 0.0, 1.0), (0.0, 0.0, 0.0)]
    tip, centre = CONE_SIDES, CONE_SIDES + 1
    triangles = []
    for i in range(CONE_SIDES):
        j = (i + 1) % CONE_SIDES
        triangles += [(i, j, tip), (j, i, centre)]
    return positions, triangles


def glyph_instances():
    xs, zs = np.meshgrid(np.linspace(-1.3, 1.3, GRID), np.linspace(-1.0, -0.15, GRID))
    n = GRID * GRID
    position = np.stack([xs.ravel(), np.zeros(n), zs.ravel()], axis=1)
    # Pointing at the picture plane (-y), each tilted a little differently; varying length.
    i = np.arange(n)
    length = GLYPH_LENGTH * (1.0 + 0.2 * np.sin(0.37 * i))
    direction = np.stack([0.15 * np.sin(1.3 * i), -np.ones(n), 0.15 * np.cos(0.7 * i)], axis=1)
    vector = direction / np.linalg.norm(direction, axis=1)[:, None] * length[:, None]
    color = np.where(xs.ravel()[:, None] < 0.0, np.array([BLUE]), np.array([ORANGE]))
    return position.astype(np.float32), vector.astype(np.float32), color.astype(np.float32)


def write_scene(folder):
    for sub in ("meshes", "glyphs", "overlays"):
        os.makedirs(os.path.join(folder, sub), exist_ok=True)
    # Quad in the plane y = 0, split along its diagonal: lower right red, upper left green.
    quad = [(-1.3, 0.0, 0.15), (-0.2, 0.0, 0.15), (-0.2, 0.0, 1.0), (-1.3, 0.0, 1.0)]
    mesh_layout = write_mesh_file(os.path.join(folder, "meshes", "section.bin"), quad, [(0, 1, 2), (0, 2, 3)],
                                  [RED, GREEN])
    # A point-coloured quad, every vertex the same colour.
    patch = [(0.1, 0.0, 0.3), (0.6, 0.0, 0.3), (0.6, 0.0, 0.9), (0.1, 0.0, 0.9)]
    patch_layout = write_mesh_file(os.path.join(folder, "meshes", "patch.bin"), patch, [(0, 1, 2), (0, 2, 3)],
                                   [YELLOW] * 4)
    shape_positions, shape_triangles = cone()
    shape_layout = write_mesh_file(os.path.join(folder, "glyphs", "cones_shape.bin"), shape_positions,
                                   shape_triangles, np.zeros((len(shape_positions), 3)))
    position, vector, color = glyph_instances()
    with open(os.path.join(folder, "glyphs", "cones.bin"), "wb") as f:
        for a in (position, vector, color):
            f.write(a.astype("<f4").tobytes())
    n = len(position)
    write_png(os.path.join(folder, "overlays", "bar.png"), OW, OH, overlay_pixel)
    manifest = {
        "format": "flowscene-scene", "manifest_version": 1, "scene_name": "meshes_glyphs",
        "coordinate_system": "right-handed, z up, world units",
        "bounds": {"min": [-1.5, -1.0, -1.2], "max": [1.5, 1.0, 1.2]},
        "camera": CAMERA, "lights": [],
        "render": {"width": W, "height": H, "background": list(BACKGROUND), "samples": 16, "validation": True},
        "curves": [], "volumes": [],
        "meshes": [{"name": "section", "file": "meshes/section.bin", "vertices": 4, "triangles": 2,
                    "color_domain": "face", "shading": "emission", "layout": mesh_layout},
                   {"name": "patch", "file": "meshes/patch.bin", "vertices": 4, "triangles": 2,
                    "color_domain": "point", "shading": "emission", "layout": patch_layout}],
        "glyphs": [{"name": "cones", "file": "glyphs/cones.bin", "instances": n, "shading": "emission",
                    "layout": {"byte_order": "little", "position": 0, "vector": 12 * n, "color": 24 * n,
                               "total": 36 * n},
                    "shape": {"name": "cone", "file": "glyphs/cones_shape.bin", "vertices": len(shape_positions),
                              "triangles": len(shape_triangles), "color_domain": "point", "shading": "emission",
                              "layout": shape_layout}}],
        "overlays": [{"name": "bar", "file": "overlays/bar.png",
                      "rect": [OVERLAY_COL / W, OVERLAY_ROW / H, (OVERLAY_COL + OW) / W, (OVERLAY_ROW + OH) / H]}],
    }
    path = os.path.join(folder, "manifest.json")
    with open(path, "w") as f:
        json.dump(manifest, f, indent=1)
    return path, position, vector


def srgb(linear):
    return [12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055 for c in linear]


def pixel_of(x, z):
    """(column, row from the top) of the picture pixel that shows world (x, 0, z)."""
    return int((x + VIEW_W / 2) / VIEW_W * W), int((VIEW_H / 2 - z) / VIEW_H * H)


failures = []


def check(ok, message):
    print(("ok   " if ok else "FAIL ") + message)
    if not ok:
        failures.append(message)


os.makedirs(out_dir, exist_ok=True)
manifest_path, positions, vectors = write_scene(os.path.join(out_dir, "scene"))

bpy.ops.wm.read_factory_settings(use_empty=True)
flowscene_importer.register()
start = time.perf_counter()
result = bpy.ops.import_scene.flowscene(filepath=manifest_path)
depsgraph = bpy.context.evaluated_depsgraph_get()
import_seconds = time.perf_counter() - start
assert result == {"FINISHED"}, result
print(f"import of {len(positions)} glyphs (with the mesh and overlay), geometry evaluated: {import_seconds:.3f} s")
check(import_seconds < 3.0, f"import took {import_seconds:.3f} s (< 3 s)")

# The mesh: one object, two triangles, the colour per face.
mesh_obj = bpy.data.objects.get("section")
check(mesh_obj is not None and mesh_obj.type == "MESH", "one mesh object 'section'")
attr = mesh_obj.data.attributes.get(build.COLOR_ATTRIBUTE)
check(attr is not None and attr.domain == "FACE" and attr.data_type == "FLOAT_COLOR",
      f"mesh has a FACE FLOAT_COLOR attribute '{build.COLOR_ATTRIBUTE}'")
colors = np.zeros(4 * len(attr.data), dtype=np.float32)
attr.data.foreach_get("color", colors)
check(len(mesh_obj.data.polygons) == 2 and np.allclose(colors.reshape(-1, 4)[:, :3], [RED, GREEN]),
      "face colours red, green")
patch = bpy.data.objects.get("patch")
attr = patch.data.attributes.get(build.COLOR_ATTRIBUTE) if patch else None
check(attr is not None and attr.domain == "POINT" and attr.data_type == "FLOAT_COLOR",
      "point-coloured mesh 'patch' has a POINT FLOAT_COLOR attribute")

# The glyphs: one object drawing all instances; the shape alone is hidden from render.
glyph_objs = [o for o in bpy.data.objects if any(m.type == "NODES" and m.name == "flowscene glyphs"
                                                  for m in o.modifiers)]
check(len(glyph_objs) == 1, f"exactly one glyph object (found {len(glyph_objs)})")
glyph_obj = glyph_objs[0]
shape_obj = bpy.data.objects.get("cones shape")
check(shape_obj is not None and shape_obj.hide_render, "glyph shape object exists, hidden from render")
rendered_meshes = sorted(o.name for o in bpy.data.objects if o.type == "MESH" and not o.hide_render)
check(rendered_meshes == ["bar", "cones", "patch", "section"], f"rendered mesh objects {rendered_meshes}")
instances = [(np.array(i.matrix_world, dtype=np.float64)) for i in depsgraph.object_instances
             if i.is_instance and i.parent is not None and i.parent.original == glyph_obj]
check(len(instances) == len(positions), f"{len(instances)} glyph instances evaluated (want {len(positions)})")
# Each instance: origin at its position, +z onto its vector, scaled uniformly by its length.
index = {tuple(np.round(p, 4)): k for k, p in enumerate(positions.astype(np.float64))}
worst = 0.0
for m in instances:
    k = index.get(tuple(np.round(m[:3, 3], 4)))
    if k is None:
        worst = math.inf
        break
    v = vectors[k].astype(np.float64)
    scale = np.linalg.norm(m[:3, :3], axis=0)
    worst = max(worst, np.abs(m[:3, 2] - v).max(), np.abs(scale - np.linalg.norm(v)).max())
check(worst < 1e-5, f"instance transforms follow position, vector and length (worst error {worst:.2e})")

# The overlay: a plane parented to the camera, seen by camera rays only.
overlay = bpy.data.objects.get("bar")
camera = bpy.context.scene.camera
check(overlay is not None and overlay.parent == camera, "overlay plane parented to the camera")
check(overlay is not None and not overlay.visible_shadow and not overlay.visible_diffuse, "overlay casts no shadow")

# Render and read the picture back (rows from the top).
bl_scene = bpy.context.scene
bl_scene.render.filepath = os.path.join(out_dir, "render.png")
start = time.perf_counter()
bpy.ops.render.render(write_still=True)
print(f"render {W}x{H}: {time.perf_counter() - start:.2f} s")
image = bpy.data.images.load(bl_scene.render.filepath)
pixels = np.empty(W * H * 4, dtype=np.float32)
image.pixels.foreach_get(pixels)
pixels = pixels.reshape(H, W, 4)[::-1, :, :3] * 255.0


def expect(col, row, rgb_bytes, what, tolerance=3.0):
    got = pixels[row, col]
    ok = np.abs(got - np.asarray(rgb_bytes)).max() <= tolerance
    check(ok, f"pixel ({col}, {row}) {what}: {np.round(got).astype(int).tolist()} "
              f"want {np.round(rgb_bytes).astype(int).tolist()}")


def linear_to_bytes(rgb):
    return [255.0 * c for c in srgb(rgb)]


def overlay_bytes(c, r, behind):
    """What the picture shows at overlay pixel (c, r) over linear colour `behind`."""
    *rgb, a = overlay_pixel(c, r)
    a /= 255.0
    lin = [a * srgb_to_linear(v / 255.0) + (1 - a) * b for v, b in zip(rgb, behind)]
    return linear_to_bytes(lin)


def srgb_to_linear(c):
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


expect(*pixel_of(-0.57, 0.43), linear_to_bytes(RED), "red triangle")
expect(*pixel_of(-0.93, 0.72), linear_to_bytes(GREEN), "green triangle")
expect(*pixel_of(-0.1, 0.6), linear_to_bytes(BACKGROUND), "background")
expect(*pixel_of(0.35, 0.6), linear_to_bytes(YELLOW), "point-coloured quad")
expect(*pixel_of(-0.8, -0.6), linear_to_bytes(BLUE), "blue glyphs")
expect(*pixel_of(0.4, -0.6), linear_to_bytes(ORANGE), "orange glyphs")
# Overlay: its edges on the picture's pixel edges, every image pixel on one picture pixel.
for c, r in ((0, 0), (1, 0), (6, 0), (11, 0), (0, 19), (11, 19), (4, 10), (5, 10)):
    expect(OVERLAY_COL + c, OVERLAY_ROW + r, overlay_bytes(c, r, BACKGROUND), f"overlay ({c}, {r})")
for c, r in ((0, 20), (5, 39), (7, 30), (10, 35), (11, 30)):
    expect(OVERLAY_COL + c, OVERLAY_ROW + r, overlay_bytes(c, r, ORANGE), f"overlay ({c}, {r}) over glyphs")
for col, row in ((OVERLAY_COL - 1, 10), (OVERLAY_COL + OW, 10), (OVERLAY_COL + 4, OVERLAY_ROW - 1)):
    expect(col, row, linear_to_bytes(BACKGROUND), "just outside the overlay")
expect(OVERLAY_COL + 2, OVERLAY_ROW + OH, linear_to_bytes(ORANGE), "glyphs just below the overlay")

if failures:
    print(f"{len(failures)} check(s) failed", file=sys.stderr)
    sys.exit(1)
print("flowscene meshes, glyphs and overlays imported and rendered")
