"""The sidebar panel (View3D > Sidebar > flowscene): the look parameters of the
active imported object, changeable after import without re-exporting — tube
radius and glyph size (geometry-node inputs), a volume's emission and absorption
and its transfer table (the material's colour ramp), a trace volume's emission,
absorption and param shift (the texture's offset along the lines: animation)."""

import bpy

from . import build, trace_volume


def look_controls(obj):
    """[(label, owner, property path)] that layout.prop draws for obj: what of its
    look can change here. Empty for objects flowscene did not build."""
    controls = []
    for modifier in obj.modifiers:
        if modifier.type != "NODES" or modifier.node_group is None:
            continue
        for socket in modifier.node_group.inputs:
            if socket.name == build.RADIUS_SCALE:
                controls.append(("Tube radius", modifier, f'["{socket.identifier}"]'))
            elif socket.name == build.GLYPH_SCALE:
                controls.append(("Glyph size", modifier, f'["{socket.identifier}"]'))
    materials = obj.data.materials if obj.data is not None and hasattr(obj.data, "materials") else []
    for material in materials:
        if material is None or not material.use_nodes:
            continue
        nodes = material.node_tree.nodes
        emission = nodes.get(build.EMISSION_NODE)
        if emission is not None:
            socket = emission.inputs["Strength"] if emission.type == "EMISSION" else emission.inputs[1]
            controls.append(("Emission", socket, "default_value"))
        absorption = nodes.get(build.ABSORPTION_NODE)
        if absorption is not None:
            controls.append(("Absorption", absorption.inputs[1], "default_value"))
        shift = nodes.get(trace_volume.PARAM_SHIFT_NODE)
        if shift is not None:
            controls.append(("Param shift", shift.inputs[1], "default_value"))
    return controls


def transfer_ramp(obj):
    """The colour-ramp node of a volume's transfer table, or None."""
    materials = obj.data.materials if obj.data is not None and hasattr(obj.data, "materials") else []
    for material in materials:
        if material is not None and material.use_nodes:
            node = material.node_tree.nodes.get(build.TRANSFER_NODE)
            if node is not None:
                return node
    return None


class VIEW3D_PT_flowscene(bpy.types.Panel):
    """Look parameters of the active flowscene object"""

    bl_label = "flowscene"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "flowscene"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        controls = look_controls(obj) if obj is not None else []
        ramp = transfer_ramp(obj) if obj is not None else None
        if not controls and ramp is None:
            layout.label(text="Select an imported tube set, glyph set or volume")
            return
        layout.label(text=obj.name)
        for label, owner, path in controls:
            layout.prop(owner, path, text=label)
        if ramp is not None:
            layout.label(text="Transfer function (colour = E(t), alpha = A(t))")
            layout.template_color_ramp(ramp, "color_ramp", expand=True)
