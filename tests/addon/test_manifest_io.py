"""Plain-Python tests of the add-on's scene reader (no Blender needed).

Reads the demo scene exported by the test fixture (FLOWSCENE_EXPORTED_SCENE) and
checks it against what the manifest promises, then feeds it broken inputs. The
meshes, glyphs, overlays, trace volumes and isosurfaces are read from small scenes
written here.
"""

import array
import json
import math
import os
import shutil
import struct
import sys
import tempfile
import unittest
import zlib

from flowscene_importer.io import detail
from flowscene_importer.io.manifest import (Camera, DepthCue, Glyphs, Isosurface, Mesh, Overlay, SceneReadError,
                                            TraceVolume, TupleAtlas, load_scene)

EXPORTED = os.environ.get("FLOWSCENE_EXPORTED_SCENE", "")


@unittest.skipUnless(EXPORTED and os.path.isfile(os.path.join(EXPORTED, "manifest.json")),
                     "needs FLOWSCENE_EXPORTED_SCENE from the ctest fixture fixture.export_demo")
class ReadExportedDemo(unittest.TestCase):
    def setUp(self):
        self.manifest = os.path.join(EXPORTED, "manifest.json")
        self.scene = load_scene(self.manifest)

    def test_curves_match_manifest(self):
        raw = json.load(open(self.manifest))
        self.assertEqual(len(self.scene.curves), len(raw["curves"]))
        c = self.scene.curves[0]
        self.assertEqual(c.curve_count, raw["curves"][0]["curves"])
        self.assertEqual(c.point_count, raw["curves"][0]["points"])
        self.assertEqual(len(c.positions), 3 * c.point_count)
        self.assertEqual(c.offsets[-1], c.point_count)
        # The demo's streamlines live in the unit cube with radius 0.006.
        self.assertTrue(all(-1e-6 <= v <= 1 + 1e-6 for v in c.positions))
        self.assertTrue(all(abs(r - 0.006) < 1e-7 for r in c.radius))
        self.assertTrue(all(0 <= v <= 1 and math.isfinite(v) for v in c.color))

    def test_volume_and_camera(self):
        self.assertEqual(len(self.scene.volumes), 1)
        v = self.scene.volumes[0]
        self.assertTrue(os.path.isfile(v.path))
        self.assertEqual(v.grid, "density")
        # The density look's transfer table is the identity ramp over [0, 1].
        self.assertEqual(v.value_range, (0.0, 1.0))
        self.assertEqual(v.transfer.t, [0.0, 1.0])
        self.assertEqual(v.transfer.absorption, [0.0, 1.0])
        self.assertEqual(self.scene.render.width, 96)
        self.assertTrue(self.scene.render.validation)
        self.assertGreater(self.scene.camera.fov_horizontal_deg, 0)


