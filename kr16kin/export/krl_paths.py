"""A KRL program as joint paths: every point in its own tool and base, never two bases in one path.

:func:`krl_joint_paths` reads a ``.src`` (with its ``.dat``; the controller's ``$config.dat`` for
``TOOL_DATA``/``BASE_DATA``/``LOAD_DATA`` and global points such as ``XHOME``) and follows its motions
in order. Each motion's point is taken in the tool and base in force at that motion (FDAT
``TOOL_NO``/``BASE_NO``, ``BAS(#TOOL/#BASE, n)``, ``$TOOL``/``$BASE`` assignments: :class:`KrlMotion`):

* tool 0 is the flange (``$NULLFRAME``), base 0 the robot's base frame (``$WORLD`` taken as
  ``$ROBROOT``); ``n > 0`` is ``TOOL_DATA[n]``/``BASE_DATA[n]``, found in the program's files, the
  ``config`` file, or the ``frames`` given; a FRAME variable by its name. A frame that is needed
  and not found is an :class:`InputError` naming the motion's line and what to give;
* an E6AXIS point is its joints; an E6POS/POS point with S and T is :func:`kr16kin.ik.kuka.ik_kuka`'s
  solution (the one the controller takes), without S/T the solution nearest the previous point;
* consecutive motions with the same tool and base form one :class:`KrlPath`; a change of either
  starts a new one: points of different bases are never merged.

Only the points the program moves to are path points; for a ``.dat`` given alone, its points in
file order (those the ``.src`` beside it moves to, when there is one), each with its FDAT
(``FP1`` for ``XP1``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..ik.kuka import ik_kuka
from ..ik.registry import solve
from ..poses import as_pose, from_kuka
from .krl_read import AXIS_KEYS, POS_KEYS, KrlData, KrlMotion, read_krl
from .krl_syntax import KrlSyntaxError, parse_int

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["KrlPath", "krl_joint_paths", "read_frames"]


@dataclass
class KrlPath:
    """One stretch of a program in one tool and one base.

    Attributes:
        tool, base: as in :class:`KrlMotion` (int number or FRAME name).
        tool_frame: the TCP in the flange frame (4x4 [m]); base_frame: the base in the robot's base frame.
        names: the points, in path order; lines: the line of each point's motion (or declaration).
        kinds: ``"PTP"``, ``"LIN"``, ``"CIRC"`` (``"CIRC aux"`` for an auxiliary point), ``"DAT"``.
        poses: ``(P, 4, 4)`` [m] TCP poses in the base; q: ``(P, 6)`` [rad] (NaN where unreachable).
        reasons: per point, None or why it has no joints.
        file: the file the motions are in.
    """

    tool: int | str | None
    base: int | str | None
    tool_frame: NDArray[np.float64]
    base_frame: NDArray[np.float64]
    file: str
    names: list[str] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    poses: list[NDArray[np.float64]] = field(default_factory=list)
    q: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 6)))
    reasons: list[str | None] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        """Every point has its joints."""
        return all(r is None for r in self.reasons)

    def describe(self) -> str:
        """One line: the frames and the points (first and last line)."""
        def frame(v: int | str | None, what: str) -> str:
            return f"{what.upper()}_DATA[{v}]" if isinstance(v, int) and v > 0 else (
                "flange" if v == 0 and what == "tool" else "$WORLD" if v == 0 else "not set" if v is None else str(v))
        return (f"{len(self.names)} points (lines {self.lines[0]}-{self.lines[-1]}) in tool {frame(self.tool, 'tool')}, "
                f"base {frame(self.base, 'base')}")


def read_frames(path: str | Path) -> dict[str, NDArray[np.float64]]:
    """The FRAMEs of a KRL file (``TOOL_DATA[n]``, ``BASE_DATA[n]``...) as 4x4 poses [m], by upper-case name
    (a ``$`` prefix dropped).

    Raises:
        InputError: the file cannot be read.
    """
    d = read_krl(path)
    return {k.upper().lstrip("$"): from_kuka(*(v[c] for c in POS_KEYS)) for k, v in d.frames.items()}


class _Frames:
    def __init__(self, sources: list[KrlData], given: dict[str, Any] | None, default_tool: Any,
                 default_base: Any) -> None:
        self.table: dict[str, NDArray[np.float64]] = {}
        self.default = {"tool": None if default_tool is None else as_pose(default_tool, "default_tool"),
                        "base": None if default_base is None else as_pose(default_base, "default_base")}
        for d in sources:
            for k, v in d.frames.items():
                self.table.setdefault(k.upper().lstrip("$"), from_kuka(*(v[c] for c in POS_KEYS)))
        for k, v in (given or {}).items():
            self.table[k.upper().lstrip("$")] = as_pose(v, k)

    def get(self, v: int | str | None, what: str, where: str) -> NDArray[np.float64]:
        if v == 0:
            return np.eye(4)
        fallback = self.default[what]
        if v is None and fallback is not None:
            return fallback
        if v is None:
            raise InputError(f"{where}: the program does not set its {what} (no FDAT_ACT, BAS(#{what.upper()}, n) or "
                             f"${what.upper()} before it)")
        key = f"{what.upper()}_DATA[{v}]" if isinstance(v, int) else v.upper().lstrip("$")
        if key not in self.table:
            raise InputError(f"{where}: needs {key}, which is not given: give the $config.dat that holds it "
                             f"(--config), or the frame itself")
        return self.table[key]


def _point(sources: list[KrlData], name: str) -> dict[str, Any] | None:
    for d in sources:
        p = d.point(name)
        if p is not None:
            return p
    return None


def _dat_motions(d: KrlData) -> list[KrlMotion]:
    """A ``.dat``'s points in file order as motions, each in the tool/base of its FDAT (``FP1`` for ``XP1``)."""
    out = []
    for name in d.points:
        tool: int | None = None
        base: int | None = None
        fd = d.lookup("F" + name[1:], "data") if name[:1].upper() == "X" else None
        if fd is not None:
            try:
                tool = parse_int(fd["TOOL_NO"]) if "TOOL_NO" in fd else None
                base = parse_int(fd["BASE_NO"]) if "BASE_NO" in fd else None
            except KrlSyntaxError as exc:
                raise InputError(f"{d.path}:{d.lines.get('F' + name[1:], 0)}: F{name[1:]}: {exc}") from None
        out.append(KrlMotion("DAT", name, None, d.lines[name], tool, base, None, None, None))
    return out


