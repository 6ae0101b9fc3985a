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

Strict reading (a file that is not exactly this is refused with its line or key, never guessed):

* files are opened through :mod:`kr16kin.files` (a regular file of at most 256 MiB; a FIFO or a
  device is refused) and hold at most :data:`MAX_ROWS` = 100 000 poses or points;
* a CSV number is ASCII: an optional sign, digits with an optional ``.`` and an optional
  exponent (``465``, ``-0.5``, ``1e3``); ``4_65.0``, ``inf``, ``nan`` and non-ASCII digits
  (Arabic ``٤٦٥``, full-width ``４６５``), which Python's ``float()`` would take, are refused;
* a header names each column's unit by kind: lengths (``mm``, ``m``) for X Y Z, angles
  (``deg``, ``rad``) for A B C (``x_deg`` is refused), each column once;
* JSON: a key given twice, ``NaN``/``Infinity``, an unknown key, text or ``true`` where a
  number belongs, and nesting deeper than the format's are refused;
* every coordinate within :data:`MAX_COORDINATE_M` = 1000 m of the base.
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
from numpy.typing import NDArray

from ..errors import InputError, short_repr
from ..files import read_input_text
from ..poses import from_kuka, to_kuka
from .paths import Arc, CartesianPath, Line, Polyline, PosePolyline

__all__ = ["FORMAT", "MAX_ROWS", "MAX_COORDINATE_M", "parse_number", "path_from_dict", "path_to_dict",
           "read_path_file", "read_pose_rows", "write_csv"]

#: The ``format`` tag of a JSON path object.
FORMAT = "kr16kin.path"
#: Most poses (CSV rows, ``xyzabc_mm_deg`` rows) or points (``points_m``) a path file may hold.
MAX_ROWS = 100_000
#: Largest |coordinate| of a position in a path file [m].
MAX_COORDINATE_M = 1000.0

_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def parse_number(text: str) -> float | None:
    """The value of a number written in ASCII (sign, digits, optional ``.`` and exponent), else None.

    Python's ``float()`` also takes ``4_65.0``, ``inf``, ``nan`` and any Unicode digits (``٤٦٥``);
    a file written by a spreadsheet or a controller never means those as numbers.
    """
    if not _NUMBER.fullmatch(text):
        return None
    x = float(text)
    return x if math.isfinite(x) else None


def _text(path: Path) -> str:
    try:
        return read_input_text(path, kind="path", what="path file", encoding="UTF-8")
    except InputError as exc:
        msg = str(exc)
        if "not UTF-8 text" in msg:
            msg += " (save it as UTF-8; Excel: 'CSV UTF-8')"
        raise InputError(msg) from None


def read_path_file(path: str | Path) -> CartesianPath:
    """The path in file ``path``: JSON (``.json``, or text starting with ``{``) or CSV rows.

    Raises:
        InputError: unreadable, not UTF-8, malformed rows or objects (the line or key named).
    """
    p = Path(path)
    text = _text(p)
    if _is_json(p, text):
        return path_from_dict(_json(text, f"path file {p}"), where=f"path file {p}")
    where = f"path file {p}"
    rows = _rows_mm_deg(text, where)
    try:
        return PosePolyline(from_kuka(np.array(rows)))
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def read_pose_rows(path: str | Path) -> NDArray[np.float64]:
    """The TCP poses ``(P, 4, 4)`` [m] of a path file's rows, as written (two rows may share a position:
    accuracy points that only turn the tool), for ``kr16kin program``: CSV rows as
    :func:`read_path_file` reads them, or a JSON path of ``type`` ``poses``.

    Raises:
        InputError: as :func:`read_path_file`; a JSON path of another type (it has no rows).
    """
    p = Path(path)
    text = _text(p)
    where = f"path file {p}"
    if _is_json(p, text):
        obj = _json(text, where)
        kind = obj.get("type") if isinstance(obj, dict) else None
        if kind != "poses":
            raise InputError(f"{where}: a JSON path of type {short_repr(kind)} has no rows of poses; "
                             "expected 'type': 'poses' (xyzabc_mm_deg) or CSV rows X Y Z A B C")
        path = path_from_dict(obj, where=where)
        return path.poses(path._cum)
    return from_kuka(np.array(_rows_mm_deg(text, where)))


