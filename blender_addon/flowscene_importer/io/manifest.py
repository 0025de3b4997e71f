"""Reads an exported flowscene scene: manifest.json plus the binary files it names.

No bpy here: this module runs under plain Python (the add-on's tests do just that),
and returns plain data that the Blender builders turn into objects. Arrays are
``array.array`` (typecodes 'I' and 'f'), which numpy wraps without a copy
(``numpy.frombuffer``). The schema is docs/manifest.md in the flowscene sources.
"""

from __future__ import annotations

import array
import json
import math
import os
import sys
from dataclasses import dataclass, field

SUPPORTED_MANIFEST_VERSION = 1


class SceneReadError(Exception):
    """An exported scene is missing, malformed, or of an unsupported version."""


@dataclass
class Camera:
    position: tuple
    look_at: tuple
    up: tuple
    fov_horizontal_deg: float
    orthographic: bool = False
    ortho_width: float = 1.0  # world units across the picture (orthographic)
    shift: tuple = (0.0, 0.0)  # lens shift, fractions of the picture's larger side (Blender's shift_x, shift_y)
    aperture_radius: float = 0.0  # depth of field: the lens disc's radius, world units (0: a pinhole)
    focus_distance: float = 1.0  # the plane in focus, world units along the view


@dataclass
class Light:
    direction: tuple
    color: tuple
    intensity: float
    angle_deg: float = 2.0  # angular diameter of the sun's disc: the shadows' softness


@dataclass
class Curves:
    name: str
    shading: str  # "emission" (validation) or "diffuse"
    offsets: array.array  # uint32, curves + 1
    positions: array.array  # float32, 3 per point
    radius: array.array  # float32, 1 per point
    color: array.array  # float32, 3 per point (linear RGB)

    @property
    def curve_count(self) -> int:
        return len(self.offsets) - 1

    @property
    def point_count(self) -> int:
        return len(self.radius)


@dataclass
class Transfer:
    """Piecewise-linear tables over t in [0, 1]: opacity A(t) and emission E(t)."""
    t: list = field(default_factory=lambda: [0.0, 1.0])
    absorption: list = field(default_factory=lambda: [0.0, 1.0])
    emission: list = field(default_factory=lambda: [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)])


@dataclass
class Volume:
    name: str
    path: str  # absolute path of the .vdb
    grid: str
    emission_color: tuple
    emission: float
    absorption: float
    step_voxels: float
    value_range: tuple = (0.0, 1.0)  # grid values mapped to t = 0 and t = 1
    transfer: Transfer = field(default_factory=Transfer)
    color_grid: str = ""  # a Vec3 grid of per-voxel colours: emission = A(t) * colour


DEPTH_CUES = ("none", "lighting", "silhouette", "tone")


@dataclass
class DepthCue:
    """How a trace volume's texture colour C is shaded with the normal grid N
    (docs/manifest.md): lighting C kd max(N.L, 0) + Cspec max(N.H, 0)^ks,
    silhouette C |N.E|^p + Cs (1 - |N.E|^p), tone Cw C max(N.L, 0) + Cc (1 - max(N.L, 0))."""
    type: str = "none"  # one of DEPTH_CUES
    light: tuple = (0.0, 0.0, 1.0)  # L: unit, towards the light (world)
    k_diffuse: float = 1.0
    specular: tuple = (0.4, 0.4, 0.4)
    shininess: float = 24.0
    silhouette_power: float = 2.0
    silhouette_color: tuple = (0.0, 0.0, 0.0)
    warm: tuple = (1.0, 0.8, 0.45)
    cool: tuple = (0.08, 0.12, 0.4)


@dataclass
class TupleAtlas:
    """A trace volume's tuples as 2D tiles of 32-bit float EXRs, for a nearest-voxel
    fetch through an image texture (Cycles blends a grid's neighbouring voxels).
    Slice k of the nx x ny x nz voxel box is the tile at column k % columns, row
    k // columns, rows and texels counted from the image's top; box voxel (i, j, k)
    is centred at origin + (i, j, k) * voxel. RGBA = trace_id, trace_param,
    trace_id2 (0.5 when absent), speed / speed_max (0 when absent); the normal
    file's RGB = normal."""
    path: str  # absolute path of the tuple EXR
    normal_path: str  # absolute path of the normal EXR; "" without a normal grid
    dims: tuple  # (nx, ny, nz)
    tiles: tuple  # (columns, rows)
    origin: tuple
    voxel: float

    @property
    def size(self) -> tuple:
        """The images' (width, height) in pixels."""
        return (self.tiles[0] * self.dims[0], self.tiles[1] * self.dims[1])


