"""TOML cell files for :class:`kr16kin.cell.scene.Scene`: units declared, poses as xyz + rpy or KUKA abc.

The file format only: :func:`load` and :func:`loads` return a cell's parts (:class:`Cell`: obstacles,
mount, name), which :meth:`kr16kin.cell.scene.Scene.load` makes a scene of; :func:`dumps` writes them.

Units: SI (metres, radians) in Python. A TOML cell file declares its own, ``[units]
length = "mm" | "m"`` and ``angle = "deg" | "rad"`` (both required), and gives each pose as
``xyz`` plus either ``rpy`` (URDF roll-pitch-yaw, ``R = Rz Ry Rx``) or ``abc`` (KUKA A, B,
C, intrinsic Z-Y'-X'', the same rotation as ``rpy = (C, B, A)``)::

    name = "demo cell"
    [units]
    length = "mm"
    angle = "deg"
    [robot]
    mount = { xyz = [0, 0, 0], abc = [0, 0, 0] }
    [[obstacle]]
    name = "table"
    type = "box"                      # box | sphere | cylinder | mesh
    size = [700, 900, 750]
    xyz = [800, 0, 375]
    [[obstacle]]
    name = "pillar"
    type = "cylinder"
    radius = 80
    length = 2200
    xyz = [-450, 0, 1100]

A mesh obstacle takes ``path`` (relative to the TOML file), ``scale`` (a number or three;
the file's coordinates times ``scale`` are in the declared length unit) and ``convex``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, SceneError, short_repr
from ..files import read_input_text
from .shapes import Box, Cylinder, Mesh, Obstacle, Sphere

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["Cell", "load", "loads", "dumps"]

_LENGTH = {"m": 1.0, "mm": 1e-3}
_ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}


class Cell(NamedTuple):
    """A cell file's content, in the order of :class:`kr16kin.cell.scene.Scene`'s fields."""

    objects: tuple[Obstacle, ...]
    mount: NDArray[np.float64]  # (4, 4) the robot's base frame in the cell frame
    name: str


def load(path: str | Path) -> Cell:
    """Read a TOML cell file (a BOM and CRLF line ends are fine), through :mod:`kr16kin.files`:
    a regular file of at most ``MAX_INPUT_BYTES["cell"]`` (16 MiB).

    Raises:
        SceneError: the file cannot be read (missing, a folder, FIFO or device, too large, not
            UTF-8) or parsed, lacks the unit declaration, or holds an unknown key or obstacle
            type, a missing or bad field (named in the message).
    """
    p = Path(path)
    try:
        text = read_input_text(p, kind="cell", what="cell file", encoding="UTF-8")
    except InputError as exc:
        raise SceneError(p, "cannot read the cell file: " + str(exc).replace(f"cell file {str(p)!r} ", "", 1)) from None
    return loads(text, base_dir=p.parent, source=str(p))


def loads(text: str, *, base_dir: str | Path = ".", source: str = "<string>") -> Cell:
    """Parse TOML text; mesh paths are relative to ``base_dir``. See :func:`load`."""
    if not isinstance(text, str):
        raise SceneError(source, f"a cell is TOML text (str), got {type(text).__name__}")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, f"not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise SceneError(source, "not a cell: arrays or inline tables nested too deeply for TOML's parser") from None
    try:
        return _from_dict(doc, Path(base_dir), source)
    except InputError as exc:
        raise SceneError(source, str(exc)) from None


def dumps(objects: tuple[Obstacle, ...], mount: NDArray[np.float64], name: str, *, length: str = "mm",
          angle: str = "deg") -> str:
    """A cell (obstacles, mount, name) as a TOML cell file in the given units (meshes keep their paths, made absolute)."""
    if length not in _LENGTH or angle not in _ANGLE:
        raise InputError(f"units must be length in {sorted(_LENGTH)} and angle in {sorted(_ANGLE)}, "
                         f"got {length!r}, {angle!r}")
    L, A = _LENGTH[length], _ANGLE[angle]

    def num(x: float) -> str:
        return repr(float(x))

    def vec(v: Any) -> str:
        return "[" + ", ".join(num(x) for x in v) + "]"

    def pose_fields(T: NDArray) -> str:
        from scipy.spatial.transform import Rotation  # here, as in _pose

        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
        return f"xyz = {vec(T[:3, 3] / L)}\nrpy = {vec(rpy / A)}\n"

    out = [f"name = {_quote(name)}", "[units]", f'length = "{length}"', f'angle = "{angle}"', "[robot]",
           "[robot.mount]", pose_fields(mount)]
    for o in objects:
        out.append(f"[[obstacle]]\nname = {_quote(o.name)}\ntype = \"{o.kind}\"")
        if isinstance(o, Box):
            out.append(f"size = {vec(np.asarray(o.size) / L)}")
        elif isinstance(o, Sphere):
            out.append(f"radius = {num(o.radius / L)}")
        elif isinstance(o, Cylinder):
            out.append(f"radius = {num(o.radius / L)}\nlength = {num(o.length / L)}")
        else:
            out.append(f"path = {_quote(str(Path(o.path).resolve()))}\nscale = {vec(np.asarray(o.scale) / L)}\n"
                       f"convex = {'true' if o.convex else 'false'}")
        out.append(pose_fields(o.pose))
    return "\n".join(out)


def _quote(s: str) -> str:
    """``s`` as a TOML basic string: quotes, backslashes and control characters escaped."""
    return '"' + "".join(f"\\{c}" if c in '"\\' else c if " " <= c != "\x7f" else f"\\u{ord(c):04x}"
                         for c in s) + '"'


def _choice(table: dict[str, Any], key: str, options: dict[str, float], what: str) -> float:
    v = table[key]
    if not isinstance(v, str) or v not in options:
        raise InputError(f"{what}.{key} must be one of {sorted(options)}, got {short_repr(v)}")
    return options[v]


def _only(table: dict[str, Any], keys: set[str], what: str) -> None:
    unknown = sorted(set(table) - keys)
    if unknown:
        raise InputError(f"{what}: unknown key(s) {', '.join(map(repr, unknown))}; expected {', '.join(sorted(keys))}")


def _from_dict(doc: dict[str, Any], base: Path, source: str) -> Cell:
    units = doc.get("units")
    if not isinstance(units, dict) or "length" not in units or "angle" not in units:
        raise InputError('declare the units: [units] length = "mm" or "m", angle = "deg" or "rad"')
    _only(units, {"length", "angle"}, "[units]")
    L, A = _choice(units, "length", _LENGTH, "units"), _choice(units, "angle", _ANGLE, "units")
    _only(doc, {"name", "units", "robot", "obstacle"}, "top level")
    robot = doc.get("robot", {})
    if not isinstance(robot, dict):
        raise InputError(f"[robot] must be a table holding only mount, got {short_repr(robot)}")
    _only(robot, {"mount"}, "[robot]")
    mount = _pose(robot.get("mount", {}), L, A, "robot.mount", strict=True)
    objs = []
    entries = doc.get("obstacle", [])
    if not isinstance(entries, list):
        raise InputError("obstacles are an array of tables: [[obstacle]]")
    for i, e in enumerate(entries):
        try:
            objs.append(_obstacle(e, i, L, A, base))
        except InputError as exc:  # a Box/Sphere/... refusal names the field, not the obstacle's place
            msg = str(exc)
            raise InputError(msg if msg.startswith(f"obstacle {i}") else f"obstacle {i}: {msg}") from None
    name = doc.get("name", Path(source).stem if source != "<string>" else "cell")
    if not isinstance(name, str):
        raise InputError(f"name must be a string, got {short_repr(name)}")
    return Cell(tuple(objs), mount, name)


_FIELDS = {"box": {"size"}, "sphere": {"radius"}, "cylinder": {"radius", "length"},
           "mesh": {"path", "scale", "convex"}}
_POSE_KEYS = {"xyz", "rpy", "abc"}


def _number(v: Any, what: str) -> float:
    """A TOML number (not a bool) as a finite float, or :class:`InputError` naming ``what``."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{what} must be a number, got {short_repr(v)}")
    try:
        x = float(v)
    except OverflowError:  # an integer of hundreds of digits
        x = math.inf
    if not math.isfinite(x):
        raise InputError(f"{what} must be a finite number, got {short_repr(v)}")
    return x


