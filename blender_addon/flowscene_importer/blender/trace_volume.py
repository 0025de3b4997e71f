"""Builds a trace volume (io.manifest.TraceVolume): the .vdb of trace tuples as a
Volume object whose material looks the appearance texture up at render time, the
formula of docs/manifest.md evaluated node by node at every ray-march sample:

    (C, A) = texture(u = trace_id, v = trace_param + param_shift, w = trace_id2)
    a      = alpha * A * T(speed / speed_max) * [kept by every clip plane]
    colour = C shaded by the depth cue (none, lighting, silhouette, tone)
    emission * a * colour emitted, absorption * a absorbed, per world unit.

Nothing is baked: a new texture, param shift or cue changes only the material.
The tuple (trace_id, trace_param, trace_id2, speed, normal) comes from the voxel
nearest the sample, as the reference fetches it, through the manifest's tuple
atlas (image textures, Closest); alpha stays the grid's, blended trilinearly.
Manifests without an atlas read the tuple grids through Attribute nodes, which
blend neighbouring voxels (27-32 dB against the reference, 42-47 dB with the atlas).
"""

import math

import bpy
from mathutils import Vector

from .build import ABSORPTION_NODE, EMISSION_NODE, shift_half_voxel_back

PARAM_SHIFT_NODE = "flowscene param shift"  # an add: input 1 is the shift of v (animation)
APPEARANCE_NODE = "flowscene appearance"    # the group that samples the appearance texture


def _set(tree, socket, value):
    """Links `value` into `socket` when it is a socket, else sets it as the default."""
    if isinstance(value, bpy.types.NodeSocket):
        tree.links.new(value, socket)
    else:
        socket.default_value = value


def _math(tree, operation, *operands, name=None, label=None):
    """A Math node applied to sockets or numbers; returns its output socket."""
    node = tree.nodes.new("ShaderNodeMath")
    node.operation = operation
    node.use_clamp = False
    if name:
        node.name = name
    if label:
        node.label = label
    for socket, value in zip(node.inputs, operands):
        _set(tree, socket, value)
    return node.outputs["Value"]


def _vector_math(tree, operation, a, b=None, c=None, scale=None):
    """A Vector Math node; returns its Vector output, or Value for dot products."""
    node = tree.nodes.new("ShaderNodeVectorMath")
    node.operation = operation
    for socket, value in zip(node.inputs, (a, b, c)):
        if value is not None:
            _set(tree, socket, value)
    if scale is not None:
        _set(tree, node.inputs["Scale"], scale)
    return node.outputs["Value" if operation == "DOT_PRODUCT" else "Vector"]


def _vector_components(tree, vector):
    """The x and y outputs of a Separate XYZ of `vector`."""
    node = tree.nodes.new("ShaderNodeSeparateXYZ")
    _set(tree, node.inputs["Vector"], vector)
    return node.outputs["X"], node.outputs["Y"]


def _mix(tree, fac, first, second, blend="MIX"):
    """MixRGB: (1 - fac) first + fac second for MIX, first * second for MULTIPLY at fac 1."""
    node = tree.nodes.new("ShaderNodeMixRGB")
    node.blend_type = blend
    node.use_clamp = False
    _set(tree, node.inputs["Fac"], fac)
    _set(tree, node.inputs["Color1"], first)
    _set(tree, node.inputs["Color2"], second)
    return node.outputs["Color"]


def _lerp(tree, fac, first, second):
    """first + fac (second - first) for floats (Map Range from [0, 1], unclamped)."""
    node = tree.nodes.new("ShaderNodeMapRange")
    node.clamp = False
    _set(tree, node.inputs["Value"], fac)
    _set(tree, node.inputs["To Min"], first)
    _set(tree, node.inputs["To Max"], second)
    return node.outputs["Result"]


