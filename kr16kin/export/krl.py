"""KUKA Robot Language (KRL) programs from a tracked path: ``.src`` + ``.dat`` out, positions back in.

A program is a module of two files of the same name (KSS 8 conventions, as the controller's
editor writes them: ``&ACCESS RVP`` / ``&REL`` header lines, ``DEF name( )`` ... ``END``,
``DEFDAT name`` ... ``ENDDAT``). This writer uses **plain KRL with system variables** (expert
programming, no inline-form folds), so the program does not depend on the fold syntax of one
KSS release; only the ``INI`` fold with ``BAS (#INITMOV,0 )`` follows the controller's template,
so that the motion defaults are initialised as in any KUKA program. Then:

* ``$TOOL`` and ``$BASE`` are set from FRAMEs declared in the ``.dat`` (``FTOOL``: the TCP in the
  flange frame, ``robot.tool``; ``FBASE``: the workpiece base in the robot's base, KUKA's
  ``$ROBROOT`` taken as ``$WORLD``), ``$IPO_MODE = #BASE``;
* PTP speed and acceleration ``$VEL_AXIS[i]``, ``$ACC_AXIS[i]`` [%], CP speed ``$VEL.CP`` [m/s],
  CP acceleration ``$ACC.CP`` [m/s^2] (default 2.3, the stock ``DEF_ACC_CP`` that INITMOV sets),
  orientation ``$ORI_TYPE = #VAR`` (the TCP orientation goes to each point's own),
  ``$CIRC_TYPE = #BASE``, approximation distance ``$APO.CDIS`` [mm];
* ``PTP XP1`` to the first accuracy point as an **E6AXIS** (the branch's joint values: exact, no
  posture ambiguity); then ``LIN XPk C_DIS`` through the others (``motion="lin"``), or
  ``CIRC XPk, XPk+1 C_DIS`` through pairs of them (``motion="circ"``: the points of an arc; with an
  odd number of segments the last CIRC's auxiliary point ``XAUX`` is the arc's midpoint between the
  last two points, on the circle through the last three). The last motion stops exactly (no ``C_DIS``).

Every Cartesian point is an **E6POS** ``{X, Y, Z [mm], A, B, C [deg], S, T, E1..E6}``: the TCP pose
in the base (A, B, C intrinsic Z-Y'-X'', :func:`kr16kin.poses.to_kuka`) and the branch's Status and
Turn of that point (:func:`kr16kin.ik.result.label_branches`, integers as the controller writes
them; an axis within 1e-12 rad of 0 counts as 0). Numbers are KRL ``REAL``s, 32-bit floats: each is
written as the shortest decimal that reads back to the same float32 (at most 9 significant digits, as
in controller-written files; below 1e-6 as 0.0), so the text carries the controller's own precision
(1.2e-4 mm at 1.5 m, 1.5e-5 deg at 180 deg).
:func:`read_positions` parses ``E6POS``/``POS`` and ``E6AXIS``/``AXIS`` declarations back
(``S``/``T`` as integers or ``'B...'`` literals, CRLF, BOM, comments, ``DECL GLOBAL``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..ik.kuka import parse_status_turn
from ..ik.result import label_branches
from ..poses import as_pose, from_kuka, to_kuka
from ..robot import check_q

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["KrlProgram", "Motion", "build_program", "e6pos", "read_positions", "real", "write_program"]

Motion = Literal["lin", "circ", "ptp"]
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,23}$")  # a KRL identifier: at most 24 characters
_POS_KEYS = ("X", "Y", "Z", "A", "B", "C")
_AXIS_KEYS = ("A1", "A2", "A3", "A4", "A5", "A6")
_EXT = ",".join(f"E{i} 0.0" for i in range(1, 7))


#: Values smaller than this (1 nm in mm, 2e-8 rad in deg) are written as 0.0 (not as 0.00000000000000092).
_TINY = 1e-6


def real(v: float) -> str:
    """A KRL REAL as the controller holds it: the shortest decimal of ``float32(v)``; ``|v| < 1e-6`` -> ``0.0``."""
    x = float(v)
    return np.format_float_positional(np.float32(x if abs(x) >= _TINY else 0.0), unique=True, trim="0")


def e6pos(robot: Robot, q: ArrayLike, base_frame: Any = None) -> list[dict[str, Any]]:
    """``{X, Y, Z, A, B, C, S, T}`` (mm, deg, ints) of the TCP at configurations ``q`` ``(N, 6)`` in ``base_frame``."""
    Q = np.atleast_2d(check_q(q, robot.dof))
    T = np.atleast_3d(robot.fk(Q, base_frame=base_frame)).reshape(-1, 4, 4)
    out = []
    axes_at_zero = np.where(np.abs(Q) < 1e-12, 0.0, Q)  # -1e-17 is an axis at 0: T bit 0, as the controller has it
    for Tk, b in zip(T, label_branches(robot, axes_at_zero)):
        d: dict[str, Any] = dict(zip(_POS_KEYS, to_kuka(Tk).tolist()))
        for k in ("A", "C"):  # A and C in (-180, 180]: -180 as written (float32) is 180
            if real(d[k]) == "-180.0":
                d[k] = 180.0
        d["S"], d["T"] = b.status, b.turn
        out.append(d)
    return out


@dataclass(frozen=True)
class KrlProgram:
    """A KRL module: ``name``, the texts ``src`` and ``dat``, and its ``points`` (name -> values as written:
    ``{X .. C, S, T}`` for E6POS, ``{A1 .. A6}`` for the E6AXIS start)."""

    name: str
    src: str
    dat: str
    points: dict[str, dict[str, Any]] = field(default_factory=dict)

    def write(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``<dir>/<name>.src`` and ``.dat`` (``path``: the ``.src`` file or a directory).

        Raises:
            InputError: the ``.src`` file's stem is not the module name (the controller requires it).
        """
        p = Path(path)
        src = p / f"{self.name}.src" if p.is_dir() else p.with_suffix(".src")
        if src.stem != self.name:
            raise InputError(f"the file {src.name} must be named after its module {self.name!r}")
        src.parent.mkdir(parents=True, exist_ok=True)
        dat = src.with_suffix(".dat")
        src.write_text(self.src, newline="\r\n")  # KUKA controllers write CRLF
        dat.write_text(self.dat, newline="\r\n")
        return src, dat