def _obstacle(e: Any, i: int, L: float, A: float, base: Path) -> Obstacle:
    if not isinstance(e, dict):
        raise InputError(f"obstacle {i} must be a table, got {short_repr(e)}")
    name = e.get("name", "")
    if not isinstance(name, str):
        raise InputError(f"obstacle {i}: name must be a string, got {short_repr(name)}")
    what = f"obstacle {i}" + (f" ({name!r})" if name else "")
    kind = e.get("type")
    if not isinstance(kind, str) or kind not in _FIELDS:
        raise InputError(f"{what}: type must be one of {sorted(_FIELDS)}, got {short_repr(kind)}")
    unknown = sorted(set(e) - _FIELDS[kind] - {"name", "type"} - _POSE_KEYS)
    if unknown:
        raise InputError(f"{what}: unknown field(s) {', '.join(map(repr, unknown))} for a {kind}")
    missing = sorted(_FIELDS[kind] - {"scale", "convex"} - set(e))
    if missing:
        raise InputError(f"{what}: a {kind} needs {', '.join(missing)}")
    T = _pose(e, L, A, what)

    def length(key: str) -> float:
        return _number(e[key], f"{what}: {key}") * L

    if kind == "box":
        size = e["size"]
        if not isinstance(size, list) or len(size) != 3:
            raise InputError(f"{what}: size must be 3 numbers, got {short_repr(size)}")
        return Box(tuple(_number(x, f"{what}: size[{j}]") * L for j, x in enumerate(size)), T, name)
    if kind == "sphere":
        return Sphere(length("radius"), T, name)
    if kind == "cylinder":
        return Cylinder(length("radius"), length("length"), T, name)
    scale = e.get("scale", 1.0)
    scale = [scale] * 3 if isinstance(scale, (int, float)) and not isinstance(scale, bool) else scale
    if not isinstance(scale, list) or len(scale) != 3:
        raise InputError(f"{what}: scale must be a number or 3 numbers, got {short_repr(e.get('scale'))}")
    scale_m = tuple(_number(x, f"{what}: scale[{j}]") * L for j, x in enumerate(scale))
    convex = e.get("convex", False)
    if not isinstance(convex, bool):
        raise InputError(f"{what}: convex must be true or false, got {short_repr(convex)}")
    if not isinstance(e["path"], str) or not e["path"]:
        raise InputError(f"{what}: path must be a file name (a string), got {short_repr(e['path'])}")
    path = Path(e["path"])
    return Mesh(path if path.is_absolute() else base / path, T, scale_m, name, convex)