def write_csv(path: Path, header: list[str], rows: Any) -> Path:
    """Write a CSV file: the ``header`` row, then ``rows`` (floats with 12 significant digits, other
    values as they print); comma-separated, CRLF line ends (the :mod:`csv` module's, as Excel
    writes), UTF-8. Returns ``path``."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([f"{x:.12g}" if isinstance(x, (float, np.floating)) else x for x in r])
    return Path(path)


def _is_json(p: Path, text: str) -> bool:
    return p.suffix.lower() == ".json" or text.lstrip().startswith("{")


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise InputError(f"the key {short_repr(k)} is given twice")
        out[k] = v
    return out


def _no_constant(name: str) -> Any:
    raise InputError(f"{name} is not a number of a path file")


def _json(text: str, where: str) -> Any:
    """JSON text parsed strictly: no repeated keys, no NaN/Infinity, no nesting past what a path needs."""
    depth = max_depth = 0
    for ch in text:  # brackets inside strings count too: a stricter bound, never a looser one
        if ch in "[{":
            depth += 1
            max_depth = max(max_depth, depth)
        elif ch in "]}":
            depth -= 1
    if max_depth > 8:
        raise InputError(f"{where}: JSON nested {max_depth} deep; a path object needs at most 3 levels")
    try:
        return json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_no_constant)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: not valid JSON ({exc})") from None
    except (ValueError, RecursionError) as exc:  # an integer past Python's digit limit
        raise InputError(f"{where}: not a path object ({' '.join(str(exc).split())[:120]})") from None


_HEADER = re.compile(r"^\s*([xyzabc])\s*(?:_|\[|\(|\s)\s*(mm|m|deg|rad)\s*[\])]?\s*$", re.I | re.A)
_QUOTED = re.compile(r'"[^"]*"')
_DECIMAL_COMMA = re.compile(r"[+-]?[0-9]+,[0-9]+(?:[eE][+-]?[0-9]+)?")
_SCALE = {"mm": 1.0, "m": 1000.0, "deg": 1.0, "rad": 180.0 / math.pi}  # to mm and deg


def _header(fields: list[str], where: str, lineno: int) -> tuple[list[int], list[float]]:
    """Columns and scales (to mm, deg) of X Y Z A B C from a header that names their units."""
    found: dict[str, tuple[int, float]] = {}
    for i, f in enumerate(fields):
        m = _HEADER.match(f)
        if m:
            axis, unit = m.group(1).lower(), m.group(2).lower()
            if (axis in "xyz") != (unit in ("mm", "m")):
                kind = "a length (mm or m)" if axis in "xyz" else "an angle (deg or rad)"
                raise InputError(f"{where}: line {lineno}: column {f!r}: {axis.upper()} is {kind}, not {unit}")
            if axis in found:
                raise InputError(f"{where}: line {lineno}: column {f!r}: {axis.upper()} is named twice")
            found[axis] = (i, _SCALE[unit])
    missing = [k for k in "xyzabc" if k not in found]
    if missing:
        raise InputError(f"{where}: line {lineno}: the header {','.join(fields)!r} does not name the unit of "
                         f"{', '.join(k.upper() for k in missing)} (expected e.g. x_mm or 'X [mm]', a_deg or "
                         "'A [rad]'); without a header the rows are X Y Z [mm] A B C [deg]")
    return [found[k][0] for k in "xyzabc"], [found[k][1] for k in "xyzabc"]


def _rows_mm_deg(text: str, where: str) -> list[list[float]]:
    """The CSV rows X Y Z [mm] A B C [deg] of a path file's text (at least 2)."""
    rows: list[list[float]] = []
    header: tuple[list[int], list[float]] | None = None
    for lineno, line in enumerate(io.StringIO(text, newline=None), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        bare = _QUOTED.sub("", s)  # a separator inside a quoted field does not count
        delim = ";" if ";" in bare else ("," if "," in bare else None)
        try:
            fields = next(csv.reader([s], delimiter=delim)) if delim else s.split()
        except csv.Error as exc:
            raise InputError(f"{where}: line {lineno}: cannot be read as CSV ({exc})") from None
        if delim == ";" and any(_DECIMAL_COMMA.fullmatch(f.strip()) for f in fields):
            bad = next(f.strip() for f in fields if _DECIMAL_COMMA.fullmatch(f.strip()))
            raise InputError(f"{where}: line {lineno}: {short_repr(bad, 40)} has a decimal comma; "
                             "expected a decimal point (save the CSV with '.' as the decimal separator)")
        fields = [f.strip() for f in fields]
        if header is not None:
            cols, scale = header
            values = [parse_number(fields[c]) if c < len(fields) else None for c in cols]
            picked = [v * k for v, k in zip(values, scale) if v is not None]
            ok = len(picked) == 6
        else:
            values = [parse_number(f) for f in fields if f != ""]
            picked = [v for v in values if v is not None]
            ok = len(picked) == len(values)
            if not ok and not rows and not picked:  # no field is a number: the header
                header = _header(fields, where, lineno)
                continue
        if not ok:
            bad = next((f for f in fields if f != "" and parse_number(f) is None), "")
            raise InputError(f"{where}: line {lineno}: expected numbers X Y Z A B C (ASCII digits), "
                             f"got {short_repr(bad, 40)} in {short_repr(s, 80)}")
        if len(picked) != 6 or not all(map(math.isfinite, picked)):
            raise InputError(f"{where}: line {lineno}: expected 6 finite numbers X Y Z A B C, got {short_repr(s, 80)}")
        far = [v for v in picked[:3] if abs(v) > 1e3 * MAX_COORDINATE_M]
        if far:
            raise InputError(f"{where}: line {lineno}: coordinate {far[0]:g} mm is farther than "
                             f"{MAX_COORDINATE_M:g} m from the base")
        if len(rows) >= MAX_ROWS:
            raise InputError(f"{where}: line {lineno}: more than {MAX_ROWS} rows; split the path")
        rows.append(picked)
    if len(rows) < 2:
        raise InputError(f"{where}: a path needs at least 2 rows X Y Z A B C, found {len(rows)}")
    return rows


def _abc(R: np.ndarray) -> list[float]:
    T = np.eye(4)
    T[:3, :3] = R
    return [float(x) for x in to_kuka(T)[3:]]


def _rot(abc: Any, key: str, where: str) -> np.ndarray:
    v = _vec(abc, 3, key, where)
    return from_kuka(0.0, 0.0, 0.0, *v)[:3, :3]


def _reals(x: Any, key: str, where: str, expected: str) -> np.ndarray:
    """``x`` as a float array if it is a number, or (nested) lists / an array of numbers only."""
    def flat_ok(v: Any) -> bool:
        if isinstance(v, (list, tuple)):
            return all(flat_ok(w) for w in v)
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))

    a = None
    if isinstance(x, np.ndarray) and x.dtype.kind in "iuf" or flat_ok(x):
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError, OverflowError):  # ragged lists, 400-digit integers
            a = None
    if a is None or not np.all(np.isfinite(a)):
        raise InputError(f"{where}: {key!r} must be {expected}, got {short_repr(x)}")
    return a


