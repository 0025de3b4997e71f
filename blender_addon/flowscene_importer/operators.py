"""The import operator: a thin shell over io.manifest and blender.build."""

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from .blender import build
from .io.manifest import SceneReadError, load_scene


class IMPORT_SCENE_OT_flowscene(bpy.types.Operator, ImportHelper):
    """Import a scene exported by flowscene (manifest.json)"""

    bl_idname = "import_scene.flowscene"
    bl_label = "Import flowscene scene"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    set_render: BoolProperty(
        name="Use the scene's render settings",
        description="Set Cycles, resolution, samples and the Standard view transform from the exported scene, "
                    "so renders match flowscene's reference images",
        default=True,
    )

    def execute(self, context):
        try:
            scene = load_scene(self.filepath)
        except SceneReadError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        build.build_scene(context.scene, scene)
        if self.set_render:
            build.configure_render(context.scene, scene)
        self.report({"INFO"}, f"flowscene: imported '{scene.name}' ({len(scene.curves)} curve sets, "
                              f"{len(scene.volumes)} volumes, {len(scene.meshes)} meshes, "
                              f"{len(scene.glyphs)} glyph sets, {len(scene.overlays)} overlays)")
        return {"FINISHED"}