def _arrange(tree, column=220, row=180):
    """Places nodes in columns by their distance from the inputs, so the tree reads
    left to right in the node editor."""
    depth = {}

    def depth_of(node):
        if node not in depth:
            depth[node] = 0  # guards against cycles while recursing
            depth[node] = max((depth_of(link.from_node) + 1 for link in tree.links if link.to_node == node),
                              default=0)
        return depth[node]

    rows = {}
    for node in tree.nodes:
        d = depth_of(node)
        node.location = (d * column, -rows.get(d, 0) * row)
        rows[d] = rows.get(d, 0) + 1


def _appearance_group(trace, image):
    """A node group (U, V, W) -> (Color, Alpha): the appearance texture sampled as the
    reference does (shape/appearance_texture.h). Slice k = clamp(floor(W slices)); in
    it, bilinear between texel centres, clamped at the slice's sides, repeating in V
    (measured from the image's bottom row). The bilinear weights are taken here over
    four Closest lookups: Cycles' own Linear filter blends 8-bit sRGB texels before
    decoding them, the reference blends the decoded linear colours. W is read only
    with a trace_id2 grid; without one the slice is that of W = 0.5."""
    sw, h, slices = trace.slice_width, trace.appearance_size[1], trace.slices
    width = sw * slices
    group = bpy.data.node_groups.new(f"{trace.name} appearance", "ShaderNodeTree")
    for socket_name, default in (("U", 0.0), ("V", 0.0), ("W", 0.5)):
        group.inputs.new("NodeSocketFloat", socket_name).default_value = default
    group.outputs.new("NodeSocketColor", "Color")
    group.outputs.new("NodeSocketFloat", "Alpha")
    group_in = group.nodes.new("NodeGroupInput")
    group_out = group.nodes.new("NodeGroupOutput")

    def clamp(value, lo, hi):
        node = group.nodes.new("ShaderNodeClamp")
        _set(group, node.inputs["Value"], value)
        node.inputs["Min"].default_value, node.inputs["Max"].default_value = lo, hi
        return node.outputs["Result"]

    # Texel coordinates (centres at integers): x across the slice, clamped to its
    # outer centres, y up the image. The lower-left texel of the four is at
    # (x, y) - fract(x, y); at the clamps fract(x) = 0, so the right-hand two,
    # whichever they are, weigh nothing. The texture's REPEAT wraps v, rows -1 and h too.
    uv = group.nodes.new("ShaderNodeCombineXYZ")
    _set(group, uv.inputs["X"], clamp(group_in.outputs["U"], 0.5 / sw, 1.0 - 0.5 / sw))
    _set(group, uv.inputs["Y"], group_in.outputs["V"])
    xy = _vector_math(group, "MULTIPLY_ADD", uv.outputs["Vector"], (sw, h, 0.0), (-0.5, -0.5, 0.0))
    f = _vector_math(group, "FRACTION", xy)
    lower_left = _vector_math(group, "SUBTRACT", xy, f)
    to_image = (1.0 / width, 1.0 / h, 0.0)  # texel coordinates to image coordinates
    if trace.trace_id2 and slices > 1:
        k = clamp(_math(group, "FLOOR", _math(group, "MULTIPLY", group_in.outputs["W"], slices)), 0.0, slices - 1.0)
        slice_start = group.nodes.new("ShaderNodeCombineXYZ")  # the slice's left edge in image coordinates
        _set(group, slice_start.inputs["X"], _math(group, "DIVIDE", k, slices))
        first = _vector_math(group, "ADD", _vector_math(group, "MULTIPLY_ADD", lower_left, to_image,
                                                        (0.5 / width, 0.5 / h, 0.0)), slice_start.outputs["Vector"])
    else:
        k = min(max(math.floor(0.5 * slices), 0), slices - 1)
        first = _vector_math(group, "MULTIPLY_ADD", lower_left, to_image, ((k * sw + 0.5) / width, 0.5 / h, 0.0))
    fx, fy = _vector_components(group, f)

    def texel(offset):
        tex = group.nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Closest"
        tex.extension = "REPEAT"
        _set(group, tex.inputs["Vector"], _vector_math(group, "ADD", first, offset) if any(offset) else first)
        return tex.outputs["Color"], tex.outputs["Alpha"]

    (c00, a00), (c10, a10) = texel((0.0, 0.0, 0.0)), texel((1.0 / width, 0.0, 0.0))
    (c01, a01), (c11, a11) = texel((0.0, 1.0 / h, 0.0)), texel((1.0 / width, 1.0 / h, 0.0))
    color = _mix(group, fy, _mix(group, fx, c00, c10), _mix(group, fx, c01, c11))
    alpha = _lerp(group, fy, _lerp(group, fx, a00, a10), _lerp(group, fx, a01, a11))
    group.links.new(color, group_out.inputs["Color"])
    group.links.new(alpha, group_out.inputs["Alpha"])
    _arrange(group)
    return group