@dataclass
class TraceVolume:
    """A trace volume with deferred appearance: grids of trace tuples looked up at
    render time through the appearance texture, (C, A) = texture(trace_id,
    trace_param + param_shift, trace_id2); opacity a = alpha * A * T(speed / speed_max)
    * [kept by every clip plane], emission * a * colour, absorption * a."""
    name: str
    path: str  # absolute path of the .vdb
    appearance: str  # absolute path of the PNG (RGBA, sRGB, straight alpha)
    appearance_size: tuple  # the PNG's (width, height) in pixels: `slices` slices side by side
    slices: int
    param_shift: float  # added to trace_param (v), in units of v
    emission: float
    absorption: float
    step_voxels: float
    trace_id: str = "trace_id"  # grid names; the optional ones are "" when absent
    trace_param: str = "trace_param"
    alpha: str = "alpha"
    trace_id2: str = ""  # w, picks the slice; absent: w = 0.5
    normal: str = ""  # a Vec3 grid, for the depth cue
    speed: str = ""  # for the speed transfer; absent: T = 1
    depth_cue: DepthCue = field(default_factory=DepthCue)
    speed_max: float = 1.0
    speed_low: float = 0.0  # T(s) = 1 for low <= s <= high, else 0
    speed_high: float = 1.0
    clip_planes: list = field(default_factory=list)  # (a, b, c, d): keep a x + b y + c z + d >= 0 (world)
    atlas: TupleAtlas = None  # None in manifests written before the atlas

    @property
    def slice_width(self) -> int:
        return self.appearance_size[0] // self.slices


@dataclass
class Mesh:
    """A triangle mesh; colour per triangle ("face") or per vertex ("point")."""
    name: str
    shading: str  # "emission" (validation) or "diffuse"; both sides drawn
    color_domain: str  # "face" or "point"
    positions: array.array  # float32, 3 per vertex
    triangles: array.array  # uint32, 3 per triangle (vertex indices)
    color: array.array  # float32, 3 per triangle or vertex (linear RGB)

    @property
    def vertex_count(self) -> int:
        return len(self.positions) // 3

    @property
    def triangle_count(self) -> int:
        return len(self.triangles) // 3


@dataclass
class Glyphs:
    """One shape (a body of revolution about +z, tail z = 0, tip z = 1) instanced
    at each position, its +z mapped onto the vector, scaled by the vector's length."""
    name: str
    shading: str
    shape: Mesh  # colours unused
    positions: array.array  # float32, 3 per instance
    vectors: array.array  # float32, 3 per instance
    color: array.array  # float32, 3 per instance (linear RGB)

    @property
    def instance_count(self) -> int:
        return len(self.positions) // 3


@dataclass
class Isosurface:
    """The surface where the trilinear interpolant of a float grid equals `level`:
    inside is above the level, and inactive voxels read the grid's background, which
    lies below it. Diffuse surfaces add a Blinn-Phong highlight per sun,
    specular * intensity * max(N.H, 0)^shininess where N.L > 0."""
    name: str
    path: str  # absolute path of the .vdb (it holds only this grid)
    grid: str
    level: float
    color: tuple  # linear RGB
    shading: str  # "emission" (validation) or "diffuse"
    specular: float  # >= 0; 0: no highlight
    shininess: float  # >= 1
    step_voxels: float  # the reference's ray-march step, in voxels


@dataclass
class Overlay:
    """An image drawn over the picture: rect = (x0, y0, x1, y1) as fractions of the
    picture's width and height, (0, 0) at the top left."""
    name: str
    path: str  # absolute path of the PNG (8-bit RGBA, sRGB, straight alpha)
    rect: tuple
    size: tuple  # the PNG's (width, height) in pixels