class TubeDetail(unittest.TestCase):
    def test_sides_follow_the_pixel_size(self):
        # Camera 2 units from its target with a 90 degree view: a pixel of a
        # 400-pixel image is 2 * 2 * tan(45) / 400 = 0.01 there.
        cam = Camera((0.0, -2.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 90.0)
        self.assertAlmostEqual(detail.pixel_footprint(cam, 400), 0.01)
        self.assertEqual(detail.tube_sides(cam, 400, 0.005), 6)    # half a pixel: the minimum
        self.assertEqual(detail.tube_sides(cam, 400, 0.03), 13)    # 3 px radius: ceil(2 pi 3 / 1.5)
        self.assertEqual(detail.tube_sides(cam, 4000, 0.03), 24)   # 30 px: the maximum
        self.assertLess(detail.tube_sides(cam, 400, 0.03), detail.tube_sides(cam, 800, 0.03))


class RejectBrokenScenes(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp()

    def tearDown(self):
        shutil.rmtree(self.dir)

    def write(self, obj):
        path = os.path.join(self.dir, "manifest.json")
        with open(path, "w") as f:
            f.write(obj if isinstance(obj, str) else json.dumps(obj))
        return path

    def test_not_json(self):
        with self.assertRaisesRegex(SceneReadError, "line 1: not valid JSON"):
            load_scene(self.write("{oops"))

    def test_wrong_version(self):
        with self.assertRaisesRegex(SceneReadError, "manifest_version 7 is not supported"):
            load_scene(self.write({"format": "flowscene-scene", "manifest_version": 7}))

    def test_missing_file(self):
        with self.assertRaisesRegex(SceneReadError, "cannot read"):
            load_scene(os.path.join(self.dir, "absent.json"))

    @unittest.skipUnless(EXPORTED, "needs the exported demo")
    def test_bad_transfer_tables(self):
        shutil.copytree(EXPORTED, os.path.join(self.dir, "s"))
        path = os.path.join(self.dir, "s", "manifest.json")
        good = json.load(open(path))
        for transfer, message in [
                ({"t": [0.0, 0.5], "absorption": [0, 1], "emission": [[0, 0, 0], [1, 1, 1]]}, "from 0 to 1"),
                ({"t": [0.0, 1.0], "absorption": [0], "emission": [[0, 0, 0], [1, 1, 1]]}, "same 2..32"),
                ({"t": [0.0, 1.0], "absorption": [0, 1], "emission": [[0, 0], [1, 1, 1]]}, "should be"),
                ({"t": [0.0, 1.0], "absorption": [0, "x"], "emission": [[0, 0, 0], [1, 1, 1]]}, "numbers")]:
            broken = json.loads(json.dumps(good))
            broken["volumes"][0]["transfer"] = transfer
            with open(path, "w") as f:
                json.dump(broken, f)
            with self.assertRaisesRegex(SceneReadError, message):
                load_scene(path)

    @unittest.skipUnless(EXPORTED, "needs the exported demo")
    def test_truncated_curves(self):
        shutil.copytree(EXPORTED, os.path.join(self.dir, "s"))
        curves = os.path.join(self.dir, "s", "curves", "core.bin")
        with open(curves, "r+b") as f:
            f.truncate(100)
        with self.assertRaisesRegex(SceneReadError, "array needs"):
            load_scene(os.path.join(self.dir, "s", "manifest.json"))


def _packed(*arrays):
    """(bytes, offsets): arrays of (typecode, values) packed little-endian in order."""
    data, offsets = b"", []
    for typecode, values in arrays:
        a = array.array(typecode, values)
        if sys.byteorder != "little":
            a.byteswap()
        offsets.append(len(data))
        data += a.tobytes()
    return data, offsets


def _png(width, height):
    """A tiny RGBA PNG: every pixel opaque mid grey."""
    rows = b"".join(b"\0" + b"\x80\x80\x80\xff" * width for _ in range(height))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def _exr_header(width, height, channels="ABGR"):
    """The header of a 32-bit float OpenEXR image, no pixels: all the reader opens.
    An attribute is name NUL type NUL int32 size, then its value; NUL ends them."""
    def attribute(name, kind, value):
        return name + b"\0" + kind + b"\0" + struct.pack("<i", len(value)) + value

    chlist = b"".join(c.encode() + b"\0" + struct.pack("<iBBBBii", 2, 0, 0, 0, 0, 1, 1) for c in channels) + b"\0"
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    return (b"\x76\x2f\x31\x01" + struct.pack("<i", 2) + attribute(b"channels", b"chlist", chlist)
            + attribute(b"compression", b"compression", b"\3") + attribute(b"dataWindow", b"box2i", window)
            + attribute(b"displayWindow", b"box2i", window) + b"\0")


class WritesManifests:
    """Writes a manifest dict into self.dir and reads it back (or expects a refusal)."""

    def load(self, manifest):
        path = os.path.join(self.dir, "manifest.json")
        with open(path, "w") as f:
            json.dump(manifest, f)
        return load_scene(path)

    def assert_refused(self, manifest, *fragments):
        with self.assertRaises(SceneReadError) as caught:
            self.load(manifest)
        for fragment in fragments:
            self.assertIn(fragment, str(caught.exception))


class ReadMeshesGlyphsOverlays(WritesManifests, unittest.TestCase):
    """meshes[], glyphs[] and overlays[] (docs/manifest.md), from scenes written here."""

    QUAD = [0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1]  # 4 vertices in the plane y = 0
    QUAD_TRIANGLES = [0, 1, 2, 0, 2, 3]
    FACE_COLORS = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]  # red, green

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        for sub in ("meshes", "glyphs", "overlays"):
            os.makedirs(os.path.join(self.dir, sub))

    def tearDown(self):
        shutil.rmtree(self.dir)

    def write_file(self, relative, data):
        with open(os.path.join(self.dir, relative), "wb") as f:
            f.write(data)

    def mesh_entry(self, name, relative, positions, triangles, colors, domain):
        data, (p, t, c) = _packed(("f", positions), ("I", triangles), ("f", colors))
        self.write_file(relative, data)
        return {"name": name, "file": relative, "vertices": len(positions) // 3, "triangles": len(triangles) // 3,
                "color_domain": domain, "shading": "emission",
                "layout": {"byte_order": "little", "positions": p, "triangles": t, "color": c, "total": len(data)}}

    def manifest(self):
        """A scene with one face-coloured quad, 3 glyphs on a tetrahedron shape, one overlay."""
        mesh = self.mesh_entry("section_z", "meshes/section_z.bin", self.QUAD, self.QUAD_TRIANGLES,
                               self.FACE_COLORS, "face")
        shape = self.mesh_entry("arrow_shape", "glyphs/arrows_shape.bin",
                                [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1], [0, 1, 2, 0, 1, 3, 1, 2, 3, 0, 2, 3],
                                [0.0] * 12, "point")
        data, (p, v, c) = _packed(("f", [0, 0, 0, 1, 0, 0, 2, 0, 0]), ("f", [0, 0, 1, 0, 0, 2, 0, 0.5, 0]),
                                  ("f", [1, 0, 0, 0, 1, 0, 0, 0, 1]))
        self.write_file("glyphs/arrows.bin", data)
        glyphs = {"name": "arrows", "file": "glyphs/arrows.bin", "instances": 3, "shading": "diffuse",
                  "layout": {"byte_order": "little", "position": p, "vector": v, "color": c, "total": len(data)},
                  "shape": shape}
        self.write_file("overlays/bar.png", _png(6, 20))
        overlay = {"name": "colorbar_speed", "file": "overlays/bar.png", "rect": [0.84, 0.1, 0.97, 0.9]}
        return {"format": "flowscene-scene", "manifest_version": 1, "scene_name": "parts",
                "bounds": {"min": [0, 0, 0], "max": [1, 1, 1]},
                "camera": {"type": "perspective", "position": [0.5, -2, 0.5], "look_at": [0.5, 0.5, 0.5],
                           "up": [0, 0, 1], "fov_horizontal_deg": 40},
                "lights": [], "render": {"width": 64, "height": 48, "background": [0, 0, 0], "samples": 4,
                                         "validation": True},
                "curves": [], "volumes": [], "meshes": [mesh], "glyphs": [glyphs], "overlays": [overlay]}

    def test_orthographic_camera(self):
        m = self.manifest()
        m["camera"].update({"type": "orthographic", "ortho_width": 1.5})
        scene = self.load(m)
        self.assertTrue(scene.camera.orthographic)
        self.assertEqual(scene.camera.ortho_width, 1.5)
        # One pixel is ortho_width / width anywhere, which sizes the tube profiles.
        self.assertAlmostEqual(detail.pixel_footprint(scene.camera, 300), 0.005)
        del m["camera"]["ortho_width"]
        self.assert_refused(m, "ortho_width")
        m["camera"].update({"type": "fisheye", "ortho_width": 1})
        self.assert_refused(m, "camera.type", "fisheye")

    def test_depth_of_field(self):
        m = self.manifest()
        self.assertEqual(self.load(m).camera.aperture_radius, 0.0)  # a pinhole unless stated
        m["camera"]["depth_of_field"] = {"aperture_radius": 0.02, "focus_distance": 2.5}
        scene = self.load(m)
        self.assertEqual((scene.camera.aperture_radius, scene.camera.focus_distance), (0.02, 2.5))
        m["camera"]["depth_of_field"] = {"aperture_radius": 0.02}
        self.assert_refused(m, "focus_distance")
        m["camera"]["depth_of_field"] = {"aperture_radius": -1, "focus_distance": 2}
        self.assert_refused(m, "depth_of_field")
        m["camera"].update({"type": "orthographic", "ortho_width": 1.5,
                            "depth_of_field": {"aperture_radius": 0.02, "focus_distance": 2}})
        self.assert_refused(m, "perspective")

    def test_good_scene(self):
        scene = self.load(self.manifest())
        self.assertEqual(len(scene.meshes), 1)
        mesh = scene.meshes[0]
        self.assertIsInstance(mesh, Mesh)
        self.assertEqual((mesh.name, mesh.shading, mesh.color_domain), ("section_z", "emission", "face"))
        self.assertEqual((mesh.vertex_count, mesh.triangle_count), (4, 2))
        self.assertEqual(list(mesh.positions), self.QUAD)
        self.assertEqual(list(mesh.triangles), self.QUAD_TRIANGLES)
        self.assertEqual(list(mesh.color), self.FACE_COLORS)

        self.assertEqual(len(scene.glyphs), 1)
        glyphs = scene.glyphs[0]
        self.assertIsInstance(glyphs, Glyphs)
        self.assertEqual((glyphs.name, glyphs.shading, glyphs.instance_count), ("arrows", "diffuse", 3))
        self.assertEqual(list(glyphs.positions), [0, 0, 0, 1, 0, 0, 2, 0, 0])
        self.assertEqual(list(glyphs.vectors), [0, 0, 1, 0, 0, 2, 0, 0.5, 0])
        self.assertEqual(list(glyphs.color), [1, 0, 0, 0, 1, 0, 0, 0, 1])
        self.assertEqual((glyphs.shape.vertex_count, glyphs.shape.triangle_count), (4, 4))
        self.assertEqual(glyphs.shape.color_domain, "point")
        self.assertEqual(len(glyphs.shape.color), 12)

        self.assertEqual(len(scene.overlays), 1)
        overlay = scene.overlays[0]
        self.assertIsInstance(overlay, Overlay)
        self.assertEqual(overlay.name, "colorbar_speed")
        self.assertEqual(overlay.rect, (0.84, 0.1, 0.97, 0.9))
        self.assertEqual(overlay.size, (6, 20))
        self.assertTrue(os.path.isabs(overlay.path) and os.path.isfile(overlay.path))

    def test_point_colours_and_offsets_as_objects(self):
        m = self.manifest()
        m["meshes"][0] = self.mesh_entry("s", "meshes/s.bin", self.QUAD, self.QUAD_TRIANGLES,
                                         [0.25] * 12, "point")
        layout = m["meshes"][0]["layout"]
        for key in ("positions", "triangles", "color"):  # the curve layouts' style is read too
            layout[key] = {"byte_offset": layout[key], "dtype": "float32"}
        mesh = self.load(m).meshes[0]
        self.assertEqual(mesh.color_domain, "point")
        self.assertEqual(list(mesh.color), [0.25] * 12)

    def test_old_manifest_without_the_new_keys(self):
        m = self.manifest()
        for key in ("meshes", "glyphs", "overlays"):
            del m[key]
        scene = self.load(m)
        self.assertEqual((scene.meshes, scene.glyphs, scene.overlays), ([], [], []))

    def test_wrong_file_sizes(self):
        m = self.manifest()
        with open(os.path.join(self.dir, "meshes/section_z.bin"), "ab") as f:
            f.write(b"\0\0\0\0")
        self.assert_refused(m, "section_z.bin", "file is 100 bytes", "'total' says 96")
        m = self.manifest()
        with open(os.path.join(self.dir, "glyphs/arrows.bin"), "r+b") as f:
            f.truncate(100)
        self.assert_refused(m, "arrows.bin", "file is 100 bytes", "'total' says 108")

    def test_layout_disagrees_with_the_counts(self):
        m = self.manifest()
        m["meshes"][0]["layout"]["color"] = 76
        self.assert_refused(m, "meshes[0].layout", "key 'color'", "at byte 76", "starts at byte 72")
        m = self.manifest()
        m["meshes"][0]["triangles"] = 3  # the colours now start later and the total is too small
        self.assert_refused(m, "meshes[0].layout", "key 'color'")
        m = self.manifest()
        m["meshes"][0]["layout"]["total"] = 100
        self.assert_refused(m, "meshes[0].layout", "key 'total' is 100 bytes", "take 96")
        m = self.manifest()
        m["glyphs"][0]["layout"]["vector"] = 0
        self.assert_refused(m, "glyphs[0].layout", "key 'vector'")
        m = self.manifest()
        m["glyphs"][0]["instances"] = 4
        self.assert_refused(m, "glyphs[0].layout", "key 'vector'")
        m = self.manifest()
        m["glyphs"][0]["shape"]["layout"]["triangles"] = 40
        self.assert_refused(m, "glyphs[0].shape.layout", "key 'triangles'")
        m = self.manifest()
        m["meshes"][0]["layout"]["byte_order"] = "big"
        self.assert_refused(m, "meshes[0].layout", "key 'byte_order'")

    def test_triangle_index_out_of_range(self):
        m = self.manifest()
        m["meshes"][0] = self.mesh_entry("bad", "meshes/bad.bin", self.QUAD, [0, 1, 2, 0, 2, 4],
                                         self.FACE_COLORS, "face")
        self.assert_refused(m, "bad.bin", "meshes[0]", "key 'triangles'", "triangle 1 uses vertex 4",
                            "4 vertices")
        m = self.manifest()
        shape = m["glyphs"][0]["shape"]
        m["glyphs"][0]["shape"] = self.mesh_entry("s", shape["file"], [0, 0, 0, 1, 0, 0, 0, 1, 0], [0, 1, 3],
                                                  [0] * 9, "point")
        self.assert_refused(m, "glyphs[0].shape", "key 'triangles'", "uses vertex 3")

    def test_missing_keys(self):
        for part, path, key, where in [
                ("meshes", [], "vertices", "meshes[0]"),
                ("meshes", [], "color_domain", "meshes[0]"),
                ("meshes", [], "layout", "meshes[0]"),
                ("meshes", ["layout"], "triangles", "meshes[0].layout"),
                ("meshes", ["layout"], "total", "meshes[0].layout"),
                ("glyphs", [], "shape", "glyphs[0]"),
                ("glyphs", [], "instances", "glyphs[0]"),
                ("glyphs", ["layout"], "color", "glyphs[0].layout"),
                ("glyphs", ["shape"], "file", "glyphs[0].shape"),
                ("glyphs", ["shape", "layout"], "positions", "glyphs[0].shape.layout"),
                ("overlays", [], "rect", "overlays[0]"),
                ("overlays", [], "file", "overlays[0]")]:
            with self.subTest(part=part, path=path, key=key):
                m = self.manifest()
                obj = m[part][0]
                for step in path:
                    obj = obj[step]
                del obj[key]
                self.assert_refused(m, f"{where}: key '{key}' missing")

    def test_bad_values(self):
        for part, key, value, message in [
                ("meshes", "color_domain", "corner", "key 'color_domain'"),
                ("meshes", "shading", "glossy", "unknown shading 'glossy'"),
                ("meshes", "vertices", -1, "key 'vertices' should not be negative"),
                ("meshes", "triangles", 2.0, "key 'triangles' should be int"),
                ("glyphs", "shading", "flat", "unknown shading 'flat'"),
                ("glyphs", "instances", "3", "key 'instances' should be int")]:
            with self.subTest(part=part, key=key, value=value):
                m = self.manifest()
                m[part][0][key] = value
                self.assert_refused(m, f"{part}[0]", message)

    def test_bad_rect(self):
        for rect in ([0.5, 0.1, 0.4, 0.9], [0.1, 0.9, 0.2, 0.9], [-0.1, 0.1, 0.5, 0.9], [0.1, 0.1, 0.5, 1.2],
                     [0.1, 0.1, 0.5], [0.1, 0.1, 0.5, "x"], "0 0 1 1"):
            with self.subTest(rect=rect):
                m = self.manifest()
                m["overlays"][0]["rect"] = rect
                self.assert_refused(m, "overlays[0]", "key 'rect'")

    def test_bad_overlay_file(self):
        m = self.manifest()
        self.write_file("overlays/bar.png", b"GIF89a not a png at all")
        self.assert_refused(m, "bar.png", "not a PNG", "overlays[0]")
        m["overlays"][0]["file"] = "overlays/absent.png"
        self.assert_refused(m, "absent.png", "cannot read")

    def test_new_keys_must_be_lists(self):
        m = self.manifest()
        m["glyphs"] = {"name": "arrows"}
        self.assert_refused(m, "key 'glyphs' should be list")


class ReadTraceVolumes(WritesManifests, unittest.TestCase):
    """trace_volumes[] (core/scene/manifest.h, TraceVolumeDesc), from scenes written here.
    The reader checks that the .vdb exists but does not open it (Blender does)."""

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        for sub in ("volumes", "appearance"):
            os.makedirs(os.path.join(self.dir, sub))
        with open(os.path.join(self.dir, "volumes", "trace.vdb"), "wb") as f:
            f.write(b"not read by the io layer")
        self.write_png("appearance/trace.png", 64, 16)  # 4 slices of 16 x 16
        # A 5 x 4 x 7 voxel box in 3 x 3 tiles: 15 x 12 pixels.
        self.write_exr("volumes/trace_tuples.exr", 15, 12)
        self.write_exr("volumes/trace_normals.exr", 15, 12, "BGR")

    def tearDown(self):
        shutil.rmtree(self.dir)

    def write_png(self, relative, width, height):
        with open(os.path.join(self.dir, relative), "wb") as f:
            f.write(_png(width, height))

    def write_exr(self, relative, width, height, channels="ABGR"):
        with open(os.path.join(self.dir, relative), "wb") as f:
            f.write(_exr_header(width, height, channels))

    def atlas_entry(self):
        """The entry with a tuple_atlas, as core/scene/manifest.cpp writes it."""
        e = self.entry()
        e["tuple_atlas"] = {"file": "volumes/trace_tuples.exr", "dims": [5, 4, 7], "tiles": [3, 3],
                            "origin": [-0.125, 0, 0.25], "voxel": 0.25, "normal_file": "volumes/trace_normals.exr"}
        return e

    def entry(self):
        """A 3D look as core/scene/manifest.cpp writes it: lighting cue, a clip plane."""
        return {"name": "trace", "file": "volumes/trace.vdb",
                "grids": {"trace_id": "trace_id", "trace_param": "trace_param", "alpha": "alpha",
                          "trace_id2": "trace_id2", "normal": "normal"},
                "appearance": {"file": "appearance/trace.png", "slices": 4, "param_shift": 0.25},
                "emission": 30.0, "absorption": 20, "step_voxels": 0.5,
                "depth_cue": {"type": "lighting", "light": [0, 3, 4], "k_diffuse": 0.9, "specular": [0.4, 0.4, 0.4],
                              "shininess": 24.0, "silhouette_power": 2.0, "silhouette_color": [0, 0, 0],
                              "warm": [1.0, 0.8, 0.45], "cool": [0.08, 0.12, 0.4]},
                "speed_transfer": {"speed_max": 0.3, "low": 0.0, "high": 1.0},
                "clip_planes": [[0.0, -1.0, 0.0, 0.62]]}

    def manifest(self, *entries):
        return {"format": "flowscene-scene", "manifest_version": 1, "scene_name": "trace",
                "bounds": {"min": [0, 0, 0], "max": [1, 1, 1]},
                "camera": {"type": "perspective", "position": [2, -1.6, 1.5], "look_at": [0.5, 0.5, 0.45],
                           "up": [0, 0, 1], "fov_horizontal_deg": 38},
                "lights": [], "render": {"width": 64, "height": 48, "background": [0, 0, 0], "samples": 4,
                                         "validation": True},
                "curves": [], "volumes": [], "trace_volumes": list(entries or [self.entry()])}

    def test_good_entry(self):
        scene = self.load(self.manifest())
        self.assertEqual(len(scene.trace_volumes), 1)
        t = scene.trace_volumes[0]
        self.assertIsInstance(t, TraceVolume)
        self.assertEqual(t.path, os.path.join(self.dir, "volumes", "trace.vdb"))
        self.assertEqual(t.appearance, os.path.join(self.dir, "appearance", "trace.png"))
        self.assertTrue(os.path.isabs(t.path) and os.path.isabs(t.appearance))
        self.assertEqual((t.trace_id, t.trace_param, t.alpha, t.trace_id2, t.normal, t.speed),
                         ("trace_id", "trace_param", "alpha", "trace_id2", "normal", ""))
        self.assertEqual((t.appearance_size, t.slices, t.slice_width, t.param_shift), ((64, 16), 4, 16, 0.25))
        self.assertEqual((t.emission, t.absorption, t.step_voxels), (30.0, 20.0, 0.5))
        self.assertIsInstance(t.absorption, float)
        self.assertIsInstance(t.depth_cue, DepthCue)
        self.assertEqual(t.depth_cue.type, "lighting")
        self.assertEqual(t.depth_cue.k_diffuse, 0.9)
        # The light is stored unit length, as the C++ reader makes it.
        for got, want in zip(t.depth_cue.light, (0.0, 0.6, 0.8)):
            self.assertAlmostEqual(got, want)
        self.assertEqual((t.speed_max, t.speed_low, t.speed_high), (0.3, 0.0, 1.0))
        self.assertEqual(t.clip_planes, [(0.0, -1.0, 0.0, 0.62)])
        self.assertIsNone(t.atlas)  # written before the atlas: Blender reads the grids

    def test_tuple_atlas(self):
        a = self.load(self.manifest(self.atlas_entry())).trace_volumes[0].atlas
        self.assertIsInstance(a, TupleAtlas)
        self.assertEqual(a.path, os.path.join(self.dir, "volumes", "trace_tuples.exr"))
        self.assertEqual(a.normal_path, os.path.join(self.dir, "volumes", "trace_normals.exr"))
        self.assertEqual((a.dims, a.tiles, a.origin, a.voxel), ((5, 4, 7), (3, 3), (-0.125, 0.0, 0.25), 0.25))
        self.assertIsInstance(a.voxel, float)
        self.assertEqual(a.size, (15, 12))
        e = self.atlas_entry()
        del e["tuple_atlas"]["normal_file"]  # no normal grid
        e["tuple_atlas"]["tiles"] = [7, 1]  # one row, exactly nz tiles
        self.write_exr("volumes/trace_tuples.exr", 35, 4)
        a = self.load(self.manifest(e)).trace_volumes[0].atlas
        self.assertEqual((a.normal_path, a.tiles, a.size), ("", (7, 1), (35, 4)))

    def test_tuple_atlas_missing_keys(self):
        for key in ("file", "dims", "tiles", "origin", "voxel"):
            with self.subTest(key=key):
                e = self.atlas_entry()
                del e["tuple_atlas"][key]
                self.assert_refused(self.manifest(e), f"trace_volumes[0].tuple_atlas: key '{key}' missing")

    def test_tuple_atlas_bad_values(self):
        for key, value, fragments in [
                ("dims", [5, 0, 7], ("trace_volumes[0].tuple_atlas", "'dims' should be 3 positive integers")),
                ("dims", [5, 4], ("'dims' should be 3 positive integers",)),
                ("dims", [5, 4, 7.0], ("'dims' should be 3 positive integers",)),
                ("dims", [5, True, 7], ("'dims' should be 3 positive integers",)),
                ("tiles", [3, -3], ("'tiles' should be 2 positive integers",)),
                ("tiles", [9], ("'tiles' should be 2 positive integers",)),
                ("tiles", [3, 2], ("holds 6 slices", "columns * rows >= nz = 7")),
                ("voxel", 0, ("trace_volumes[0].tuple_atlas", "'voxel' must be positive")),
                ("voxel", "0.25", ("key 'voxel' should be float",)),
                ("origin", [0, 0], ("key 'origin' should be 3 numbers",)),
                ("file", 3, ("key 'file' should be str",))]:
            with self.subTest(key=key, value=value):
                e = self.atlas_entry()
                e["tuple_atlas"][key] = value
                self.assert_refused(self.manifest(e), *fragments)
        e = self.entry()
        e["tuple_atlas"] = ["volumes/trace_tuples.exr"]
        self.assert_refused(self.manifest(e), "key 'tuple_atlas' should be dict")

    def test_tuple_atlas_files(self):
        e = self.atlas_entry()
        e["tuple_atlas"]["file"] = "volumes/absent.exr"
        self.assert_refused(self.manifest(e), "absent.exr", "cannot read")
        e = self.atlas_entry()
        e["tuple_atlas"]["normal_file"] = "volumes/absent_normals.exr"
        self.assert_refused(self.manifest(e), "absent_normals.exr", "cannot read")
        # The images must hold columns x rows tiles of nx x ny texels.
        self.write_exr("volumes/trace_normals.exr", 15, 13, "BGR")
        self.assert_refused(self.manifest(self.atlas_entry()), "trace_normals.exr", "15 x 13 pixels",
                            "needs 15 x 12", "3 x 3 tiles of 5 x 4")
        self.write_png("volumes/trace_tuples.exr", 15, 12)
        self.assert_refused(self.manifest(self.atlas_entry()), "trace_tuples.exr", "not an OpenEXR image",
                            "trace_volumes[0].tuple_atlas key 'file'")
        with open(os.path.join(self.dir, "volumes", "trace_tuples.exr"), "wb") as f:
            f.write(b"\x76\x2f\x31\x01" + struct.pack("<i", 2) + b"\0")
        self.assert_refused(self.manifest(self.atlas_entry()), "without a dataWindow")

    def test_optional_grids_and_no_planes(self):
        e = self.entry()
        e["grids"] = {"trace_id": "id", "trace_param": "param", "alpha": "a", "speed": "speed"}
        e["appearance"]["slices"] = 1
        e["depth_cue"]["type"] = "none"
        e["clip_planes"] = []
        second = dict(self.entry(), name="second")
        t, t2 = self.load(self.manifest(e, second)).trace_volumes
        self.assertEqual((t.trace_id, t.trace_param, t.alpha, t.trace_id2, t.normal, t.speed),
                         ("id", "param", "a", "", "", "speed"))
        self.assertEqual((t.slices, t.slice_width, t.clip_planes, t.depth_cue.type), (1, 64, [], "none"))
        self.assertEqual(t2.name, "second")

    def test_old_manifest_without_trace_volumes(self):
        m = self.manifest()
        del m["trace_volumes"]
        self.assertEqual(self.load(m).trace_volumes, [])

    def test_missing_keys(self):
        for path, key, where in [
                ([], "grids", "trace_volumes[0]"),
                ([], "appearance", "trace_volumes[0]"),
                ([], "emission", "trace_volumes[0]"),
                ([], "step_voxels", "trace_volumes[0]"),
                ([], "depth_cue", "trace_volumes[0]"),
                ([], "speed_transfer", "trace_volumes[0]"),
                ([], "clip_planes", "trace_volumes[0]"),
                (["grids"], "alpha", "trace_volumes[0].grids"),
                (["grids"], "trace_param", "trace_volumes[0].grids"),
                (["appearance"], "slices", "trace_volumes[0].appearance"),
                (["appearance"], "param_shift", "trace_volumes[0].appearance"),
                (["depth_cue"], "light", "trace_volumes[0].depth_cue"),
                (["depth_cue"], "cool", "trace_volumes[0].depth_cue"),
                (["speed_transfer"], "speed_max", "trace_volumes[0].speed_transfer"),
                (["speed_transfer"], "high", "trace_volumes[0].speed_transfer")]:
            with self.subTest(path=path, key=key):
                e = self.entry()
                obj = e
                for step in path:
                    obj = obj[step]
                del obj[key]
                self.assert_refused(self.manifest(e), f"{where}: key '{key}' missing")

    def test_bad_values(self):
        def set_in(e, path, value):
            obj = e
            for step in path[:-1]:
                obj = obj[step]
            obj[path[-1]] = value

        for path, value, fragments in [
                (["appearance", "slices"], 0, ("trace_volumes[0].appearance", "'slices' must be at least 1")),
                (["appearance", "slices"], 2.0, ("key 'slices' should be int",)),
                (["appearance", "slices"], 3, ("width 64 is not a multiple of 3 slices",)),
                (["step_voxels"], 0, ("trace_volumes[0]", "'step_voxels' must be positive")),
                (["emission"], "30", ("key 'emission' should be float",)),
                (["grids", "normal"], 7, ("trace_volumes[0].grids", "key 'normal' should be str")),
                (["depth_cue", "type"], "toon", ("unknown cue 'toon'",)),
                (["depth_cue", "light"], [0, 0, 0], ("trace_volumes[0].depth_cue", "'light' must not be zero")),
                (["depth_cue", "warm"], [1, 0.8], ("key 'warm' should be 3 numbers",)),
                (["speed_transfer", "speed_max"], 0.0, ("trace_volumes[0].speed_transfer", "must be positive")),
                (["clip_planes"], [[0, 1, 0]], ("key 'clip_planes'", "[a, b, c, d]")),
                (["clip_planes"], [[0, 1, 0, "x"]], ("key 'clip_planes'",)),
                (["clip_planes"], [0, 1, 0, 0.5], ("key 'clip_planes'",))]:
            with self.subTest(path=path, value=value):
                e = self.entry()
                set_in(e, path, value)
                self.assert_refused(self.manifest(e), *fragments)

    def test_missing_or_broken_files(self):
        e = self.entry()
        e["file"] = "volumes/absent.vdb"
        self.assert_refused(self.manifest(e), "absent.vdb", "trace volume file missing")
        e = self.entry()
        e["appearance"]["file"] = "appearance/absent.png"
        self.assert_refused(self.manifest(e), "absent.png", "cannot read")
        with open(os.path.join(self.dir, "appearance", "trace.png"), "wb") as f:
            f.write(b"GIF89a not a png at all")
        self.assert_refused(self.manifest(), "trace.png", "not a PNG", "trace_volumes[0].appearance")

    def test_trace_volumes_must_be_a_list(self):
        m = self.manifest()
        m["trace_volumes"] = self.entry()
        self.assert_refused(m, "key 'trace_volumes' should be list")



class ReadIsosurfaces(WritesManifests, unittest.TestCase):
    """isosurfaces[] (core/scene/manifest.h, IsosurfaceDesc), from scenes written here.
    The reader checks that the .vdb exists but does not open it (Blender does)."""

    def setUp(self):
        self.dir = tempfile.mkdtemp()
        os.makedirs(os.path.join(self.dir, "isosurfaces"))
        with open(os.path.join(self.dir, "isosurfaces", "iso_vorticity.vdb"), "wb") as f:
            f.write(b"not read by the io layer")

    def tearDown(self):
        shutil.rmtree(self.dir)

    def entry(self):
        """A diffuse isosurface as core/scene/manifest.cpp writes it."""
        return {"name": "iso_vorticity", "file": "isosurfaces/iso_vorticity.vdb", "grid": "iso_vorticity",
                "level": 8, "color": [0.85, 0.5, 0.3], "shading": "diffuse", "specular": 0.25,
                "shininess": 40.0, "step_voxels": 0.5}

    def manifest(self, *entries):
        return {"format": "flowscene-scene", "manifest_version": 1, "scene_name": "iso",
                "bounds": {"min": [0, 0, 0], "max": [1, 1, 1]},
                "camera": {"type": "perspective", "position": [1.9, -1.5, 1.25], "look_at": [0.5, 0.5, 0.45],
                           "up": [0, 0, 1], "fov_horizontal_deg": 38},
                "lights": [{"type": "sun", "direction": [-0.5, 0.8, -1], "color": [1, 1, 1], "intensity": 3}],
                "render": {"width": 64, "height": 48, "background": [0, 0, 0], "samples": 4, "validation": False},
                "curves": [], "volumes": [], "isosurfaces": list(entries or [self.entry()])}

    def test_good_entry(self):
        scene = self.load(self.manifest())
        self.assertEqual(len(scene.isosurfaces), 1)
        iso = scene.isosurfaces[0]
        self.assertIsInstance(iso, Isosurface)
        self.assertEqual(iso.path, os.path.join(self.dir, "isosurfaces", "iso_vorticity.vdb"))
        self.assertTrue(os.path.isabs(iso.path))
        self.assertEqual((iso.name, iso.grid, iso.shading), ("iso_vorticity", "iso_vorticity", "diffuse"))
        self.assertEqual((iso.level, iso.specular, iso.shininess, iso.step_voxels), (8.0, 0.25, 40.0, 0.5))
        self.assertIsInstance(iso.level, float)  # written as an integer, read as a number
        self.assertEqual(iso.color, (0.85, 0.5, 0.3))

    def test_emission_and_no_highlight(self):
        e = dict(self.entry(), name="validation", shading="emission", specular=0, shininess=1, level=-0.5)
        second = dict(self.entry(), name="second")
        iso, iso2 = self.load(self.manifest(e, second)).isosurfaces
        self.assertEqual((iso.name, iso.shading, iso.specular, iso.shininess, iso.level),
                         ("validation", "emission", 0.0, 1.0, -0.5))
        self.assertEqual(iso2.name, "second")

    def test_old_manifest_without_isosurfaces(self):
        m = self.manifest()
        del m["isosurfaces"]
        self.assertEqual(self.load(m).isosurfaces, [])

    def test_missing_keys(self):
        for key in ("name", "file", "grid", "level", "color", "shading", "specular", "shininess", "step_voxels"):
            with self.subTest(key=key):
                e = self.entry()
                del e[key]
                self.assert_refused(self.manifest(self.entry(), e), f"isosurfaces[1]: key '{key}' missing")

    def test_bad_values(self):
        for key, value, fragments in [
                ("name", 3, ("key 'name' should be str",)),
                ("grid", None, ("key 'grid' should be str",)),
                ("level", "8", ("key 'level' should be float",)),
                ("level", True, ("key 'level' should be float",)),
                ("level", float("nan"), ("key 'level' must be a finite number",)),
                ("color", [0.85, 0.5], ("key 'color' should be 3 numbers",)),
                ("color", "orange", ("key 'color' should be list",)),
                ("shading", "glossy", ("unknown shading 'glossy'",)),
                ("shading", 1, ("key 'shading' should be str",)),
                ("specular", -0.1, ("key 'specular' must not be negative",)),
                ("specular", float("nan"), ("key 'specular' must not be negative",)),
                ("shininess", 0.5, ("key 'shininess' must be at least 1",)),
                ("shininess", "40", ("key 'shininess' should be float",)),
                ("step_voxels", 0, ("key 'step_voxels' must be positive",)),
                ("step_voxels", -0.5, ("key 'step_voxels' must be positive",))]:
            with self.subTest(key=key, value=value):
                e = self.entry()
                e[key] = value
                self.assert_refused(self.manifest(e), "isosurfaces[0]", *fragments)

    def test_missing_file(self):
        e = self.entry()
        e["file"] = "isosurfaces/absent.vdb"
        self.assert_refused(self.manifest(e), "absent.vdb", "isosurface file missing", "isosurfaces[0] key 'file'")
        e["file"] = "isosurfaces"  # a folder is no .vdb
        self.assert_refused(self.manifest(e), "isosurface file missing")

    def test_isosurfaces_must_be_a_list(self):
        m = self.manifest()
        m["isosurfaces"] = self.entry()
        self.assert_refused(m, "key 'isosurfaces' should be list")
        m["isosurfaces"] = ["isosurfaces/iso_vorticity.vdb"]
        self.assert_refused(m, "isosurfaces[0]: key 'name' missing")


if __name__ == "__main__":
    unittest.main()