def _load_data_image(path):
    """An EXR of numbers, not colours: no colour transform and alpha left alone
    (neither premultiplied nor divided out: it holds speed, 0 on most texels)."""
    image = bpy.data.images.load(path, check_existing=True)
    image.colorspace_settings.name = "Non-Color"
    image.alpha_mode = "CHANNEL_PACKED"
    return image


def _nearest_texel(tree, atlas, position):
    """The atlas coordinates (U, V) of the texel of the voxel nearest `position`
    (world): (i, j, k) = round((P - origin) / voxel), slice k in the tile at column
    k % columns, row k // columns from the top; V runs up from the image's bottom
    row, the atlas's rows down from its top. Lands on texel centres, so Closest
    never picks a neighbour; off the box it reads some other texel, but alpha is 0
    there."""
    nx, ny, _ = atlas.dims
    columns = atlas.tiles[0]
    width, height = atlas.size
    inv = 1.0 / atlas.voxel
    ijk = _vector_math(tree, "FLOOR", _vector_math(tree, "MULTIPLY_ADD", position, (inv, inv, inv),
                                                   tuple(0.5 - o * inv for o in atlas.origin)))
    split = tree.nodes.new("ShaderNodeSeparateXYZ")
    _set(tree, split.inputs["Vector"], ijk)
    i, j, k = split.outputs["X"], split.outputs["Y"], split.outputs["Z"]
    # row = floor((k + 1/2) / columns): the half keeps exact multiples off the edge.
    row = _math(tree, "FLOOR", _math(tree, "MULTIPLY", _math(tree, "ADD", k, 0.5), 1.0 / columns))
    column = _math(tree, "MULTIPLY_ADD", row, -float(columns), k)
    xy = tree.nodes.new("ShaderNodeCombineXYZ")
    _set(tree, xy.inputs["X"], _math(tree, "MULTIPLY_ADD", column, float(nx), i))
    _set(tree, xy.inputs["Y"], _math(tree, "MULTIPLY_ADD", row, float(ny), j))  # from the top
    return _vector_math(tree, "MULTIPLY_ADD", xy.outputs["Vector"], (1.0 / width, -1.0 / height, 0.0),
                        (0.5 / width, 1.0 - 0.5 / height, 0.0))


def _atlas_texture(tree, image, uv, label):
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tex.interpolation = "Closest"
    tex.extension = "EXTEND"
    tex.label = label
    _set(tree, tex.inputs["Vector"], uv)
    return tex