def _vec(x: Any, n: int, key: str, where: str) -> np.ndarray:
    a = _reals(x, key, where, f"{n} finite numbers")
    if a.shape != (n,):
        raise InputError(f"{where}: {key!r} must be {n} finite numbers, got {short_repr(x)}")
    return a


def _rows(x: Any, n: int, key: str, where: str, unit: str) -> np.ndarray:
    """``(P, n)`` rows of finite numbers, at most :data:`MAX_ROWS` of them."""
    if isinstance(x, (list, np.ndarray)) and len(x) > MAX_ROWS:
        raise InputError(f"{where}: {key!r} holds {len(x)} rows; at most {MAX_ROWS}")
    a = _reals(x, key, where, f"rows of {n} finite numbers")
    if a.ndim != 2 or a.shape[1] != n:
        raise InputError(f"{where}: {key!r} must be rows of {n} finite numbers, got shape {a.shape}")
    _near(a[:, :3] * unit, key, where)
    return a


def _near(points_m: np.ndarray, key: str, where: str) -> None:
    far = np.abs(points_m) > MAX_COORDINATE_M
    if far.any():
        raise InputError(f"{where}: {key!r}: coordinate {points_m[far][0]:g} m is farther than "
                         f"{MAX_COORDINATE_M:g} m from the base")


