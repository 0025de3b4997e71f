"""Builds Blender objects from a parsed flowscene scene (io.manifest.Scene).

Curves become one mesh of edges per curve set (built with numpy and foreach_set,
no per-point Python loops) swept into tubes by a geometry-nodes modifier that
reads the per-point "radius" and colour attributes; meshes are triangle meshes
with a per-face or per-vertex colour attribute; glyphs are one object of points
whose geometry-nodes modifier instances the glyph shape on every point; overlays
are image planes parented to the camera that cover their rect of the picture;
volumes are VDB objects with an emission-absorption material, trace volumes VDB
objects whose material looks their appearance texture up (blender/trace_volume.py);
isosurfaces are meshes that geometry nodes extract from their VDB at render time;
camera, lights and world follow the manifest. Validation scenes use emission-only materials so that
Cycles' image can be compared with flowscene's reference ray caster.
"""

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..io import detail

# The colour attribute of tubes, meshes and glyphs. Not "color": Cycles reads an
# Attribute node named "color" as its standard volume-colour attribute (black on
# a mesh), so a mesh attribute of that name never reaches the material.
COLOR_ATTRIBUTE = "flowscene_color"

# What the sidebar panel (blender/panel.py) can change after import: geometry-node
# inputs of tubes and glyphs, and named nodes of the volume materials.
RADIUS_SCALE = "Radius Scale"
GLYPH_SCALE = "Glyph Scale"
EMISSION_NODE = "flowscene emission"      # its emission factor: Strength, or input 1 of a multiply
ABSORPTION_NODE = "flowscene absorption"  # a multiply: input 1 is the absorption coefficient
TRANSFER_NODE = "flowscene transfer"      # the colour ramp holding the transfer table


def _geometry_group(name):
    """A geometry-nodes tree with one geometry in and out: the tree, its nodes and
    links, and the group input and output nodes."""
    ng = bpy.data.node_groups.new(name, "GeometryNodeTree")
    ng.inputs.new("NodeSocketGeometry", "Geometry")
    ng.outputs.new("NodeSocketGeometry", "Geometry")
    nodes = ng.nodes
    return ng, nodes, ng.links, nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")


def _tube_node_group(name, material, sides):
    """Geometry nodes: mesh edges -> curves -> radius from attribute -> tube mesh.

    The material is set inside the tree: converting a mesh to curves drops the
    mesh's material slots.
    """
    ng, nodes, links, group_in, group_out = _geometry_group(name)
    scale_socket = ng.inputs.new("NodeSocketFloat", RADIUS_SCALE)  # the sidebar panel's control
    scale_socket.default_value, scale_socket.min_value = 1.0, 0.0
    to_curve = nodes.new("GeometryNodeMeshToCurve")
    radius = nodes.new("GeometryNodeInputNamedAttribute")
    radius.data_type = "FLOAT"
    radius.inputs["Name"].default_value = "radius"
    scaled = nodes.new("ShaderNodeMath")
    scaled.operation = "MULTIPLY"
    set_radius = nodes.new("GeometryNodeSetCurveRadius")
    profile = nodes.new("GeometryNodeCurvePrimitiveCircle")
    profile.inputs["Resolution"].default_value = sides
    profile.inputs["Radius"].default_value = 1.0  # scaled by each point's radius
    to_mesh = nodes.new("GeometryNodeCurveToMesh")
    to_mesh.inputs["Fill Caps"].default_value = True
    smooth = nodes.new("GeometryNodeSetShadeSmooth")
    set_material = nodes.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = material

    radius_out = next(s for s in radius.outputs if s.enabled and s.type == "VALUE")
    links.new(group_in.outputs["Geometry"], to_curve.inputs["Mesh"])
    links.new(to_curve.outputs["Curve"], set_radius.inputs["Curve"])
    links.new(radius_out, scaled.inputs[0])
    links.new(group_in.outputs[RADIUS_SCALE], scaled.inputs[1])
    links.new(scaled.outputs["Value"], set_radius.inputs["Radius"])
    links.new(set_radius.outputs["Curve"], to_mesh.inputs["Curve"])
    links.new(profile.outputs["Curve"], to_mesh.inputs["Profile Curve"])
    links.new(to_mesh.outputs["Mesh"], smooth.inputs["Geometry"])
    links.new(smooth.outputs["Geometry"], set_material.inputs["Geometry"])
    links.new(set_material.outputs["Geometry"], group_out.inputs["Geometry"])
    return ng


def _not_a_light(mat):
    """Keeps an emitting material from being sampled as a light source (Blender 3.4's
    material setting; later versions replaced it, so it is set only where it exists)."""
    if hasattr(mat.cycles, "sample_as_light"):
        mat.cycles.sample_as_light = False