def _shaded(tree, trace, color, normal_attr, incoming):
    """The depth cue applied to the texture colour (eqs 3.5-3.7); C unchanged for
    "none" or without a normal grid, as the reference does."""
    cue = trace.depth_cue
    if cue.type == "none" or normal_attr is None:
        return color
    n = _vector_math(tree, "NORMALIZE", normal_attr)
    light = Vector(cue.light)
    if cue.type == "silhouette":
        f = _math(tree, "POWER", _math(tree, "ABSOLUTE", _vector_math(tree, "DOT_PRODUCT", n, incoming)),
                  cue.silhouette_power)
        return _mix(tree, f, (*cue.silhouette_color, 1.0), color)
    n_dot_l = _math(tree, "MAXIMUM", _vector_math(tree, "DOT_PRODUCT", n, light), 0.0)
    if cue.type == "lighting":
        diffuse = _vector_math(tree, "SCALE", color, scale=_math(tree, "MULTIPLY", n_dot_l, cue.k_diffuse))
        half = _vector_math(tree, "NORMALIZE", _vector_math(tree, "ADD", incoming, light))
        n_dot_h = _math(tree, "MAXIMUM", _vector_math(tree, "DOT_PRODUCT", n, half), 0.0)
        specular = _vector_math(tree, "SCALE", Vector(cue.specular),
                                scale=_math(tree, "POWER", n_dot_h, cue.shininess))
        return _vector_math(tree, "ADD", diffuse, specular)
    # tone: warm * C lit, cool where the light does not reach.
    warm = _mix(tree, 1.0, color, (*cue.warm, 1.0), blend="MULTIPLY")
    return _mix(tree, n_dot_l, (*cue.cool, 1.0), warm)


