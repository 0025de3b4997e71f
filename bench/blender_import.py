"""Times the add-on on a large exported scene, headless: parsing (pure Python)
and building (bpy), as the importer does them.

    blender -b --factory-startup --python bench/blender_import.py -- MANIFEST
"""

import os
import sys
import time

import bpy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "blender_addon"))

from flowscene_importer.blender import build  # noqa: E402
from flowscene_importer.io.manifest import load_scene  # noqa: E402

manifest = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
t0 = time.perf_counter()
scene = load_scene(manifest)
t1 = time.perf_counter()
build.build_scene(bpy.context.scene, scene)
t_data = time.perf_counter()
bpy.context.view_layer.update()  # evaluates the tube modifiers: what a render or the viewport would do
t2 = time.perf_counter()
glyphs = sum(g.instance_count for g in scene.glyphs)
if glyphs:
    print(f"flowscene import: {glyphs} glyphs in {len(scene.glyphs)} object(s): parse {t1 - t0:.2f} s, "
          f"build {t_data - t1:.2f} s, instancing {t2 - t_data:.2f} s, total {t2 - t0:.2f} s")
    sys.exit(0)
curves = sum(c.curve_count for c in scene.curves)
points = sum(c.point_count for c in scene.curves)
print(f"flowscene import: {curves} curves, {points} points: parse {t1 - t0:.2f} s, build {t_data - t1:.2f} s, "
      f"tube evaluation {t2 - t_data:.2f} s, total {t2 - t0:.2f} s")