@dataclass
class SurfaceStyle:
    """Illustration styles for every surface (docs/manifest.md): tone shading (Gooch
    1998: w = (1 + N.L)/2, C' = w (warm + beta C) + (1 - w) (cool + alpha C), unlit)
    and silhouettes (seed 003 eq 3.6: s = |N.E|^power, C'' = s C' + (1 - s) color)."""
    tone: bool = False
    warm: tuple = (0.4, 0.4, 0.0)
    cool: tuple = (0.0, 0.0, 0.4)
    alpha: float = 0.2
    beta: float = 0.6
    light: tuple = (0.0, 0.0, 1.0)  # unit, towards the light
    silhouette: bool = False
    silhouette_power: float = 2.0
    silhouette_color: tuple = (0.0, 0.0, 0.0)


def _read_style(obj, where) -> SurfaceStyle:
    style = SurfaceStyle()
    if "tone" in obj:
        tone = _get(obj, "tone", dict, where)
        w = f"{where}.tone"
        style.tone = True
        style.warm, style.cool = _triple(tone, "warm", w), _triple(tone, "cool", w)
        style.alpha, style.beta = _get(tone, "alpha", float, w), _get(tone, "beta", float, w)
        light = _triple(tone, "light", w)
        norm = math.sqrt(sum(c * c for c in light))
        if not (0 <= style.alpha <= 1 and 0 <= style.beta <= 1) or not norm > 0:
            raise SceneReadError(f"{w}: needs alpha and beta in [0, 1] and a nonzero light")
        style.light = tuple(c / norm for c in light)
    if "silhouette" in obj:
        sil = _get(obj, "silhouette", dict, where)
        w = f"{where}.silhouette"
        style.silhouette = True
        style.silhouette_power = _get(sil, "power", float, w)
        style.silhouette_color = _triple(sil, "color", w)
        if not style.silhouette_power > 0:
            raise SceneReadError(f"{w}: key 'power' must be positive")
    return style


@dataclass
class RenderSettings:
    width: int
    height: int
    background: tuple
    samples: int
    validation: bool
    transparent: bool = False  # RGBA output, alpha = coverage
    style: SurfaceStyle = field(default_factory=SurfaceStyle)


@dataclass
class Scene:
    name: str
    folder: str
    bounds_min: tuple
    bounds_max: tuple
    camera: Camera
    render: RenderSettings
    lights: list = field(default_factory=list)
    curves: list = field(default_factory=list)
    volumes: list = field(default_factory=list)
    trace_volumes: list = field(default_factory=list)
    meshes: list = field(default_factory=list)
    glyphs: list = field(default_factory=list)
    overlays: list = field(default_factory=list)
    isosurfaces: list = field(default_factory=list)


def _get(obj, key, kind, where):
    if not isinstance(obj, dict) or key not in obj:
        raise SceneReadError(f"{where}: key '{key}' missing")
    value = obj[key]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise SceneReadError(f"{where}: key '{key}' should be {kind.__name__}")
    return value


def _triple(obj, key, where):
    value = _get(obj, key, list, where)
    if len(value) != 3 or not all(isinstance(v, (int, float)) for v in value):
        raise SceneReadError(f"{where}: key '{key}' should be 3 numbers")
    return tuple(float(v) for v in value)


def _numbers(obj, key, where, count=None):
    value = _get(obj, key, list, where)
    if (count is not None and len(value) != count) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise SceneReadError(f"{where}: key '{key}' should be {count or 'a list of'} numbers")
    return [float(v) for v in value]


def _read_transfer(obj, where) -> Transfer:
    t = _numbers(obj, "t", where)
    absorption = _numbers(obj, "absorption", where)
    emission = _get(obj, "emission", list, where)
    if not 2 <= len(t) <= 32 or len(absorption) != len(t) or len(emission) != len(t):
        raise SceneReadError(f"{where}: t, absorption and emission need the same 2..32 entries")
    if t[0] != 0.0 or t[-1] != 1.0 or any(b <= a for a, b in zip(t, t[1:])):
        raise SceneReadError(f"{where}: t must increase from 0 to 1")
    colours = []
    for c in emission:
        if not isinstance(c, list) or len(c) != 3 or not all(isinstance(v, (int, float)) for v in c):
            raise SceneReadError(f"{where}: emission entries should be [r, g, b]")
        colours.append(tuple(float(v) for v in c))
    return Transfer(t, absorption, colours)


