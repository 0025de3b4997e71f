"""Renders an exported flowscene scene with Cycles, headless.

    blender -b --factory-startup --python-exit-code 1 --python render_headless.py -- \
        --manifest OUT/manifest.json --out OUT/blender.png [--samples N]

Imports the scene with the add-on's own importer (the same code as File > Import),
configures Cycles for comparison with the reference ray caster and writes the image.
"""

import argparse
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from flowscene_importer.blender import build  # noqa: E402
from flowscene_importer.io.manifest import SceneReadError, load_scene  # noqa: E402


def main(argv):
    parser = argparse.ArgumentParser(prog="render_headless.py")
    parser.add_argument("--manifest", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--samples", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        scene = load_scene(args.manifest)
    except SceneReadError as e:
        print(f"flowscene: {e}", file=sys.stderr)
        sys.exit(1)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bl_scene = bpy.context.scene
    build.build_scene(bl_scene, scene)
    build.configure_render(bl_scene, scene, args.samples or None)
    bl_scene.render.filepath = os.path.abspath(args.out)
    bpy.ops.render.render(write_still=True)
    if not os.path.isfile(bl_scene.render.filepath):
        print(f"flowscene: Blender wrote no image at {bl_scene.render.filepath}", file=sys.stderr)
        sys.exit(1)


main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