_KEYS = {"line": {"start_m", "end_m"}, "arc": {"centre_m", "axis", "start_m", "angle_rad", "through_m"},
         "polyline": {"points_m"}, "poses": {"xyzabc_mm_deg"}}
_COMMON = {"format", "format_version", "type", "rotation_abc_deg", "end_rotation_abc_deg", "orientation", "length_m"}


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
        raise InputError(f"{where}: format {short_repr(fmt)} is not a path ({FORMAT!r})")
    kind = obj.get("type")
    if not isinstance(kind, str) or kind not in _KEYS:
        raise InputError(f"{where}: 'type' must be 'line', 'arc', 'polyline' or 'poses', got {short_repr(kind)}")
    unknown = sorted(set(obj) - _COMMON - _KEYS[kind], key=str)
    if unknown:
        raise InputError(f"{where}: unknown key(s) {', '.join(map(short_repr, unknown))} for a {kind!r} path")

    def need(key: str) -> Any:
        if key not in obj:
            raise InputError(f"{where}: a {kind!r} path needs the key {key!r}")
        return obj[key]

    orientation = obj.get("orientation", "constant")
    if not isinstance(orientation, str) or orientation not in ("constant", "slerp"):
        raise InputError(f"{where}: 'orientation' must be 'constant' or 'slerp', got {short_repr(orientation)}")
    R0 = _rot(obj.get("rotation_abc_deg", [0.0, 0.0, 0.0]), "rotation_abc_deg", where)
    R1 = _rot(obj["end_rotation_abc_deg"], "end_rotation_abc_deg", where) if "end_rotation_abc_deg" in obj else None
    if orientation == "slerp" and R1 is None:
        raise InputError(f"{where}: 'orientation': 'slerp' needs 'end_rotation_abc_deg'")
    try:
        if kind == "line":
            T0, T1 = np.eye(4), np.eye(4)
            T0[:3, :3], T1[:3, :3] = R0, (R0 if R1 is None else R1)
            T0[:3, 3], T1[:3, 3] = _vec(need("start_m"), 3, "start_m", where), _vec(need("end_m"), 3, "end_m", where)
            _near(np.stack([T0[:3, 3], T1[:3, 3]]), "start_m/end_m", where)
            return Line(T0, T1, orientation=orientation)
        if kind == "arc":
            if "through_m" in obj:
                pts = _rows(obj["through_m"], 3, "through_m", where, 1.0)
                if pts.shape != (3, 3):
                    raise InputError(f"{where}: 'through_m' must be 3 points [m], got shape {pts.shape}")
                return Arc.through(*pts, rotation=R0, orientation=orientation, end_rotation=R1)
            centre, start = _vec(need("centre_m"), 3, "centre_m", where), _vec(need("start_m"), 3, "start_m", where)
            _near(np.stack([centre, start]), "centre_m/start_m", where)
            angle = _reals(need("angle_rad"), "angle_rad", where, "a finite number")
            if angle.shape != ():
                raise InputError(f"{where}: 'angle_rad' must be a finite number, got {short_repr(obj['angle_rad'])}")
            return Arc(centre, _vec(need("axis"), 3, "axis", where), start, float(angle), rotation=R0,
                       orientation=orientation, end_rotation=R1)
        if kind == "polyline":
            return Polyline(_rows(need("points_m"), 3, "points_m", where, 1.0), rotation=R0, orientation=orientation,
                            end_rotation=R1)
        rows = _rows(need("xyzabc_mm_deg"), 6, "xyzabc_mm_deg", where, 1e-3)
        return PosePolyline(from_kuka(rows))
    except InputError as exc:
        msg = str(exc)
        raise InputError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: malformed values ({' '.join(str(exc).split())})") from None
