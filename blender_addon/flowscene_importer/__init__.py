"""flowscene importer: File > Import > flowscene scene (.json).

Reads a scene exported by flowscene (manifest.json, curve files, OpenVDB volumes)
and builds it: tubes with per-point radius and colour, volumes with
emission-absorption materials, camera, lights and world.

Layout: ``io`` parses the exported files with no bpy (plain-Python testable);
``blender`` builds Blender data and holds the sidebar panel that changes the looks
after import; ``operators`` holds the thin import operator.
"""

bl_info = {
    "name": "flowscene importer",
    "author": "flowscene developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > flowscene scene (.json); View3D > Sidebar > flowscene",
    "description": "Import vector-field scenes exported by flowscene (streamline tubes, VDB volumes, sections, instanced arrows, colour bars, camera)",
    "category": "Import-Export",
}

try:
    import bpy
except ModuleNotFoundError:  # plain Python, e.g. the io tests: only flowscene_importer.io is usable
    bpy = None

if bpy is not None:
    from . import operators
    from .blender import panel

    classes = (operators.IMPORT_SCENE_OT_flowscene, panel.VIEW3D_PT_flowscene)

    def menu_import(self, context):
        self.layout.operator(operators.IMPORT_SCENE_OT_flowscene.bl_idname, text="flowscene scene (.json)")

    def register():
        for cls in classes:
            bpy.utils.register_class(cls)
        bpy.types.TOPBAR_MT_file_import.append(menu_import)

    def unregister():
        bpy.types.TOPBAR_MT_file_import.remove(menu_import)
        for cls in reversed(classes):
            bpy.utils.unregister_class(cls)
