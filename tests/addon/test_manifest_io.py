"""Plain-Python tests of the add-on's scene reader (no Blender needed).

Reads the demo scene exported by the test fixture (FLOWSCENE_EXPORTED_SCENE) and
checks it against what the manifest promises, then feeds it broken inputs.
"""

import json
import math
import os
import shutil
import tempfile
import unittest

from flowscene_importer.io import detail
from flowscene_importer.io.manifest import Camera, SceneReadError, load_scene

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


if __name__ == "__main__":
    unittest.main()