def _read_array(data: bytes, byte_offset: int, typecode: str, count: int, where: str) -> array.array:
    arr = array.array(typecode)
    end = byte_offset + arr.itemsize * count
    if end > len(data):
        raise SceneReadError(f"{where}: file is {len(data)} bytes, array needs {end}")
    arr.frombytes(data[byte_offset:end])
    if sys.byteorder != "little":
        arr.byteswap()
    return arr


def _read_curves(folder: str, entry: dict, where: str) -> Curves:
    path = os.path.join(folder, _get(entry, "file", str, where))
    n_curves = _get(entry, "curves", int, where)
    n_points = _get(entry, "points", int, where)
    layout = _get(entry, "layout", dict, where)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneReadError(f"{path}: cannot read ({e.strerror})") from None
    arrays = {}
    for key, typecode, count in (("offsets", "I", n_curves + 1), ("positions", "f", 3 * n_points),
                                 ("radius", "f", n_points), ("color", "f", 3 * n_points)):
        spec = _get(layout, key, dict, f"{where}.layout")
        arrays[key] = _read_array(data, _get(spec, "byte_offset", int, f"{where}.layout.{key}"), typecode, count,
                                  path)
    offsets = arrays["offsets"]
    if offsets[0] != 0 or offsets[-1] != n_points or any(b < a for a, b in zip(offsets, offsets[1:])):
        raise SceneReadError(f"{path}: curve offsets do not span the {n_points} points")
    shading = _get(entry, "shading", str, where)
    if shading not in ("emission", "diffuse"):
        raise SceneReadError(f"{where}: unknown shading '{shading}'")
    return Curves(_get(entry, "name", str, where), shading, offsets, arrays["positions"], arrays["radius"],
                  arrays["color"])


def _count(obj, key, where) -> int:
    value = _get(obj, key, int, where)
    if value < 0:
        raise SceneReadError(f"{where}: key '{key}' should not be negative")
    return value


def _shading(entry, where) -> str:
    shading = _get(entry, "shading", str, where)
    if shading not in ("emission", "diffuse"):
        raise SceneReadError(f"{where}: unknown shading '{shading}'")
    return shading


def _read_packed(folder: str, entry: dict, where: str, arrays) -> dict:
    """Reads entry['file'] whose entry['layout'] gives the byte offset of each array
    in `arrays` ((key, typecode, count), in file order) and the 'total'. The arrays
    must be packed in that order and the file exactly 'total' bytes long.
    An offset is a number or, as in curve layouts, {"byte_offset": number}."""
    path = os.path.join(folder, _get(entry, "file", str, where))
    layout = _get(entry, "layout", dict, where)
    lw = f"{where}.layout"
    byte_order = layout.get("byte_order", "little")
    if byte_order != "little":
        raise SceneReadError(f"{lw}: key 'byte_order' is {byte_order!r}, only \"little\" is supported")
    expected = 0
    offsets = []
    for key, typecode, count in arrays:
        if isinstance(layout.get(key), dict):
            offset = _get(layout[key], "byte_offset", int, f"{lw}.{key}")
        else:
            offset = _get(layout, key, int, lw)
        if offset != expected:
            raise SceneReadError(f"{lw}: key '{key}' is at byte {offset}, but packed in order it starts at "
                                 f"byte {expected}")
        offsets.append(offset)
        expected += array.array(typecode).itemsize * count
    total = _get(layout, "total", int, lw)
    if total != expected:
        raise SceneReadError(f"{lw}: key 'total' is {total} bytes, but the arrays take {expected}")
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise SceneReadError(f"{path}: cannot read ({e.strerror})") from None
    if len(data) != total:
        raise SceneReadError(f"{path}: file is {len(data)} bytes, {lw} key 'total' says {total}")
    return {key: _read_array(data, offset, typecode, count, path)
            for (key, typecode, count), offset in zip(arrays, offsets)}