def _styled(mat, color_socket, shader_socket, style):
    """The scene's illustration style (io.manifest.SurfaceStyle) over a surface
    shader: tone shading replaces it by an Emission of w (warm + beta C) + (1 - w)
    (cool + alpha C), w = (1 + N.L)/2; silhouettes mix it with an Emission of the
    silhouette colour by s = |N.E|^p. Geometry's Normal (world space, the smooth
    one on smooth faces, turned to face the viewer) and Incoming (towards the eye)
    give N and E. Returns the shader socket to use."""
    if style is None or not (style.tone or style.silhouette):
        return shader_socket
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    # Emitting surfaces are not light sources here: sampled as lights, they compete
    # with the suns for samples and leave the picture noisier.
    _not_a_light(mat)
    geometry = nodes.new("ShaderNodeNewGeometry")

    def dot(vector_socket, constant=None):
        node = nodes.new("ShaderNodeVectorMath")
        node.operation = "DOT_PRODUCT"
        links.new(vector_socket, node.inputs[0])
        if constant is None:
            links.new(geometry.outputs["Incoming"], node.inputs[1])
        else:
            node.inputs[1].default_value = constant
        return node.outputs["Value"]

    def math_node(operation, a, b=None, c=None):
        node = nodes.new("ShaderNodeMath")
        node.operation = operation
        for i, v in enumerate((a, b, c)):
            if v is None:
                continue
            if isinstance(v, (int, float)):
                node.inputs[i].default_value = v
            else:
                links.new(v, node.inputs[i])
        return node.outputs["Value"]

    if style.tone:
        w = math_node("MULTIPLY_ADD", dot(geometry.outputs["Normal"], style.light), 0.5, 0.5)
        parts = []
        for scale, offset in ((style.alpha, style.cool), (style.beta, style.warm)):
            part = nodes.new("ShaderNodeVectorMath")  # scale * C + offset
            part.operation = "MULTIPLY_ADD"
            links.new(color_socket, part.inputs[0])
            part.inputs[1].default_value = (scale, scale, scale)
            part.inputs[2].default_value = offset
            parts.append(part.outputs["Vector"])
        mix = nodes.new("ShaderNodeMixRGB")  # (1 - w) cool part + w warm part
        mix.blend_type = "MIX"
        links.new(w, mix.inputs["Fac"])
        links.new(parts[0], mix.inputs["Color1"])
        links.new(parts[1], mix.inputs["Color2"])
        toned = nodes.new("ShaderNodeEmission")
        toned.inputs["Strength"].default_value = 1.0
        links.new(mix.outputs["Color"], toned.inputs["Color"])
        shader_socket = toned.outputs["Emission"]
    if style.silhouette:
        s = math_node("POWER", math_node("ABSOLUTE", dot(geometry.outputs["Normal"])), style.silhouette_power)
        outline = nodes.new("ShaderNodeEmission")
        outline.inputs["Color"].default_value = (*style.silhouette_color, 1.0)
        outline.inputs["Strength"].default_value = 1.0
        mix = nodes.new("ShaderNodeMixShader")  # (1 - s) outline + s surface
        links.new(s, mix.inputs["Fac"])
        links.new(outline.outputs["Emission"], mix.inputs[1])
        links.new(shader_socket, mix.inputs[2])
        shader_socket = mix.outputs["Shader"]
    return shader_socket


