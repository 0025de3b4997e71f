"""Reads an exported flowscene scene: manifest.json plus the binary files it names.

No bpy here: this module runs under plain Python (the add-on's tests do just that),
and returns plain data that the Blender builders turn into objects. Arrays are
``array.array`` (typecodes 'I' and 'f'), which numpy wraps without a copy
(``numpy.frombuffer``). The schema is docs/manifest.md in the flowscene sources.
"""

from __future__ import annotations

import array
import json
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


@dataclass
class Light:
    direction: tuple
    color: tuple
    intensity: float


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


@dataclass
class RenderSettings:
    width: int
    height: int
    background: tuple
    samples: int
    validation: bool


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
    rd = _get(root, "render", dict, where)
    render = RenderSettings(_get(rd, "width", int, "render"), _get(rd, "height", int, "render"),
                            _triple(rd, "background", "render"), _get(rd, "samples", int, "render"),
                            _get(rd, "validation", bool, "render"))
    bounds = _get(root, "bounds", dict, where)
    scene = Scene(_get(root, "scene_name", str, where), folder, _triple(bounds, "min", "bounds"),
                  _triple(bounds, "max", "bounds"), camera, render)
    for i, light in enumerate(_get(root, "lights", list, where)):
        w = f"lights[{i}]"
        scene.lights.append(Light(_triple(light, "direction", w), _triple(light, "color", w),
                                  _get(light, "intensity", float, w)))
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
    return scene