def _read_mesh(folder: str, entry: dict, where: str) -> Mesh:
    name = _get(entry, "name", str, where)
    n_vertices = _count(entry, "vertices", where)
    n_triangles = _count(entry, "triangles", where)
    domain = _get(entry, "color_domain", str, where)
    if domain not in ("face", "point"):
        raise SceneReadError(f"{where}: key 'color_domain' is '{domain}', should be \"face\" or \"point\"")
    shading = _shading(entry, where)
    n_colors = n_triangles if domain == "face" else n_vertices
    a = _read_packed(folder, entry, where, (("positions", "f", 3 * n_vertices),
                                            ("triangles", "I", 3 * n_triangles),
                                            ("color", "f", 3 * n_colors)))
    triangles = a["triangles"]
    if len(triangles) and max(triangles) >= n_vertices:
        bad = next(i for i, v in enumerate(triangles) if v >= n_vertices)
        raise SceneReadError(f"{os.path.join(folder, entry['file'])}: {where} key 'triangles': triangle {bad // 3} "
                             f"uses vertex {triangles[bad]}, but there are {n_vertices} vertices")
    return Mesh(name, shading, domain, a["positions"], triangles, a["color"])


def _read_glyphs(folder: str, entry: dict, where: str) -> Glyphs:
    name = _get(entry, "name", str, where)
    n = _count(entry, "instances", where)
    shading = _shading(entry, where)
    shape = _read_mesh(folder, _get(entry, "shape", dict, where), f"{where}.shape")
    a = _read_packed(folder, entry, where, (("position", "f", 3 * n), ("vector", "f", 3 * n),
                                            ("color", "f", 3 * n)))
    return Glyphs(name, shading, shape, a["position"], a["vector"], a["color"])


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _png_size(path: str, where: str) -> tuple:
    """(width, height) from a PNG's header; `where` names the manifest key of the file."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError as e:
        raise SceneReadError(f"{path}: cannot read ({e.strerror})") from None
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise SceneReadError(f"{path}: not a PNG image ({where} key 'file')")
    return (int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big"))


def _read_overlay(folder: str, entry: dict, where: str) -> Overlay:
    name = _get(entry, "name", str, where)
    path = os.path.join(folder, _get(entry, "file", str, where))
    x0, y0, x1, y1 = _numbers(entry, "rect", where, 4)
    if not (0.0 <= x0 < x1 <= 1.0 and 0.0 <= y0 < y1 <= 1.0):
        raise SceneReadError(f"{where}: key 'rect' is {[x0, y0, x1, y1]}, needs 0 <= x0 < x1 <= 1 and "
                             f"0 <= y0 < y1 <= 1")
    return Overlay(name, path, (x0, y0, x1, y1), _png_size(path, where))


_EXR_MAGIC = b"\x76\x2f\x31\x01"


def _exr_size(path: str, where: str) -> tuple:
    """(width, height) from an OpenEXR header's dataWindow; `where` names the key."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)  # attributes before dataWindow are small (channels, compression)
    except OSError as e:
        raise SceneReadError(f"{path}: cannot read ({e.strerror})") from None
    if head[:4] != _EXR_MAGIC:
        raise SceneReadError(f"{path}: not an OpenEXR image ({where})")
    pos = 8
    while pos < len(head) and head[pos] != 0:
        # Attribute: name NUL type NUL int32 size, then the value.
        name_end = head.find(b"\0", pos)
        type_end = head.find(b"\0", name_end + 1)
        if name_end < 0 or type_end < 0 or type_end + 5 > len(head):
            break
        size = int.from_bytes(head[type_end + 1:type_end + 5], "little")
        value = head[type_end + 5:type_end + 5 + size]
        if head[pos:name_end] == b"dataWindow" and len(value) == 16:
            x0, y0, x1, y1 = (int.from_bytes(value[i:i + 4], "little", signed=True) for i in range(0, 16, 4))
            return (x1 - x0 + 1, y1 - y0 + 1)
        pos = type_end + 5 + size
    raise SceneReadError(f"{path}: OpenEXR header without a dataWindow ({where})")