def _color_material(name, shading, attribute_name, attribute_type="GEOMETRY", style=None):
    """A material whose colour is an attribute: Emission of strength 1 (the stored
    colour, unlit) or a Principled BSDF with it as base colour and no specular
    layer: the shared diffuse model (docs/manifest.md), so a light behind the
    object glancing off a section does not wash it out as a glossy layer would."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    mat.use_backface_culling = False
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_type = attribute_type
    attr.attribute_name = attribute_name
    if shading == "emission":
        shader = nodes.new("ShaderNodeEmission")
        shader.inputs["Strength"].default_value = 1.0
        links.new(attr.outputs["Color"], shader.inputs["Color"])
        surface = shader.outputs["Emission"]
    else:
        shader = nodes.new("ShaderNodeBsdfPrincipled")
        shader.inputs["Roughness"].default_value = 0.45
        shader.inputs["Specular"].default_value = 0.0
        links.new(attr.outputs["Color"], shader.inputs["Base Color"])
        surface = shader.outputs["BSDF"]
    links.new(_styled(mat, attr.outputs["Color"], surface, style), out.inputs["Surface"])
    return mat


def _tube_material(name, shading, style=None):
    return _color_material(name, shading, COLOR_ATTRIBUTE, style=style)


def build_curves(curves, collection, sides=24, style=None):
    """One object per curve set: a mesh of edges with a tube modifier whose circle
    has `sides` sides (detail.tube_sides: what the image needs)."""
    positions = np.frombuffer(curves.positions, dtype=np.float32)
    offsets = np.frombuffer(curves.offsets, dtype=np.uint32).astype(np.int64)
    n = curves.point_count
    # Edge i -> i+1 exists unless i+1 starts a new curve.
    starts = np.zeros(n + 1, dtype=bool)
    starts[offsets] = True
    first = np.nonzero(~starts[1:n])[0].astype(np.int32)
    edges = np.empty((first.size, 2), dtype=np.int32)
    edges[:, 0] = first
    edges[:, 1] = first + 1

    mesh = bpy.data.meshes.new(curves.name)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", positions)
    mesh.edges.add(first.size)
    mesh.edges.foreach_set("vertices", edges.ravel())
    radius = mesh.attributes.new("radius", "FLOAT", "POINT")
    radius.data.foreach_set("value", np.frombuffer(curves.radius, dtype=np.float32))
    rgba = np.ones((n, 4), dtype=np.float32)
    rgba[:, :3] = np.frombuffer(curves.color, dtype=np.float32).reshape(n, 3)
    color = mesh.attributes.new(COLOR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    color.data.foreach_set("color", rgba.ravel())
    mesh.update()

    obj = bpy.data.objects.new(curves.name, mesh)
    modifier = obj.modifiers.new("flowscene tubes", "NODES")
    material = _tube_material(f"{curves.name} tubes", curves.shading, style)
    modifier.node_group = _tube_node_group(f"{curves.name} tubes", material, sides)
    obj.data.materials.append(material)
    collection.objects.link(obj)
    return obj


def _rgba(color, n):
    """n linear RGB triples as RGBA rows (alpha 1), the layout of FLOAT_COLOR data."""
    rgba = np.ones((n, 4), dtype=np.float32)
    rgba[:, :3] = np.frombuffer(color, dtype=np.float32).reshape(n, 3)
    return rgba


def _triangle_mesh(name, mesh):
    """Mesh data of `mesh`'s vertices and triangles, filled with foreach_set."""
    nv, nt = mesh.vertex_count, mesh.triangle_count
    data = bpy.data.meshes.new(name)
    data.vertices.add(nv)
    data.vertices.foreach_set("co", np.frombuffer(mesh.positions, dtype=np.float32))
    data.loops.add(3 * nt)
    data.loops.foreach_set("vertex_index", np.frombuffer(mesh.triangles, dtype=np.uint32).astype(np.int32))
    data.polygons.add(nt)
    data.polygons.foreach_set("loop_start", np.arange(0, 3 * nt, 3, dtype=np.int32))
    data.polygons.foreach_set("loop_total", np.full(nt, 3, dtype=np.int32))
    data.update(calc_edges=True)
    return data


def build_mesh(mesh, collection, style=None):
    """One mesh object: the triangles with a FLOAT_COLOR attribute (COLOR_ATTRIBUTE)
    on the FACE or POINT domain, read by the material's Attribute node: Emission of
    strength 1 or a Principled BSDF. Cycles draws both sides (no backface culling)."""
    data = _triangle_mesh(mesh.name, mesh)
    domain = "FACE" if mesh.color_domain == "face" else "POINT"
    n = mesh.triangle_count if domain == "FACE" else mesh.vertex_count
    color = data.attributes.new(COLOR_ATTRIBUTE, "FLOAT_COLOR", domain)
    color.data.foreach_set("color", _rgba(mesh.color, n).ravel())
    data.update()
    data.materials.append(_color_material(f"{mesh.name} colour", mesh.shading, COLOR_ATTRIBUTE, style=style))
    obj = bpy.data.objects.new(mesh.name, data)
    collection.objects.link(obj)
    return obj


def _glyph_node_group(name, shape_object, material):
    """Geometry nodes: one instance of the shape on each point, its +z aligned with
    the point's 'vector' and scaled uniformly by its length. The instances stay
    instances (nothing is copied per glyph); Instance on Points moves the points'
    colour attribute onto the instances, where the material's Attribute node of
    type Instancer reads it."""
    ng, nodes, links, group_in, group_out = _geometry_group(name)
    scale_socket = ng.inputs.new("NodeSocketFloat", GLYPH_SCALE)  # the sidebar panel's control
    scale_socket.default_value, scale_socket.min_value = 1.0, 0.0
    shape = nodes.new("GeometryNodeObjectInfo")
    shape.transform_space = "ORIGINAL"
    shape.inputs["Object"].default_value = shape_object
    set_material = nodes.new("GeometryNodeSetMaterial")  # on the shape, before instancing
    set_material.inputs["Material"].default_value = material
    vector = nodes.new("GeometryNodeInputNamedAttribute")
    vector.data_type = "FLOAT_VECTOR"
    vector.inputs["Name"].default_value = "vector"
    vector_out = next(s for s in vector.outputs if s.enabled and s.type == "VECTOR")
    align = nodes.new("FunctionNodeAlignEulerToVector")
    align.axis = "Z"
    length = nodes.new("ShaderNodeVectorMath")
    length.operation = "LENGTH"
    instance = nodes.new("GeometryNodeInstanceOnPoints")

    links.new(group_in.outputs["Geometry"], instance.inputs["Points"])
    links.new(shape.outputs["Geometry"], set_material.inputs["Geometry"])
    links.new(set_material.outputs["Geometry"], instance.inputs["Instance"])
    links.new(vector_out, align.inputs["Vector"])
    links.new(align.outputs["Rotation"], instance.inputs["Rotation"])
    links.new(vector_out, length.inputs[0])
    scaled = nodes.new("ShaderNodeMath")
    scaled.operation = "MULTIPLY"
    links.new(length.outputs["Value"], scaled.inputs[0])
    links.new(group_in.outputs[GLYPH_SCALE], scaled.inputs[1])
    links.new(scaled.outputs["Value"], instance.inputs["Scale"])  # float -> uniform scale
    links.new(instance.outputs["Instances"], group_out.inputs["Geometry"])
    return ng