def krl_joint_paths(robot: Arm, path: str | Path, *, config: str | Path | None = None,
                    frames: dict[str, Any] | None = None, default_tool: Any = None, default_base: Any = None,
                    strict: bool = False) -> list[KrlPath]:
    """The joint paths of a KRL program (see the module docstring).

    Args:
        robot: the arm (its own tool is ignored: every point has the program's).
        path: a ``.src`` (its ``.dat`` beside it) or a ``.dat``.
        config: the controller's ``$config.dat`` (TOOL_DATA, BASE_DATA, global points).
        frames: frames given directly, by name: ``{"TOOL_DATA[1]": pose, "BASE_DATA[2]": pose}``.
        default_tool, default_base: 4x4 poses for points whose program does not set the tool or the
            base (a ``.dat`` without FDATs); without them such points are refused.
        strict: as :func:`read_krl`.

    Returns:
        The paths in program order (each one tool and one base).

    Raises:
        InputError: unreadable files; a frame a motion needs that is not given; a motion to a point
            that is declared nowhere; a program without motions or points.
    """
    p = Path(path)
    main = read_krl(p, strict=strict)
    sources = [main] + ([main.dat] if main.dat is not None else [])
    if config is not None:
        sources.append(read_krl(config, strict=strict))
    table = _Frames(sources, frames, default_tool, default_base)
    if p.suffix.lower() == ".src":
        motions = main.motions
        if not motions:
            raise InputError(f"{p}: no PTP, LIN or CIRC motion to a point")
    else:
        motions = _dat_motions(main)
        src = next((s for s in (p.with_suffix(".src"), p.with_suffix(".SRC")) if s.is_file()), None)
        if src is not None:  # only the points the program moves to: the others are placeholders
            used = {n.upper() for m in read_krl(src, strict=strict).motions for n in (m.target, m.aux) if n}
            motions = [m for m in motions if m.target.upper() in used] or motions
        if not motions:
            raise InputError(f"{p}: no E6POS, POS, E6AXIS or AXIS point")
    paths: list[KrlPath] = []
    tools: dict[Any, Arm] = {}
    for m in motions:
        where = f"{main.path}:{m.line}: {m.kind} {m.target}"
        for name, kind in ([(m.aux, "CIRC aux")] if m.aux else []) + [(m.target, m.kind)]:
            pt = _point(sources, name)
            if pt is None:
                raise InputError(f"{where}: point {name} is declared in none of "
                                 f"{', '.join(Path(d.path).name for d in sources)}")
            joint = "A1" in pt
            tool_f = np.eye(4) if joint and m.tool is None else table.get(m.tool, "tool", where)
            base_f = np.eye(4) if joint and m.base is None else table.get(m.base, "base", where)
            if not paths or (paths[-1].tool, paths[-1].base) != (m.tool, m.base):
                paths.append(KrlPath(m.tool, m.base, tool_f, base_f, main.path))
            kp = paths[-1]
            key = (m.tool, tuple(np.round(tool_f, 12).ravel()))
            if key not in tools:
                tools[key] = robot.with_tool(tool_f)
            rt = tools[key]
            prev = kp.q[-1] if len(kp.q) and np.all(np.isfinite(kp.q[-1])) else None
            q, reason = _joints(rt, pt, base_f, prev)
            kp.names.append(name)
            kp.lines.append(m.line)
            kp.kinds.append(kind)
            kp.poses.append(rt.fk(q, base_frame=base_f) if joint else from_kuka(*(pt[c] for c in POS_KEYS)))
            kp.q = np.vstack([kp.q, q[None]])
            kp.reasons.append(reason)
    return paths


def _joints(robot: Arm, pt: dict[str, Any], base: NDArray[np.float64],
            prev: NDArray[np.float64] | None) -> tuple[NDArray[np.float64], str | None]:
    nan = np.full(6, np.nan)
    if "A1" in pt:
        return np.radians([pt[k] for k in AXIS_KEYS]), None
    x = [pt[c] for c in POS_KEYS]
    if pt.get("S") is not None and pt.get("T") is not None:
        r = ik_kuka(robot, x[0], x[1], x[2], x[3], x[4], x[5], pt["S"], pt["T"], base_frame=base)
        return (r.solutions[0], None) if len(r) else (nan, r.message)
    r = solve(robot, from_kuka(*x), base_frame=base)
    if len(r) == 0:
        return nan, r.message or "out of reach"
    if prev is None:
        return nan, "no S and T, and no earlier point to choose the nearest solution from"
    best = r.nearest(prev)
    return (best.q, None) if best is not None else (nan, "no solution")
