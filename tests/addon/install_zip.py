"""Installs the add-on zip into a headless Blender as a user would (Edit >
Preferences > Add-ons > Install), enables it, and imports an exported scene
through its operator: File > Import > flowscene scene.

    blender -b --factory-startup --python-exit-code 1 --python install_zip.py -- ZIP MANIFEST
"""

import os
import sys

import bpy

zip_path, manifest = sys.argv[sys.argv.index("--") + 1:][:2]
# The test runs with BLENDER_USER_SCRIPTS set to a folder of its own, so the
# install lands there and the user's Blender is left alone.
assert os.environ.get("BLENDER_USER_SCRIPTS"), "run with BLENDER_USER_SCRIPTS set"
bpy.ops.preferences.addon_install(filepath=os.path.abspath(zip_path), overwrite=True)
bpy.ops.preferences.addon_enable(module="flowscene_importer")
assert "flowscene_importer" in bpy.context.preferences.addons, "add-on did not enable"
assert hasattr(bpy.ops.import_scene, "flowscene"), "the import operator is missing"

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_enable(module="flowscene_importer")
result = bpy.ops.import_scene.flowscene(filepath=os.path.abspath(manifest))
assert result == {"FINISHED"}, result
names = [o.name for o in bpy.data.objects]
assert any(o.type == "CAMERA" for o in bpy.data.objects), names
assert any(o.type == "VOLUME" for o in bpy.data.objects), names
assert any(o.type == "MESH" for o in bpy.data.objects), names
print("flowscene add-on installed from zip and imported:", ", ".join(sorted(names)))