def build_glyphs(glyphs, collection, style=None):
    """ONE object for all glyphs: a mesh of loose points carrying the attributes
    'vector' (FLOAT_VECTOR) and COLOR_ATTRIBUTE (FLOAT_COLOR), whose geometry-nodes
    modifier instances the shape object (hidden from render) on every point.
    Everything is filled with foreach_set: 10,000 glyphs import in milliseconds.
    Returns the glyph object."""
    shape_obj = bpy.data.objects.new(f"{glyphs.name} shape", _triangle_mesh(f"{glyphs.name} shape", glyphs.shape))
    shape_obj.hide_render = True
    collection.objects.link(shape_obj)
    try:
        shape_obj.hide_set(True)  # no stray glyph at the origin in the viewport either
    except RuntimeError:  # the collection is not in the active view layer
        pass

    n = glyphs.instance_count
    data = bpy.data.meshes.new(glyphs.name)
    data.vertices.add(n)
    data.vertices.foreach_set("co", np.frombuffer(glyphs.positions, dtype=np.float32))
    vector = data.attributes.new("vector", "FLOAT_VECTOR", "POINT")
    vector.data.foreach_set("vector", np.frombuffer(glyphs.vectors, dtype=np.float32))
    color = data.attributes.new(COLOR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    color.data.foreach_set("color", _rgba(glyphs.color, n).ravel())
    data.update()
    material = _color_material(f"{glyphs.name} colour", glyphs.shading, COLOR_ATTRIBUTE, "INSTANCER", style)
    data.materials.append(material)
    obj = bpy.data.objects.new(glyphs.name, data)
    modifier = obj.modifiers.new("flowscene glyphs", "NODES")
    modifier.node_group = _glyph_node_group(f"{glyphs.name} glyphs", shape_obj, material)
    collection.objects.link(obj)
    return obj


def build_overlay(overlay, camera_object, scene, distance=None):
    """A plane parented to the camera that covers overlay.rect of the picture exactly,
    showing the PNG unlit (emission 1 mixed with transparency by its alpha),
    seen by camera rays only. `scene` is the parsed flowscene Scene (picture aspect)."""
    cam = camera_object.data
    if distance is None:
        # Close enough that nothing in the scene is in front of it, far enough that
        # float32 world coordinates place its edges well within a pixel.
        target = (Vector(scene.camera.position) - Vector(scene.camera.look_at)).length
        distance = max(0.02 * target, 20.0 * cam.clip_start)
    # Sensor fit Horizontal: the picture spans 2 d tan(fov/2) across at distance d
    # (orthographic: ortho_scale at any distance), height / width as much upwards.
    half_w = 0.5 * cam.ortho_scale if cam.type == "ORTHO" else distance * math.tan(cam.angle_x / 2.0)
    half_h = half_w * scene.render.height / scene.render.width
    # A lens shift moves the picture by its fractions of the larger side.
    larger = 2.0 * max(half_w, half_h)
    dx, dy = cam.shift_x * larger, cam.shift_y * larger
    x0, y0, x1, y1 = overlay.rect
    left, right = dx - half_w + 2.0 * half_w * x0, dx - half_w + 2.0 * half_w * x1
    top, bottom = dy + half_h - 2.0 * half_h * y0, dy + half_h - 2.0 * half_h * y1
    data = bpy.data.meshes.new(overlay.name)
    data.vertices.add(4)
    data.vertices.foreach_set("co", np.array([left, bottom, -distance, right, bottom, -distance,
                                              right, top, -distance, left, top, -distance], dtype=np.float32))
    data.loops.add(4)
    data.loops.foreach_set("vertex_index", np.arange(4, dtype=np.int32))
    data.polygons.add(1)
    data.polygons.foreach_set("loop_start", np.zeros(1, dtype=np.int32))
    data.polygons.foreach_set("loop_total", np.full(1, 4, dtype=np.int32))
    uv = data.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", np.array([0, 0, 1, 0, 1, 1, 0, 1], dtype=np.float32))
    data.update(calc_edges=True)

    image = bpy.data.images.load(overlay.path, check_existing=True)
    image.colorspace_settings.name = "sRGB"
    image.alpha_mode = "STRAIGHT"
    mat = bpy.data.materials.new(f"{overlay.name} overlay")
    mat.use_nodes = True
    mat.blend_method = "BLEND"  # Eevee / viewport
    mat.shadow_method = "NONE"
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.interpolation = "Closest"  # image pixels land 1:1 on picture pixels
    texture.extension = "EXTEND"
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    transparent = nodes.new("ShaderNodeBsdfTransparent")
    mix = nodes.new("ShaderNodeMixShader")
    links.new(texture.outputs["Color"], emission.inputs["Color"])
    links.new(texture.outputs["Alpha"], mix.inputs["Fac"])
    links.new(transparent.outputs["BSDF"], mix.inputs[1])
    links.new(emission.outputs["Emission"], mix.inputs[2])
    links.new(mix.outputs["Shader"], out.inputs["Surface"])
    data.materials.append(mat)

    obj = bpy.data.objects.new(overlay.name, data)
    obj.parent = camera_object
    obj.matrix_parent_inverse = Matrix.Identity(4)
    # Seen by the camera only: no shadows, not in reflections or indirect light.
    obj.visible_shadow = False
    obj.visible_diffuse = False
    obj.visible_glossy = False
    obj.visible_transmission = False
    obj.visible_volume_scatter = False
    collections = camera_object.users_collection
    (collections[0] if collections else bpy.context.scene.collection).objects.link(obj)
    return obj


def _fill_ramp(color_ramp, transfer):
    """The transfer table as a linear colour ramp: element i at t[i] holds
    (E(t[i]), A(t[i])); Blender interpolates it linearly, as the other renderers do."""
    color_ramp.interpolation = "LINEAR"
    color_ramp.color_mode = "RGB"
    elements = color_ramp.elements
    while len(elements) > 2:
        elements.remove(elements[-1])
    # The table runs from t = 0 to t = 1: the two ends, then each inner entry made
    # at its own position (moving elements would re-sort them under us).
    first, last = elements[0], elements[1]
    first.position, last.position = 0.0, 1.0
    first.color = (*transfer.emission[0], transfer.absorption[0])
    last.color = (*transfer.emission[-1], transfer.absorption[-1])
    for t, a, e in zip(transfer.t[1:-1], transfer.absorption[1:-1], transfer.emission[1:-1]):
        elements.new(t).color = (*e, a)


def shift_half_voxel_back(obj, data, grid_name):
    """OpenVDB puts voxel (i, j, k) at index position (i, j, k); Cycles samples the
    voxel over the cell [i, i+1], i.e. centred at i + 1/2 (measured against the
    reference: 35 dB unshifted, 52 dB shifted). Moves obj by half a voxel back,
    measured on grid `grid_name` (else the first grid) of its volume `data`."""
    data.grids.load()
    grid = data.grids.get(grid_name) or (data.grids[0] if len(data.grids) else None)
    if grid is not None:
        to_object = grid.matrix_object
        obj.location = to_object @ Vector((-0.5, -0.5, -0.5)) - to_object @ Vector((0.0, 0.0, 0.0))


def build_volume(volume, collection):
    """A VDB volume through the manifest's transfer table: sigma_a = absorption * A(t),
    emission = emission * E(t) * tint, t the grid value normalized by value_range."""
    data = bpy.data.volumes.new(volume.name)
    data.filepath = volume.path
    obj = bpy.data.objects.new(volume.name, data)
    shift_half_voxel_back(obj, data, volume.grid)
    mat = bpy.data.materials.new(f"{volume.name} emission-absorption")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_type = "GEOMETRY"
    attr.attribute_name = volume.grid
    # t = clamp((s - min) / (max - min)), then the manifest's transfer table as one
    # linear colour ramp: colour = E(t), alpha = A(t), entry for entry.
    to_t = nodes.new("ShaderNodeMapRange")
    to_t.clamp = True
    to_t.inputs["From Min"].default_value = volume.value_range[0]
    to_t.inputs["From Max"].default_value = volume.value_range[1]
    ramp = nodes.new("ShaderNodeValToRGB")
    ramp.name = TRANSFER_NODE
    _fill_ramp(ramp.color_ramp, volume.transfer)
    absorb_scale = nodes.new("ShaderNodeMath")
    absorb_scale.name = ABSORPTION_NODE
    absorb_scale.operation = "MULTIPLY"
    absorb_scale.inputs[1].default_value = volume.absorption
    tint = nodes.new("ShaderNodeMixRGB")
    tint.blend_type = "MULTIPLY"
    tint.inputs["Fac"].default_value = 1.0
    tint.inputs["Color2"].default_value = (*volume.emission_color, 1.0)
    absorption = nodes.new("ShaderNodeVolumeAbsorption")
    absorption.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)  # absorbs all wavelengths equally
    emission = nodes.new("ShaderNodeEmission")
    emission.name = EMISSION_NODE
    emission.inputs["Strength"].default_value = volume.emission
    add = nodes.new("ShaderNodeAddShader")
    links.new(attr.outputs["Fac"], to_t.inputs["Value"])
    links.new(to_t.outputs["Result"], ramp.inputs["Fac"])
    links.new(ramp.outputs["Alpha"], absorb_scale.inputs[0])
    if volume.color_grid:
        # Per-voxel colour: emission = emission * A(t) * colour.
        color_attr = nodes.new("ShaderNodeAttribute")
        color_attr.attribute_type = "GEOMETRY"
        color_attr.attribute_name = volume.color_grid
        emit_scale = nodes.new("ShaderNodeMath")
        emit_scale.operation = "MULTIPLY"
        emit_scale.inputs[1].default_value = volume.emission
        emission.name, emit_scale.name = "emission", EMISSION_NODE  # the factor moves to the multiply
        links.new(ramp.outputs["Alpha"], emit_scale.inputs[0])
        links.new(emit_scale.outputs["Value"], emission.inputs["Strength"])
        links.new(color_attr.outputs["Color"], tint.inputs["Color1"])
    else:
        links.new(ramp.outputs["Color"], tint.inputs["Color1"])
    links.new(tint.outputs["Color"], emission.inputs["Color"])
    links.new(absorb_scale.outputs["Value"], absorption.inputs["Density"])
    links.new(absorption.outputs["Volume"], add.inputs[0])
    links.new(emission.outputs["Emission"], add.inputs[1])
    links.new(add.outputs["Shader"], out.inputs["Volume"])
    data.materials.append(mat)
    collection.objects.link(obj)
    return obj