def _frame(v: ArrayLike) -> str:
    return "{" + ",".join(f"{k} {real(x)}" for k, x in zip(_POS_KEYS, np.asarray(v, dtype=float))) + "}"


def _arc_midpoint(p0: NDArray, p1: NDArray, p2: NDArray) -> NDArray:
    """The point of the circle through p0, p1, p2 halfway (in angle) between p1 and p2 [any length unit]."""
    a, b = p1 - p0, p2 - p0
    n = np.cross(a, b)
    nn = n @ n
    if nn < 1e-18 * (a @ a) * (b @ b):
        return 0.5 * (p1 + p2)  # collinear: the straight segment's midpoint
    centre = p0 + (np.cross(n, a) * (b @ b) + np.cross(b, n) * (a @ a)) / (2 * nn)
    r1, r2 = p1 - centre, p2 - centre
    axis = n / np.sqrt(nn)
    half = 0.5 * np.arctan2(axis @ np.cross(r1, r2), r1 @ r2)
    return centre + np.cos(half) * r1 + np.sin(half) * np.cross(axis, r1) + (1 - np.cos(half)) * axis * (axis @ r1)


def build_program(robot: Robot, q: ArrayLike, *, motion: Motion = "lin", name: str = "kr16kin_path",
                  base_frame: Any = None, vel_cp: float = 0.25, acc_cp: float = 2.3, c_dis: float = 5.0,
                  ptp_percent: int = 100, comments: tuple[str, ...] = ()) -> KrlProgram:
    """The KRL module following the joint values ``q`` ``(P, 6)`` of one branch at the accuracy points.

    Args:
        robot: the arm; its ``tool`` is written as ``$TOOL``.
        q: ``(P >= 2, 6)`` [rad], finite (a complete branch).
        motion: ``"lin"`` or ``"circ"`` (see the module docstring), or ``"ptp"``: every point an E6AXIS
            reached by ``PTP`` with an exact stop (the waypoints of a planned joint path, :mod:`kr16kin.plan`).
        name: the module name (a KRL identifier, at most 24 characters).
        base_frame: ``$BASE``, a 4x4 pose in the robot's base frame (default: identity).
        vel_cp: ``$VEL.CP`` [m/s]; acc_cp: ``$ACC.CP`` [m/s^2]; c_dis: ``$APO.CDIS`` [mm] (0: exact stops).
        ptp_percent: ``$VEL_AXIS``/``$ACC_AXIS`` of the PTP to the start [%, integer 1 .. 100].
        comments: lines written as KRL comments at the top of the ``.src``.

    Raises:
        InputError: a bad name, fewer than 2 points, NaN rows, non-positive speeds, an unknown motion.
    """
    Q = check_q(q, robot.dof)
    if Q.ndim != 2 or len(Q) < 2:
        raise InputError(f"q must have shape (P >= 2, {robot.dof}), got {Q.shape}")
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError(f"program name must be a KRL identifier (a letter, then letters, digits or _, "
                         f"at most 24 characters), got {name!r}")
    if motion not in ("lin", "circ", "ptp"):
        raise InputError(f"motion must be 'lin', 'circ' or 'ptp', got {motion!r}")
    for v, what in ((vel_cp, "vel_cp"), (acc_cp, "acc_cp")):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{what} must be a positive number, got {v!r}")
    if not (np.isfinite(c_dis) and c_dis >= 0) or not (1 <= round(ptp_percent) <= 100):
        raise InputError(f"c_dis must be >= 0 mm and ptp_percent in 1 .. 100, got {c_dis!r}, {ptp_percent!r}")
    B = np.eye(4) if base_frame is None else as_pose(base_frame, "base_frame")
    poses = e6pos(robot, Q, B)
    points: dict[str, dict[str, Any]] = {"XP1": dict(zip(_AXIS_KEYS, np.degrees(Q[0]).tolist()))}
    decl = ["DECL E6AXIS XP1={" + ",".join(f"{k} {real(v)}" for k, v in points["XP1"].items()) + f",{_EXT}}}"]
    for k, p in enumerate(poses[1:], start=2):
        points[f"XP{k}"] = p if motion != "ptp" else dict(zip(_AXIS_KEYS, np.degrees(Q[k - 1]).tolist()))
    moves: list[str] = []
    n = len(Q)
    apo = " C_DIS" if c_dis > 0 else ""
    if motion == "ptp":  # joint waypoints (a planned path): exact stops, a blend would leave the checked segments
        moves = [f"PTP XP{k}" for k in range(2, n + 1)]
    elif motion == "lin":
        moves = [f"LIN XP{k}{apo if k < n else ''}" for k in range(2, n + 1)]
    else:
        k = 1
        while k + 2 <= n:
            moves.append(f"CIRC XP{k + 1}, XP{k + 2}{apo if k + 2 < n else ''}")
            k += 2
        if k < n:  # one segment left: an auxiliary point on the same circle
            xyz = np.array([[poses[i][c] for c in "XYZ"] for i in (n - 3, n - 2, n - 1)]) if n >= 3 else None
            if xyz is None:
                raise InputError("CIRC needs at least 3 points")
            aux = dict(poses[n - 1])
            aux.update(zip("XYZ", _arc_midpoint(*xyz).tolist()))
            points["XAUX"] = aux
            moves.append(f"CIRC XAUX, XP{n}")
    for key, p in points.items():
        if "A1" in p and key != "XP1":
            decl.append(f"DECL E6AXIS {key}={{" + ",".join(f"{c} {real(p[c])}" for c in _AXIS_KEYS) + f",{_EXT}}}")
        elif key != "XP1":
            decl.append(f"DECL E6POS {key}={{" + ",".join(f"{c} {real(p[c])}" for c in _POS_KEYS)
                        + f",S {p['S']},T {p['T']},{_EXT}}}")
    tool, base = to_kuka(robot.tool), to_kuka(B)
    pct = str(int(round(ptp_percent)))  # $VEL_AXIS / $ACC_AXIS are INTs
    head = ["&ACCESS RVP", "&REL 1", f"&COMMENT kr16kin: {len(Q)} accuracy points, {motion.upper()}"]
    src = head + [f"DEF {name}( )"] + [f";{c}" for c in comments] + [
        ";FOLD INI", "  ;FOLD BASISTECH INI", "    BAS (#INITMOV,0 )", "  ;ENDFOLD (BASISTECH INI)", ";ENDFOLD (INI)",
        "",
        "; tool (TCP in the flange frame) and base (workpiece frame in the robot's base), mm / deg",
        "$TOOL = FTOOL", "$BASE = FBASE", "$IPO_MODE = #BASE",
        *(f"$VEL_AXIS[{i}] = {pct}" for i in range(1, 7)), *(f"$ACC_AXIS[{i}] = {pct}" for i in range(1, 7)),
        f"$VEL.CP = {real(vel_cp)}", f"$ACC.CP = {real(acc_cp)}", "$ORI_TYPE = #VAR", "$CIRC_TYPE = #BASE",
        f"$APO.CDIS = {real(c_dis)}", "",
        "PTP XP1", *moves, "", "END", ""]
    dat = head[:2] + [f"DEFDAT {name}", ";FOLD EXTERNAL DECLARATIONS", "  EXT BAS (BAS_COMMAND :IN,REAL :IN )",
                      ";ENDFOLD (EXTERNAL DECLARATIONS)",
                      f"DECL FRAME FTOOL={_frame(tool)}", f"DECL FRAME FBASE={_frame(base)}", *decl, "ENDDAT", ""]
    return KrlProgram(name, "\n".join(src), "\n".join(dat), points)


