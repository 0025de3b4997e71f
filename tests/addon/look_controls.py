"""The sidebar panel's controls in the real Blender: imports the exported demo (40
tubes and a density volume), finds the panel's controls on the built objects, and
checks that each changes what it says: doubling the tube radius doubles how far
the evaluated tubes reach beyond their centre lines; doubling a volume's emission
brightens a render of it.

    blender -b --factory-startup --python-exit-code 1 --python look_controls.py -- ADDON_DIR MANIFEST OUTDIR
"""

import os
import sys

import bpy
import numpy as np

addon_dir, manifest, out_dir = (os.path.abspath(a) for a in sys.argv[sys.argv.index("--") + 1:][:3])
sys.dont_write_bytecode = True
sys.path.insert(0, addon_dir)

import flowscene_importer  # noqa: E402
from flowscene_importer.blender import panel  # noqa: E402

flowscene_importer.register()
assert "VIEW3D_PT_flowscene" in dir(bpy.types), "the sidebar panel is not registered"
bpy.ops.wm.read_homefile(use_empty=True)
assert bpy.ops.import_scene.flowscene(filepath=manifest) == {"FINISHED"}
scene = bpy.context.scene

tubes = [o for o in scene.objects if any(label == "Tube radius" for label, _, _ in panel.look_controls(o))]
volumes = [o for o in scene.objects if o.type == "VOLUME"]
assert tubes and volumes, (tubes, volumes)
assert panel.transfer_ramp(volumes[0]) is not None, "no transfer ramp on the volume"
assert not panel.look_controls(scene.camera), "the camera has no look controls"


def reach(obj):
    """How far the evaluated tubes reach beyond the centre lines' box, per axis."""
    deps = bpy.context.evaluated_depsgraph_get()
    mesh = obj.evaluated_get(deps).to_mesh()
    tube = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", tube)
    centre = np.empty(3 * len(obj.data.vertices))
    obj.data.vertices.foreach_get("co", centre)
    tube, centre = tube.reshape(-1, 3), centre.reshape(-1, 3)
    return np.concatenate([tube.max(0) - centre.max(0), centre.min(0) - tube.min(0)])


obj = tubes[0]
_, owner, path = next(c for c in panel.look_controls(obj) if c[0] == "Tube radius")
before = reach(obj)
owner[path[2:-2]] = 2.0  # '["Input_2"]' -> the modifier input's identifier
obj.update_tag()
after = reach(obj)
ratio = after / before
assert np.all(np.abs(ratio - 2.0) < 0.05), ("tube radius x2 changed the reach by", ratio)

# The volume alone, a tiny render before and after doubling its emission.
for o in scene.objects:
    o.hide_render = o.type not in ("VOLUME", "CAMERA")
scene.render.resolution_x, scene.render.resolution_y = 24, 18
scene.cycles.samples = 4
os.makedirs(out_dir, exist_ok=True)


def mean_brightness(name):
    path = os.path.join(out_dir, name)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    pixels = np.array(image.pixels[:]).reshape(-1, 4)
    return float(pixels[:, :3].mean())


_, socket, prop = next(c for c in panel.look_controls(volumes[0]) if c[0] == "Emission")
base = mean_brightness("volume_1x.png")
setattr(socket, prop, 2.0 * getattr(socket, prop))
brighter = mean_brightness("volume_2x.png")
assert brighter - base > 0.02, ("emission x2 did not brighten the volume", base, brighter)  # 5 levels of 255
print(f"look controls: tube radius x2 -> reach x{ratio.mean():.3f}; emission x2 -> brightness {base:.4f} -> "
      f"{brighter:.4f}")