def _highlight_strength(tree, lights, specular, shininess):
    """Shader nodes summing the shared model's Blinn-Phong highlight over the suns:
    specular * intensity * max(N.H, 0)^shininess where N.L > 0, H = normalize(L + E),
    L towards the sun, E towards the eye. Geometry's Normal (flipped towards the ray
    on back faces, as the reference flips its normal) and Incoming (towards the
    camera) are world-space unit vectors. Returns the sum's output socket."""
    nodes, links = tree.nodes, tree.links

    def math(operation, a, b):
        node = nodes.new("ShaderNodeMath")
        node.operation = operation
        for socket, value in zip(node.inputs, (a, b)):
            if isinstance(value, bpy.types.NodeSocket):
                links.new(value, socket)
            else:
                socket.default_value = value
        return node.outputs["Value"]

    geometry = nodes.new("ShaderNodeNewGeometry")
    total = None
    for light in lights:
        towards = (-Vector(light.direction)).normalized()
        half = nodes.new("ShaderNodeVectorMath")
        half.operation = "ADD"
        half.inputs[0].default_value = towards
        links.new(geometry.outputs["Incoming"], half.inputs[1])
        unit_half = nodes.new("ShaderNodeVectorMath")
        unit_half.operation = "NORMALIZE"
        links.new(half.outputs["Vector"], unit_half.inputs[0])
        n_dot_h = nodes.new("ShaderNodeVectorMath")
        n_dot_h.operation = "DOT_PRODUCT"
        links.new(geometry.outputs["Normal"], n_dot_h.inputs[0])
        links.new(unit_half.outputs["Vector"], n_dot_h.inputs[1])
        n_dot_l = nodes.new("ShaderNodeVectorMath")
        n_dot_l.operation = "DOT_PRODUCT"
        links.new(geometry.outputs["Normal"], n_dot_l.inputs[0])
        n_dot_l.inputs[1].default_value = towards
        lit = math("GREATER_THAN", n_dot_l.outputs["Value"], 0.0)  # 1 where the sun reaches the front
        term = math("POWER", math("MAXIMUM", n_dot_h.outputs["Value"], 0.0), shininess)
        term = math("MULTIPLY", math("MULTIPLY", term, lit), specular * light.intensity)
        total = term if total is None else math("ADD", total, term)
    return total