def _positive_ints(obj, key, count, where) -> tuple:
    value = _get(obj, key, list, where)
    if len(value) != count or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value):
        raise SceneReadError(f"{where}: key '{key}' should be {count} positive integers")
    return tuple(value)


def _read_tuple_atlas(folder: str, atlas: dict, where: str) -> TupleAtlas:
    """tuple_atlas, checked as core/scene/manifest.cpp does, plus the images' sizes."""
    path = os.path.join(folder, _get(atlas, "file", str, where))
    normal_path = os.path.join(folder, _get(atlas, "normal_file", str, where)) if "normal_file" in atlas else ""
    dims = _positive_ints(atlas, "dims", 3, where)
    tiles = _positive_ints(atlas, "tiles", 2, where)
    if tiles[0] * tiles[1] < dims[2]:
        raise SceneReadError(f"{where}: key 'tiles' {list(tiles)} holds {tiles[0] * tiles[1]} slices, "
                             f"needs columns * rows >= nz = {dims[2]}")
    voxel = _get(atlas, "voxel", float, where)
    if not voxel > 0:
        raise SceneReadError(f"{where}: key 'voxel' must be positive")
    result = TupleAtlas(path, normal_path, dims, tiles, _triple(atlas, "origin", where), voxel)
    for key, file in (("file", path), ("normal_file", normal_path)):
        size = _exr_size(file, f"{where} key '{key}'") if file else result.size
        if size != result.size:
            raise SceneReadError(f"{file}: image is {size[0]} x {size[1]} pixels, {where} needs "
                                 f"{result.size[0]} x {result.size[1]} ({tiles[0]} x {tiles[1]} tiles of "
                                 f"{dims[0]} x {dims[1]})")
    return result


def _read_depth_cue(cue: dict, where: str) -> DepthCue:
    kind = _get(cue, "type", str, where)
    if kind not in DEPTH_CUES:
        raise SceneReadError(f"{where}: unknown cue '{kind}' (none, lighting, silhouette, tone)")
    light = _triple(cue, "light", where)
    length = math.sqrt(sum(v * v for v in light))
    if not length > 0:
        raise SceneReadError(f"{where}: key 'light' must not be zero")
    return DepthCue(kind, tuple(v / length for v in light), _get(cue, "k_diffuse", float, where),
                    _triple(cue, "specular", where), _get(cue, "shininess", float, where),
                    _get(cue, "silhouette_power", float, where), _triple(cue, "silhouette_color", where),
                    _triple(cue, "warm", where), _triple(cue, "cool", where))


def _read_trace_volume(folder: str, entry: dict, where: str) -> TraceVolume:
    """One trace_volumes[] entry, checked as the C++ reader checks it (core/scene/manifest.cpp)."""
    path = os.path.join(folder, _get(entry, "file", str, where))
    if not os.path.isfile(path):
        raise SceneReadError(f"{path}: trace volume file missing")
    grids = _get(entry, "grids", dict, where)
    gw = f"{where}.grids"
    names = {key: _get(grids, key, str, gw) for key in ("trace_id", "trace_param", "alpha")}
    names.update({key: _get(grids, key, str, gw) for key in ("trace_id2", "normal", "speed") if key in grids})
    app = _get(entry, "appearance", dict, where)
    aw = f"{where}.appearance"
    appearance = os.path.join(folder, _get(app, "file", str, aw))
    slices = _get(app, "slices", int, aw)
    if slices < 1:
        raise SceneReadError(f"{aw}: key 'slices' must be at least 1")
    size = _png_size(appearance, aw)
    if size[0] % slices != 0:
        raise SceneReadError(f"{appearance}: width {size[0]} is not a multiple of {slices} slices ({aw})")
    step_voxels = _get(entry, "step_voxels", float, where)
    if not step_voxels > 0:
        raise SceneReadError(f"{where}: key 'step_voxels' must be positive")
    transfer = _get(entry, "speed_transfer", dict, where)
    tw = f"{where}.speed_transfer"
    speed_max = _get(transfer, "speed_max", float, tw)
    if not speed_max > 0:
        raise SceneReadError(f"{tw}: key 'speed_max' must be positive")
    planes = []
    for plane in _get(entry, "clip_planes", list, where):
        if not (isinstance(plane, list) and len(plane) == 4 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in plane)):
            raise SceneReadError(f"{where}: key 'clip_planes' expects [a, b, c, d] per plane")
        planes.append(tuple(float(v) for v in plane))
    return TraceVolume(_get(entry, "name", str, where), path, appearance, size, slices,
                       _get(app, "param_shift", float, aw), _get(entry, "emission", float, where),
                       _get(entry, "absorption", float, where), step_voxels, **names,
                       depth_cue=_read_depth_cue(_get(entry, "depth_cue", dict, where), f"{where}.depth_cue"),
                       speed_max=speed_max, speed_low=_get(transfer, "low", float, tw),
                       speed_high=_get(transfer, "high", float, tw), clip_planes=planes,
                       atlas=_read_tuple_atlas(folder, _get(entry, "tuple_atlas", dict, where),
                                               f"{where}.tuple_atlas") if "tuple_atlas" in entry else None)