def _trace_material(trace, image):
    """The volume material: tuple of the nearest voxel (atlas) or blended grids
    (Attribute nodes), alpha (Attribute) -> appearance lookup -> depth cue ->
    emission and absorption, gated by whether the sample shows."""
    mat = bpy.data.materials.new(f"{trace.name} trace appearance")
    mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")

    def grid(name, output="Fac"):
        attr = tree.nodes.new("ShaderNodeAttribute")
        attr.attribute_type = "GEOMETRY"
        attr.attribute_name = name
        attr.label = f"grid {name}"
        return attr.outputs[output]

    geometry = tree.nodes.new("ShaderNodeNewGeometry")  # Position: the sample's world position
    atlas = trace.atlas
    if atlas:
        uv = _nearest_texel(tree, atlas, geometry.outputs["Position"])
        tuples = _atlas_texture(tree, _load_data_image(atlas.path), uv, "tuple atlas")
        channels = tree.nodes.new("ShaderNodeSeparateXYZ")  # R, G, B as X, Y, Z (data, no colour maths)
        _set(tree, channels.inputs["Vector"], tuples.outputs["Color"])
        trace_id, trace_param, trace_id2 = (channels.outputs[c] for c in "XYZ")
        speed = tuples.outputs["Alpha"] if trace.speed else None  # already speed / speed_max
        normal = None
        if atlas.normal_path and trace.normal:
            normal = _atlas_texture(tree, _load_data_image(atlas.normal_path), uv, "normal atlas").outputs["Color"]
        elif trace.normal:
            normal = grid(trace.normal, "Vector")
    else:
        trace_id, trace_param = grid(trace.trace_id), grid(trace.trace_param)
        trace_id2 = grid(trace.trace_id2) if trace.trace_id2 else None
        speed = _math(tree, "DIVIDE", grid(trace.speed), trace.speed_max) if trace.speed else None
        normal = grid(trace.normal, "Vector") if trace.normal else None

    # Whether the sample shows at all (0 or 1): alpha > 0, its speed inside the
    # window, on the kept side of every clip plane. The shaders hang off a Mix
    # Shader with this factor, and where it is 0 Cycles skips the nodes that only
    # its second shader reads (texture, cue): half the render time of the examples.
    alpha = grid(trace.alpha)
    shows = _math(tree, "GREATER_THAN", alpha, 0.0)
    if speed is not None:
        # T = 1 for low <= speed / speed_max <= high.
        s = speed
        above_low = _math(tree, "SUBTRACT", 1.0, _math(tree, "LESS_THAN", s, trace.speed_low))
        below_high = _math(tree, "SUBTRACT", 1.0, _math(tree, "GREATER_THAN", s, trace.speed_high))
        shows = _math(tree, "MULTIPLY", shows, _math(tree, "MULTIPLY", above_low, below_high), label="speed transfer")
    for pa, pb, pc, pd in trace.clip_planes:
        # Kept where a x + b y + c z + d >= 0, x the sample's world position.
        dot = _vector_math(tree, "DOT_PRODUCT", geometry.outputs["Position"], Vector((pa, pb, pc)))
        kept = _math(tree, "SUBTRACT", 1.0, _math(tree, "LESS_THAN", _math(tree, "ADD", dot, pd), 0.0))
        shows = _math(tree, "MULTIPLY", shows, kept, label="clip plane")

    lookup = tree.nodes.new("ShaderNodeGroup")
    lookup.node_tree = _appearance_group(trace, image)
    lookup.name = lookup.label = APPEARANCE_NODE
    _set(tree, lookup.inputs["U"], trace_id)
    _set(tree, lookup.inputs["V"], _math(tree, "ADD", trace_param, trace.param_shift,
                                         name=PARAM_SHIFT_NODE, label="param shift"))
    if trace.trace_id2:
        _set(tree, lookup.inputs["W"], trace_id2)
    a = _math(tree, "MULTIPLY", alpha, lookup.outputs["Alpha"], label="a")  # times shows, by the gate below
    # E, the unit vector towards the eye, is Cycles' Incoming.
    color = _shaded(tree, trace, lookup.outputs["Color"], normal, geometry.outputs["Incoming"])

    # Emission-absorption as for the other volumes (build.build_volume): no scattering,
    # so the scene's lights never reach it.
    emission = tree.nodes.new("ShaderNodeEmission")
    _set(tree, emission.inputs["Color"], color)
    _set(tree, emission.inputs["Strength"], _math(tree, "MULTIPLY", a, trace.emission, name=EMISSION_NODE,
                                                  label="emission"))
    absorption = tree.nodes.new("ShaderNodeVolumeAbsorption")
    absorption.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)  # absorbs all wavelengths equally
    _set(tree, absorption.inputs["Density"], _math(tree, "MULTIPLY", a, trace.absorption, name=ABSORPTION_NODE,
                                                   label="absorption"))
    add = tree.nodes.new("ShaderNodeAddShader")
    tree.links.new(absorption.outputs["Volume"], add.inputs[0])
    tree.links.new(emission.outputs["Emission"], add.inputs[1])
    gate = tree.nodes.new("ShaderNodeMixShader")  # first shader: none, nothing emitted or absorbed
    gate.label = "shows"
    _set(tree, gate.inputs["Fac"], shows)
    tree.links.new(add.outputs["Shader"], gate.inputs[2])
    tree.links.new(gate.outputs["Shader"], out.inputs["Volume"])
    _arrange(tree)
    return mat


def build_trace_volume(trace, collection):
    """The trace volume as a VDB Volume object with the appearance material. The
    grids are read at full precision: the default, half floats, would move the
    lookups in a 256-texel texture by up to 1/8 texel where the tuple comes from
    the grids (no atlas); with the atlas only alpha is read. The ray-march step follows
    step_voxels through the scene's volume step rate (build.configure_render)."""
    data = bpy.data.volumes.new(trace.name)
    data.filepath = trace.path
    data.render.precision = "FULL"
    obj = bpy.data.objects.new(trace.name, data)
    shift_half_voxel_back(obj, data, trace.alpha)
    image = bpy.data.images.load(trace.appearance, check_existing=True)
    image.colorspace_settings.name = "sRGB"
    # Colour and alpha as stored (straight), never premultiplied: the reference
    # blends the colours of transparent texels too.
    image.alpha_mode = "CHANNEL_PACKED"
    data.materials.append(_trace_material(trace, image))
    collection.objects.link(obj)
    return obj
