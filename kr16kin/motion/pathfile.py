"""Path files: a TCP path as CSV rows ``X Y Z A B C`` (mm, deg) or as a JSON path object.

CSV (what a spreadsheet or a teach pendant export gives)::

    # optional comment lines
    X_mm,Y_mm,Z_mm,A_deg,B_deg,C_deg        (optional header naming the units)
    450,50,950,0,-140,0
    750,-50,1100,0,-140,0

one pose per row, KUKA XYZABC (``R = Rz(A) Ry(B) Rx(C)``), separated by commas, semicolons,
tabs or spaces. Without a header the columns are X Y Z [mm] A B C [deg]; a header must name
each column's unit (``x_mm``/``x_m``, ``a_deg``/``a_rad``, or ``X [mm]``, ``A (rad)``; any
order, other columns ignored: the CSV of ``kr16kin program`` reads the same), and one that
does not is refused rather than guessed; UTF-8 with or without a byte-order mark, LF or CRLF line ends (Excel's "CSV
UTF-8"). The rows become a :class:`~kr16kin.motion.paths.PosePolyline`: straight segments
through the positions, the orientation turning from row to row.

JSON: one path object, units in the keys (what :func:`path_to_dict` writes, e.g. the demo's
``line_path.json``)::

    {"format": "kr16kin.path", "format_version": 1, "type": "line",
     "start_m": [0.45, 0.05, 0.95], "end_m": [0.75, -0.05, 1.1],
     "rotation_abc_deg": [0, -140, 0], "orientation": "constant"}

``type`` is ``line`` (``start_m``, ``end_m``), ``arc`` (``centre_m``, ``axis``, ``start_m``,
``angle_rad``; or ``through_m``: three points), ``polyline`` (``points_m``) or ``poses``
(``xyzabc_mm_deg``: rows as in the CSV); ``rotation_abc_deg`` the (start) rotation,
``end_rotation_abc_deg`` and ``"orientation": "slerp"`` for one that turns.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..poses import from_kuka, to_kuka
from .paths import Arc, CartesianPath, Line, Polyline, PosePolyline

__all__ = ["FORMAT", "path_from_dict", "path_to_dict", "read_path_file"]

#: The ``format`` tag of a JSON path object.
FORMAT = "kr16kin.path"


def _text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"path file {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"path file {path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                         "save it as UTF-8 (Excel: 'CSV UTF-8')") from None


def read_path_file(path: str | Path) -> CartesianPath:
    """The path in file ``path``: JSON (``.json``, or text starting with ``{``) or CSV rows.

    Raises:
        InputError: unreadable, not UTF-8, malformed rows or objects (the line or key named).
    """
    p = Path(path)
    text = _text(p)
    if p.suffix.lower() == ".json" or text.lstrip().startswith("{"):
        try:
            obj = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"path file {p}: not valid JSON ({exc})") from None
        return path_from_dict(obj, where=f"path file {p}")
    return _from_rows(text, f"path file {p}")


_HEADER = re.compile(r"^\s*([xyzabc])\s*(?:_|\[|\(|\s)\s*(mm|m|deg|rad)\s*[\])]?\s*$", re.I)
_SCALE = {"mm": 1.0, "m": 1000.0, "deg": 1.0, "rad": 180.0 / math.pi}  # to mm and deg


def _header(fields: list[str], where: str, lineno: int) -> tuple[list[int], list[float]]:
    """Columns and scales (to mm, deg) of X Y Z A B C from a header that names their units."""
    found: dict[str, tuple[int, float]] = {}
    for i, f in enumerate(fields):
        m = _HEADER.match(f)
        if m:
            found.setdefault(m.group(1).lower(), (i, _SCALE[m.group(2).lower()]))
    missing = [k for k in "xyzabc" if k not in found]
    if missing:
        raise InputError(f"{where}: line {lineno}: the header {','.join(fields)!r} does not name the unit of "
                         f"{', '.join(k.upper() for k in missing)} (expected e.g. x_mm or 'X [mm]', a_deg or "
                         "'A [rad]'); without a header the rows are X Y Z [mm] A B C [deg]")
    bad = [k for k in "xyz" if found[k][1] not in (1.0, 1000.0)] + [k for k in "abc" if found[k][1] in (1.0, 1000.0)
                                                                      and found[k][1] != 1.0]
    if bad:  # pragma: no cover - the regex pairs units with any letter; lengths for xyz, angles for abc
        raise InputError(f"{where}: line {lineno}: wrong kind of unit for {', '.join(bad)}")
    return [found[k][0] for k in "xyzabc"], [found[k][1] for k in "xyzabc"]


def _from_rows(text: str, where: str) -> PosePolyline:
    rows: list[list[float]] = []
    header: tuple[list[int], list[float]] | None = None
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        delim = ";" if ";" in s else ("," if "," in s else None)
        fields = next(csv.reader([s], delimiter=delim)) if delim else s.split()
        fields = [f.strip() for f in fields]
        try:
            if header is not None:
                cols, scale = header
                picked = [float(fields[c]) * k for c, k in zip(cols, scale)]
            else:
                picked = [float(f) for f in fields if f != ""]
        except (ValueError, IndexError):
            if header is None and not rows:
                header = _header(fields, where, lineno)
                continue
            raise InputError(f"{where}: line {lineno}: expected numbers X Y Z A B C, got {s!r}") from None
        if len(picked) != 6 or not all(map(math.isfinite, picked)):
            raise InputError(f"{where}: line {lineno}: expected 6 finite numbers X Y Z A B C, got {s!r}")
        rows.append(picked)
    if len(rows) < 2:
        raise InputError(f"{where}: a path needs at least 2 rows X Y Z A B C, found {len(rows)}")
    try:
        return PosePolyline(from_kuka(np.array(rows)))
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def _abc(R: np.ndarray) -> list[float]:
    T = np.eye(4)
    T[:3, :3] = R
    return [float(x) for x in to_kuka(T)[3:]]


def _rot(abc: Any, key: str, where: str) -> np.ndarray:
    v = _vec(abc, 3, key, where)
    return from_kuka(0.0, 0.0, 0.0, *v)[:3, :3]


def _vec(x: Any, n: int, key: str, where: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise InputError(f"{where}: {key!r} must be {n} finite numbers, got {x!r}")
    return a


def path_to_dict(path: CartesianPath) -> dict[str, Any]:
    """A JSON-ready object of ``path`` (see the module docstring), read back by :func:`path_from_dict`."""
    d: dict[str, Any] = {"format": FORMAT, "format_version": 1}
    if isinstance(path, PosePolyline):
        T = path.poses(path._cum)
        return {**d, "type": "poses", "xyzabc_mm_deg": to_kuka(T).tolist(), "length_m": path.length}
    if isinstance(path, Line):
        d.update(type="line", start_m=path.p0.tolist(), end_m=path.p1.tolist())
    elif isinstance(path, Arc):
        d.update(type="arc", centre_m=path.centre.tolist(), axis=path.axis.tolist(),
                 start_m=(path.centre + path.radius * path._u).tolist(), angle_rad=path.angle)
    elif isinstance(path, Polyline):
        d.update(type="polyline", points_m=path.points.tolist())
    else:
        raise InputError(f"path_to_dict: no file form for {type(path).__name__}")
    d["rotation_abc_deg"] = _abc(path.R0)
    d["orientation"] = path.orientation
    if path.orientation == "slerp":
        d["end_rotation_abc_deg"] = _abc(path.R1)
    d["length_m"] = path.length
    return d


def path_from_dict(obj: Any, where: str = "path object") -> CartesianPath:
    """The path of a JSON object (see the module docstring).

    Raises:
        InputError: not an object, an unknown ``format`` or ``type``, a missing or malformed key.
    """
    if not isinstance(obj, dict):
        raise InputError(f"{where}: expected a JSON object, got {type(obj).__name__}")
    fmt = obj.get("format", FORMAT)
    if fmt != FORMAT:
        raise InputError(f"{where}: format {fmt!r} is not a path ({FORMAT!r})")
    kind = obj.get("type")

    def need(key: str) -> Any:
        if key not in obj:
            raise InputError(f"{where}: a {kind!r} path needs the key {key!r}")
        return obj[key]

    orientation = obj.get("orientation", "constant")
    if orientation not in ("constant", "slerp"):
        raise InputError(f"{where}: 'orientation' must be 'constant' or 'slerp', got {orientation!r}")
    R0 = _rot(obj.get("rotation_abc_deg", [0.0, 0.0, 0.0]), "rotation_abc_deg", where)
    R1 = _rot(obj["end_rotation_abc_deg"], "end_rotation_abc_deg", where) if "end_rotation_abc_deg" in obj else None
    if orientation == "slerp" and R1 is None:
        raise InputError(f"{where}: 'orientation': 'slerp' needs 'end_rotation_abc_deg'")
    try:
        if kind == "line":
            T0, T1 = np.eye(4), np.eye(4)
            T0[:3, :3], T1[:3, :3] = R0, (R0 if R1 is None else R1)
            T0[:3, 3], T1[:3, 3] = _vec(need("start_m"), 3, "start_m", where), _vec(need("end_m"), 3, "end_m", where)
            return Line(T0, T1, orientation=orientation)
        if kind == "arc":
            if "through_m" in obj:
                pts = np.asarray(obj["through_m"], dtype=float)
                if pts.shape != (3, 3):
                    raise InputError(f"{where}: 'through_m' must be 3 points [m], got shape {pts.shape}")
                return Arc.through(*pts, rotation=R0, orientation=orientation, end_rotation=R1)
            return Arc(_vec(need("centre_m"), 3, "centre_m", where), _vec(need("axis"), 3, "axis", where),
                       _vec(need("start_m"), 3, "start_m", where), float(need("angle_rad")), rotation=R0,
                       orientation=orientation, end_rotation=R1)
        if kind == "polyline":
            return Polyline(np.asarray(need("points_m"), dtype=float), rotation=R0, orientation=orientation,
                            end_rotation=R1)
        if kind == "poses":
            rows = np.asarray(need("xyzabc_mm_deg"), dtype=float)
            return PosePolyline(from_kuka(rows))
    except InputError as exc:
        msg = str(exc)
        raise InputError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: malformed values ({exc})") from None
    raise InputError(f"{where}: 'type' must be 'line', 'arc', 'polyline' or 'poses', got {kind!r}")
