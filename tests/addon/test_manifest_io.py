"""Plain-Python tests of the add-on's scene reader (no Blender needed).

Reads the demo scene exported by the test fixture (FLOWSCENE_EXPORTED_SCENE) and
checks it against what the manifest promises, then feeds it broken inputs. The
meshes, glyphs and overlays are read from small scenes written here.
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
from flowscene_importer.io.manifest import Camera, Glyphs, Mesh, Overlay, SceneReadError, load_scene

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


class ReadMeshesGlyphsOverlays(unittest.TestCase):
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


if __name__ == "__main__":
    unittest.main()