def _read_isosurface(folder: str, entry: dict, where: str) -> Isosurface:
    """One isosurfaces[] entry, checked as the C++ reader checks it (core/scene/manifest.cpp),
    plus that the .vdb exists (Blender opens it)."""
    name = _get(entry, "name", str, where)
    path = os.path.join(folder, _get(entry, "file", str, where))
    if not os.path.isfile(path):
        raise SceneReadError(f"{path}: isosurface file missing ({where} key 'file')")
    level = _get(entry, "level", float, where)
    if not math.isfinite(level):
        raise SceneReadError(f"{where}: key 'level' must be a finite number")
    specular = _get(entry, "specular", float, where)
    if not specular >= 0:
        raise SceneReadError(f"{where}: key 'specular' must not be negative")
    shininess = _get(entry, "shininess", float, where)
    if not shininess >= 1:
        raise SceneReadError(f"{where}: key 'shininess' must be at least 1")
    step_voxels = _get(entry, "step_voxels", float, where)
    if not step_voxels > 0:
        raise SceneReadError(f"{where}: key 'step_voxels' must be positive")
    return Isosurface(name, path, _get(entry, "grid", str, where), level, _triple(entry, "color", where),
                      _shading(entry, where), specular, shininess, step_voxels)


def _optional_list(root, key, where) -> list:
    return _get(root, key, list, where) if key in root else []