def _vector(e: dict[str, Any], key: str, what: str) -> NDArray[np.float64] | None:
    if key not in e:
        return None
    v = e[key]
    if not isinstance(v, list) or len(v) != 3:
        raise InputError(f"{what}: {key} must be 3 numbers, got {short_repr(v)}")
    return np.array([_number(x, f"{what}: {key}[{j}]") for j, x in enumerate(v)])


def _pose(e: Any, L: float, A: float, what: str, strict: bool = False) -> NDArray[np.float64]:
    from scipy.spatial.transform import Rotation  # here: scipy.spatial takes 0.3 s to import (`kr16kin ik` reads no cell)

    if not isinstance(e, dict):
        raise InputError(f"{what} must be a table with xyz and rpy or abc, got {short_repr(e)}")
    if strict:
        _only(e, _POSE_KEYS, what)
    xyz, rpy, abc = (_vector(e, k, what) for k in ("xyz", "rpy", "abc"))
    if rpy is not None and abc is not None:
        raise InputError(f"{what}: give rpy or abc, not both")
    T = np.eye(4)
    if xyz is not None:
        T[:3, 3] = xyz * L
    with np.errstate(over="ignore", invalid="ignore"):
        if rpy is not None:
            T[:3, :3] = Rotation.from_euler("xyz", rpy * A).as_matrix()
        elif abc is not None:
            T[:3, :3] = Rotation.from_euler("ZYX", abc * A).as_matrix()
    return T