def write_program(robot: Robot, q: ArrayLike, path: str | Path, **options: Any) -> KrlProgram:
    """:func:`build_program` named after ``path`` (``prog.src`` -> module ``prog``), written next to it."""
    p = Path(path)
    prog = build_program(robot, q, name=p.stem, **options)
    prog.write(p)
    return prog


_DECL = re.compile(r"^\s*DECL\s+(?:GLOBAL\s+)?(E6POS|POS|E6AXIS|AXIS|FRAME)\s+([A-Za-z_$][\w$]*)\s*=\s*\{(.*)\}\s*$",
                   re.IGNORECASE)


def read_positions(path: str | Path, *, frames: bool = False) -> dict[str, dict[str, Any]]:
    """Parse the ``E6POS``/``POS`` and ``E6AXIS``/``AXIS`` declarations of a KRL file (``.dat`` or ``.src``).

    Returns:
        Point name -> ``{X, Y, Z, A, B, C, S, T}`` (floats [mm, deg]; S, T ints, None when absent)
        for E6POS/POS, ``{A1, ..., A6}`` [deg] for E6AXIS/AXIS (and ``{X .. C}`` for FRAMEs with
        ``frames=True``). External axes E1..E6 are not returned.

    Raises:
        InputError: the file cannot be read, a declaration lacks a coordinate or holds a value that
            is not a number, or a name is declared twice (the line number is given).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise InputError(f"{p}: cannot read file ({exc.strerror or exc})") from None
    out: dict[str, dict[str, Any]] = {}
    for no, line in enumerate(text.splitlines(), start=1):
        line = line.split(";", 1)[0]
        m = _DECL.match(line)
        if not m:
            continue
        kind, name, body = m.group(1).upper(), m.group(2), m.group(3)
        if kind == "FRAME" and not frames:
            continue
        fields: dict[str, str] = {}
        for item in body.split(","):
            parts = item.split(None, 1)
            if len(parts) == 2:
                fields[parts[0].upper()] = parts[1].strip()
        keys = _AXIS_KEYS if kind in ("E6AXIS", "AXIS") else _POS_KEYS
        missing = [k for k in keys if k not in fields]
        if missing:
            raise InputError(f"{p}:{no}: {kind} {name} lacks {', '.join(missing)}")
        d: dict[str, Any] = {}
        for k in keys:
            try:
                d[k] = float(fields[k])
            except ValueError:
                raise InputError(f"{p}:{no}: {name}.{k} = {fields[k]!r} is not a number") from None
        if kind in ("E6POS", "POS"):
            for k, bits in (("S", 3), ("T", 6)):
                d[k] = parse_status_turn(fields[k], f"{p}:{no}: {name}.{k}", bits) if k in fields else None
        if name.upper() in {n.upper() for n in out}:
            raise InputError(f"{p}:{no}: {name} is declared twice (KRL names are case-insensitive)")
        out[name] = d
    return out


def pose_of(point: dict[str, Any]) -> NDArray[np.float64]:
    """The 4x4 pose [m] of a parsed E6POS/FRAME (``read_positions`` entry)."""
    return from_kuka(*(point[k] for k in _POS_KEYS))