def _isosurface_material(iso, lights, style=None):
    """Emission of the colour (validation), or the shared diffuse model: a Principled
    BSDF as _color_material makes it (no specular layer; the suns and the world's
    0.12 give albedo * (0.12 + 0.85 intensity cos)) plus the Blinn-Phong highlight as
    a white Emission whose strength the nodes compute per sun. Both sides drawn."""
    mat = bpy.data.materials.new(f"{iso.name} isosurface")
    mat.use_nodes = True
    mat.use_backface_culling = False
    tree = mat.node_tree
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    albedo = nodes.new("ShaderNodeRGB")  # the colour as a socket, for the style's nodes
    albedo.outputs["Color"].default_value = (*iso.color, 1.0)
    if iso.shading == "emission" or (style is not None and style.tone):
        shader = nodes.new("ShaderNodeEmission")
        shader.inputs["Color"].default_value = (*iso.color, 1.0)
        shader.inputs["Strength"].default_value = 1.0
        links.new(_styled(mat, albedo.outputs["Color"], shader.outputs["Emission"], style), out.inputs["Surface"])
        return mat
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (*iso.color, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.45
    bsdf.inputs["Specular"].default_value = 0.0
    if iso.specular > 0 and lights:
        # An emission knows no shadows: unlike the reference's, this highlight also
        # shows where another surface shadows the sun.
        highlight = nodes.new("ShaderNodeEmission")
        highlight.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        # Not a light source: sampled as one, every emitting triangle would compete
        # with the suns for light samples and leave the whole picture noisier
        # (measured at 16 samples: 31.8 dB against the reference, 33.5 dB without).
        _not_a_light(mat)
        links.new(_highlight_strength(tree, lights, iso.specular, iso.shininess), highlight.inputs["Strength"])
        add = nodes.new("ShaderNodeAddShader")
        links.new(bsdf.outputs["BSDF"], add.inputs[0])
        links.new(highlight.outputs["Emission"], add.inputs[1])
        surface = add.outputs["Shader"]
    else:
        surface = bsdf.outputs["BSDF"]
    links.new(_styled(mat, albedo.outputs["Color"], surface, style), out.inputs["Surface"])
    return mat


def _isosurface_node_group(name, volume_object, level, material):
    """Geometry nodes: the volume object's grid -> the mesh of its `level` isosurface
    at the file's own voxels (Adaptivity 0: no simplification), smooth, with the
    material. Volume to Mesh follows the grid's trilinear isosurface to ~5% of a voxel."""
    ng, nodes, links, group_in, group_out = _geometry_group(name)
    volume = nodes.new("GeometryNodeObjectInfo")
    # The volume as stored, without its object's transform: the mesh object's own
    # location moves it (measured: with "RELATIVE" a fresh depsgraph may evaluate the
    # tree before the volume object's transform and leave the mesh unmoved).
    volume.transform_space = "ORIGINAL"
    volume.inputs["Object"].default_value = volume_object
    to_mesh = nodes.new("GeometryNodeVolumeToMesh")
    to_mesh.resolution_mode = "GRID"
    to_mesh.inputs["Threshold"].default_value = level
    to_mesh.inputs["Adaptivity"].default_value = 0.0
    smooth = nodes.new("GeometryNodeSetShadeSmooth")
    set_material = nodes.new("GeometryNodeSetMaterial")
    set_material.inputs["Material"].default_value = material
    links.new(volume.outputs["Geometry"], to_mesh.inputs["Volume"])
    links.new(to_mesh.outputs["Mesh"], smooth.inputs["Geometry"])
    links.new(smooth.outputs["Geometry"], set_material.inputs["Geometry"])
    links.new(set_material.outputs["Geometry"], group_out.inputs["Geometry"])
    return ng


def build_isosurface(iso, collection, lights=(), style=None):
    """A mesh object whose geometry-nodes modifier meshes the `level` isosurface of
    the .vdb, held by a volume object hidden from render and viewport. The mesh, not
    a modifier on the volume object: that renders too, but to_mesh() fails on it.
    Both objects sit half a voxel back: Blender's mesh, like its volume samples,
    lies half a voxel up from where OpenVDB and the reference put the voxels.
    `lights` are the scene's suns, for the highlight. Returns the mesh object."""
    data = bpy.data.volumes.new(f"{iso.name} grid")
    data.filepath = iso.path
    volume_obj = bpy.data.objects.new(f"{iso.name} grid", data)
    shift_half_voxel_back(volume_obj, data, iso.grid)
    volume_obj.hide_render = True
    collection.objects.link(volume_obj)
    try:
        volume_obj.hide_set(True)
    except RuntimeError:  # the collection is not in the active view layer
        pass

    material = _isosurface_material(iso, lights, style)
    mesh = bpy.data.meshes.new(iso.name)
    mesh.materials.append(material)
    obj = bpy.data.objects.new(iso.name, mesh)
    obj.location = volume_obj.location
    modifier = obj.modifiers.new("flowscene isosurface", "NODES")
    modifier.node_group = _isosurface_node_group(f"{iso.name} isosurface", volume_obj, iso.level, material)
    collection.objects.link(obj)
    return obj


def _look_at_matrix(position, look_at, up):
    """World matrix of an object at `position` whose -Z looks at `look_at`, +Y towards `up`."""
    eye, target, up = Vector(position), Vector(look_at), Vector(up)
    forward = (target - eye).normalized()
    right = forward.cross(up).normalized()
    true_up = right.cross(forward)
    m = Matrix.Identity(4)
    for row in range(3):
        m[row][0], m[row][1], m[row][2], m[row][3] = right[row], true_up[row], -forward[row], eye[row]
    return m


def build_camera(scene, camera, collection):
    data = bpy.data.cameras.new("camera")
    data.lens_unit = "FOV"
    data.sensor_fit = "HORIZONTAL"
    data.angle = math.radians(camera.fov_horizontal_deg)
    if camera.orthographic:
        data.type = "ORTHO"
        data.ortho_scale = camera.ortho_width  # across the picture, as sensor fit Horizontal
    data.shift_x, data.shift_y = camera.shift
    if camera.aperture_radius > 0 and not camera.orthographic:
        # Cycles' lens is a disc of radius lens / 1000 / (2 f-stop) world units
        # (lens in millimetres, measured), focused on the plane at focus_distance.
        data.dof.use_dof = True
        data.dof.focus_distance = camera.focus_distance
        data.dof.aperture_fstop = data.lens / 1000.0 / (2.0 * camera.aperture_radius)
        data.dof.aperture_blades = 0  # a round disc, as the other renderers'
    extent = (Vector(scene.bounds_max) - Vector(scene.bounds_min)).length
    data.clip_start = 1e-4 * extent
    data.clip_end = 1e3 * extent + (Vector(camera.position) - Vector(camera.look_at)).length
    obj = bpy.data.objects.new("camera", data)
    obj.matrix_world = _look_at_matrix(camera.position, camera.look_at, camera.up)
    collection.objects.link(obj)
    return obj


def build_lights(scene, collection):
    objs = []
    for i, light in enumerate(scene.lights):
        data = bpy.data.lights.new(f"sun {i}", "SUN")
        # The shared diffuse model (docs/manifest.md): radiance = albedo * 0.85 *
        # intensity * cos; Cycles' diffuse divides irradiance by pi.
        data.energy = light.intensity * 0.85 * math.pi
        data.color = light.color
        data.angle = math.radians(light.angle_deg)  # soft shadows from a disc this wide
        obj = bpy.data.objects.new(f"sun {i}", data)
        d = Vector(light.direction).normalized()
        # A sun shines along its local -Z.
        obj.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()
        collection.objects.link(obj)
        objs.append(obj)
    return objs


def build_world(bl_scene, scene):
    """The background colour for camera rays; for every other ray a uniform grey
    of 0.12, the shared model's ambient term (radiance = 0.12 * albedo)."""
    world = bpy.data.worlds.new(f"{scene.name} background")
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    background = nodes["Background"]
    background.inputs["Color"].default_value = (*scene.render.background, 1.0)
    background.inputs["Strength"].default_value = 1.0
    if not scene.render.validation:
        ambient = nodes.new("ShaderNodeBackground")
        ambient.inputs["Color"].default_value = (0.12, 0.12, 0.12, 1.0)
        path = nodes.new("ShaderNodeLightPath")
        mix = nodes.new("ShaderNodeMixShader")
        links.new(path.outputs["Is Camera Ray"], mix.inputs["Fac"])
        links.new(ambient.outputs["Background"], mix.inputs[1])
        links.new(background.outputs["Background"], mix.inputs[2])
        links.new(mix.outputs["Shader"], nodes["World Output"].inputs["Surface"])
    bl_scene.world = world


def build_scene(bl_scene, scene):
    """Adds a collection named after the scene with everything the manifest holds."""
    collection = bpy.data.collections.new(f"flowscene {scene.name}")
    bl_scene.collection.children.link(collection)
    style = scene.render.style
    for curves in scene.curves:
        if curves.point_count > 0:
            sides = detail.tube_sides(scene.camera, scene.render.width, max(curves.radius))
            build_curves(curves, collection, sides, style)
    for volume in scene.volumes:
        build_volume(volume, collection)
    if scene.trace_volumes:
        from .trace_volume import build_trace_volume  # here: trace_volume builds on this module

        for trace in scene.trace_volumes:
            build_trace_volume(trace, collection)
    for mesh in scene.meshes:
        build_mesh(mesh, collection, style)
    for iso in scene.isosurfaces:
        build_isosurface(iso, collection, [] if scene.render.validation else scene.lights, style)
    for glyphs in scene.glyphs:
        build_glyphs(glyphs, collection, style)
    bl_scene.camera = build_camera(scene, scene.camera, collection)
    for overlay in scene.overlays:
        build_overlay(overlay, bl_scene.camera, scene)
    if not scene.render.validation:
        build_lights(scene, collection)
    build_world(bl_scene, scene)
    return collection


def configure_render(bl_scene, scene, samples=None):
    """Cycles on the CPU with settings that make images comparable with the reference."""
    r = bl_scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y = scene.render.width, scene.render.height
    r.resolution_percentage = 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.film_transparent = scene.render.transparent
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGBA" if scene.render.transparent else "RGB"
    r.image_settings.color_depth = "8"
    c = bl_scene.cycles
    c.device = "CPU"
    c.samples = samples or scene.render.samples
    c.use_adaptive_sampling = False
    c.use_denoising = False  # Debian's Blender has no OpenImageDenoise
    c.seed = 0
    c.pixel_filter_type = "BOX"  # the reference averages over the pixel square
    c.filter_width = 1.0
    volumes = scene.volumes + scene.trace_volumes
    if volumes:
        # Cycles steps by the voxel size times this rate; one rate for the scene,
        # so volumes asking for different steps all get the finest.
        c.volume_step_rate = min(v.step_voxels for v in volumes)
        c.volume_max_steps = 4096
    if scene.render.validation:
        c.max_bounces = 0  # emission only: what the camera sees directly
        c.transparent_max_bounces = 8
    vs = bl_scene.view_settings
    vs.view_transform = "Standard"  # plain sRGB encoding, as the reference writes
    vs.look = "None"
    vs.exposure = 0.0
    vs.gamma = 1.0
    bl_scene.display_settings.display_device = "sRGB"