def load_scene(manifest_path: str) -> Scene:
    """Reads manifest.json and every file it names; raises SceneReadError."""
    try:
        with open(manifest_path, "r", encoding="utf-8") as f:
            root = json.load(f)
    except OSError as e:
        raise SceneReadError(f"{manifest_path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise SceneReadError(f"{manifest_path}: line {e.lineno}: not valid JSON ({e.msg})") from None
    where = os.path.basename(manifest_path)
    if root.get("format") != "flowscene-scene":
        raise SceneReadError(f"{where}: not a flowscene scene")
    version = _get(root, "manifest_version", int, where)
    if version != SUPPORTED_MANIFEST_VERSION:
        raise SceneReadError(f"{where}: manifest_version {version} is not supported "
                             f"(this add-on reads {SUPPORTED_MANIFEST_VERSION})")
    folder = os.path.dirname(os.path.abspath(manifest_path))

    cam = _get(root, "camera", dict, where)
    camera = Camera(_triple(cam, "position", "camera"), _triple(cam, "look_at", "camera"),
                    _triple(cam, "up", "camera"), _get(cam, "fov_horizontal_deg", float, "camera"))
    projection = cam.get("type", "perspective")
    if projection not in ("perspective", "orthographic"):
        raise SceneReadError(f"{where}: camera.type: {projection!r} is neither perspective nor orthographic")
    if "shift" in cam:
        shift = cam["shift"]
        if not (isinstance(shift, list) and len(shift) == 2 and all(isinstance(v, (int, float)) for v in shift)):
            raise SceneReadError(f"{where}: camera.shift: expected 2 numbers")
        camera.shift = (float(shift[0]), float(shift[1]))
    if "depth_of_field" in cam:
        dof = _get(cam, "depth_of_field", dict, "camera")
        camera.aperture_radius = _get(dof, "aperture_radius", float, "camera.depth_of_field")
        camera.focus_distance = _get(dof, "focus_distance", float, "camera.depth_of_field")
        if not (camera.aperture_radius >= 0 and camera.focus_distance > 0):
            raise SceneReadError(f"{where}: camera.depth_of_field: needs aperture_radius >= 0 and focus_distance > 0")
        if projection == "orthographic" and camera.aperture_radius > 0:
            raise SceneReadError(f"{where}: camera.depth_of_field: needs a perspective camera")
    if projection == "orthographic":
        camera.orthographic = True
        camera.ortho_width = _get(cam, "ortho_width", float, "camera")
        if not camera.ortho_width > 0:
            raise SceneReadError(f"{where}: camera.ortho_width: must be positive")
    rd = _get(root, "render", dict, where)
    render = RenderSettings(_get(rd, "width", int, "render"), _get(rd, "height", int, "render"),
                            _triple(rd, "background", "render"), _get(rd, "samples", int, "render"),
                            _get(rd, "validation", bool, "render"))
    if "transparent" in rd:
        render.transparent = _get(rd, "transparent", bool, "render")
    if "surface_style" in rd:
        render.style = _read_style(_get(rd, "surface_style", dict, "render"), "render.surface_style")
    bounds = _get(root, "bounds", dict, where)
    scene = Scene(_get(root, "scene_name", str, where), folder, _triple(bounds, "min", "bounds"),
                  _triple(bounds, "max", "bounds"), camera, render)
    for i, light in enumerate(_get(root, "lights", list, where)):
        w = f"lights[{i}]"
        scene.lights.append(Light(_triple(light, "direction", w), _triple(light, "color", w),
                                  _get(light, "intensity", float, w)))
        if "angle_deg" in light:
            scene.lights[-1].angle_deg = _get(light, "angle_deg", float, w)
    for i, entry in enumerate(_get(root, "curves", list, where)):
        scene.curves.append(_read_curves(folder, entry, f"curves[{i}]"))
    for i, entry in enumerate(_get(root, "volumes", list, where)):
        w = f"volumes[{i}]"
        path = os.path.join(folder, _get(entry, "file", str, w))
        if not os.path.isfile(path):
            raise SceneReadError(f"{path}: volume file missing")
        volume = Volume(_get(entry, "name", str, w), path, _get(entry, "grid", str, w),
                        _triple(entry, "emission_color", w), _get(entry, "emission", float, w),
                        _get(entry, "absorption", float, w), _get(entry, "step_voxels", float, w))
        if "value_range" in entry:
            lo, hi = _numbers(entry, "value_range", w, 2)
            if not hi > lo:
                raise SceneReadError(f"{w}: key 'value_range' needs max > min")
            volume.value_range = (lo, hi)
        if "transfer" in entry:
            volume.transfer = _read_transfer(_get(entry, "transfer", dict, w), f"{w}.transfer")
        if "color_grid" in entry:
            volume.color_grid = _get(entry, "color_grid", str, w)
        scene.volumes.append(volume)
    for i, entry in enumerate(_optional_list(root, "trace_volumes", where)):
        scene.trace_volumes.append(_read_trace_volume(folder, entry, f"trace_volumes[{i}]"))
    for i, entry in enumerate(_optional_list(root, "meshes", where)):
        scene.meshes.append(_read_mesh(folder, entry, f"meshes[{i}]"))
    for i, entry in enumerate(_optional_list(root, "glyphs", where)):
        scene.glyphs.append(_read_glyphs(folder, entry, f"glyphs[{i}]"))
    for i, entry in enumerate(_optional_list(root, "overlays", where)):
        scene.overlays.append(_read_overlay(folder, entry, f"overlays[{i}]"))
    for i, entry in enumerate(_optional_list(root, "isosurfaces", where)):
        scene.isosurfaces.append(_read_isosurface(folder, entry, f"isosurfaces[{i}]"))
    return scene

