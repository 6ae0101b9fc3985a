"""A KUKA E6POS with Status and Turn -> the one joint solution the controller takes.

A KUKA Cartesian position ``{X, Y, Z, A, B, C, S, T}`` (mm, deg: ``R = Rz(A) Ry(B) Rx(C)``) is a
TCP pose in the active ``$BASE`` plus the posture: Status ``S`` picks one of the 8 geometric
branches, Turn ``T`` the sign of every axis and so the winding of the joints that turn more
than 360 deg (A1 +-185, A4 and A6 +-350 deg on the KR 16-2). The bits, as in
:mod:`kr16kin.ik.result` (one labelling rule for every solver) and in the KR 16-2 reference:

* S bit 0: 1 when the wrist point lies behind the A1 axis (overhead area, ``back``);
  bit 1: 1 when A3 >= phi (``up``, phi = -2.99 deg on the KR 16-2); bit 2: 1 when A5 <= 0 (``flip``);
* T bit i-1: 1 when axis Ai < 0. An axis at 0 is not negative (bit 0), as KUKA defines it; an axis
  within :data:`SIGN_ZERO` (1e-9 rad, the accuracy IK solutions are returned to) of 0 is at 0
  (:func:`kuka_axes`), so that -0.0, -1e-16 and -1e-12 (rounding in an FK/IK round trip) all have bit 0.

S and T are INTs 0..255 in KRL: only bits 0-2 of S and 0-5 of T choose the solution; the other bits
(bit 4 of S, set by a KRC4 for its own reasons) are accepted and returned in ``info``.

:func:`ik_kuka` solves the pose with the robot's IK (every in-limit solution, every winding,
each labelled with its S and T) and keeps the solution whose S and T are the asked ones: for a
joint whose range is at most one turn on each side of 0, the sign fixes the winding, so there is
at most one. When there is none, the result is empty and its ``message`` says why: the pose is
out of reach, the posture S does not exist for it, a joint of that posture is outside its limits,
or T asks a sign the posture cannot have. An axis within :data:`ZERO_TOL` of 0 matches either
T bit (the sign of an axis at 0 does not survive rounding to text): the solution is returned with the
label asked, so that the returned branch's S and T are always the asked ones. At the wrist singularity (A5 = 0) the solution keeps
A4 = 0 (the closed form's representative; the controller keeps its current A4).

:func:`parse_status_turn` reads S and T as KRL writes them: integers, or binary literals
``'B010'`` (with or without the quotes).
"""

from __future__ import annotations

import dataclasses
import re
import time
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike, NDArray

import numpy as np

from ..errors import InputError
from ..poses import as_pose, from_kuka
from .registry import solve
from .result import BRANCH_TABLE, IKResult, label_branches, wrap_angle

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["SIGN_ZERO", "ZERO_TOL", "ik_kuka", "kuka_axes", "parse_status_turn"]

#: An axis within this much of 0 [rad] is at 0 for T, and 0 is not negative (T bit 0), as KUKA counts it
#: (the accuracy of IK solutions: an axis at 0 comes back from FK -> IK as +-1e-10 or so).
SIGN_ZERO = 1e-9

#: An axis within this much of 0 [rad] matches either T bit (0.0006 deg: rounding in a written E6POS
#: moves an axis at 0 by ~3e-7 rad; distinct windings differ by 2 pi).
ZERO_TOL = 1e-5

_BINARY = re.compile(r"^'?B([01]+)'?$", re.IGNORECASE | re.ASCII)
_HEX = re.compile(r"^'?H([0-9A-F]+)'?$", re.IGNORECASE | re.ASCII)
_DECIMAL = re.compile(r"^[0-9]+$", re.ASCII)


def kuka_axes(Q: ArrayLike) -> NDArray[np.float64]:
    """``Q`` with every axis within :data:`SIGN_ZERO` of 0 set to +0.0: KUKA's sign of an axis at 0."""
    A = np.array(Q, dtype=float)
    A[np.abs(A) <= SIGN_ZERO] = 0.0
    return A


def parse_status_turn(value: int | str, what: str, bits: int) -> int:
    """S or T as an int in ``[0, 2**bits)``, from an int, ``"2"``, ``"B010"``, ``"'B010'"`` or ``"'H1F'"``.

    Raises:
        InputError: not an integer or binary literal, or out of range.
    """
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{what} must be an integer or a 'B...' binary literal, got {value!r}")
    if isinstance(value, (int, np.integer)):
        v = int(value)
    elif isinstance(value, str):
        text = value.strip()
        m, h = _BINARY.match(text), _HEX.match(text)
        if m:
            v = int(m.group(1), 2)
        elif h:
            v = int(h.group(1), 16)
        elif _DECIMAL.match(text):  # ASCII digits only ('²'.isdigit() is True)
            v = int(text)
        else:
            raise InputError(f"{what} must be an integer or a 'B...' binary literal, got {value!r}")
    else:
        raise InputError(f"{what} must be an integer or a 'B...' binary literal, got {value!r}")
    if not 0 <= v < 2**bits:
        raise InputError(f"{what} = {value!r} is out of range: expected 0 .. {2**bits - 1}")
    return v


def _why_not(robot: Arm, T: np.ndarray, status: int, turn: int) -> str:
    """Why no in-limit solution has this status and turn."""
    try:
        raw = solve(robot, T, limits=False)
    except Exception:  # noqa: BLE001 - a solver without raw branches: no detail to give
        return f"no in-limit solution with S={status} (B{status:03b}) and T={turn} (B{turn:06b})"
    if len(raw) == 0 or not raw.success:
        why = raw.message or "no IK solution"
        return why if why.startswith("out of reach") else f"out of reach: {why}"
    have = sorted({b.status for b, ok in zip(raw.branches, raw.position_residuals <= 1e-6) if ok})
    rows = [i for i, b in enumerate(raw.branches) if b.status == status]
    if not rows:
        return (f"posture S={status} (B{status:03b}) does not exist for this pose (it has S = "
                f"{', '.join(map(str, have))})")
    lo, hi = robot.lower, robot.upper
    reasons = []
    for i in rows:
        q = wrap_angle(raw.solutions[i])
        for j in range(robot.dof):
            k = np.arange(-3, 4)
            cand = q[j] + 2 * np.pi * k
            cand = cand[(cand >= lo[j] - 1e-12) & (cand <= hi[j] + 1e-12)]
            deg = np.degrees
            if len(cand) == 0:
                reasons.append(f"A{j + 1} = {deg(q[j]):.2f} deg is outside its limits "
                               f"[{deg(lo[j]):.0f}, {deg(hi[j]):.0f}] for posture S={status}")
                break
            neg = bool(turn >> j & 1)
            if not np.any((cand < 0) == neg):
                reasons.append(f"T={turn} (B{turn:06b}) asks A{j + 1} {'< 0' if neg else '>= 0'}, but posture "
                               f"S={status} has A{j + 1} = {', '.join(f'{deg(x):.2f}' for x in cand)} deg "
                               f"within its limits")
                break
    return "; ".join(reasons) or f"no in-limit solution with S={status} and T={turn}"


def ik_kuka(robot: Arm, x: float, y: float, z: float, a: float, b: float, c: float, s: int | str,
            t: int | str, *, base_frame: Any = None) -> IKResult:
    """The joint solution a KUKA controller takes for an E6POS (see the module docstring).

    Args:
        robot: the arm (its ``tool`` is the TCP, KUKA's ``$TOOL``).
        x, y, z: [mm]; a, b, c: [deg], the TCP pose in ``base_frame``.
        s, t: Status and Turn, INTs 0..255 (ints, or ``'B...'``/``'H...'`` literals); bits 0-2 of S
            and 0-5 of T choose the solution, the others are returned in ``info``.
        base_frame: KUKA's ``$BASE`` as a 4x4 pose in the robot's base frame (default: identity).

    Returns:
        An :class:`IKResult` with one solution whose branch carries exactly the asked posture and
        turn (``solver == "kuka"``; ``info["status"]``, ``info["turn"]``: those bits; ``info["s"]``,
        ``info["t"]``: as given), or none and a ``message`` saying why.

    Raises:
        InputError: non-finite coordinates, a malformed S/T or base frame.
    """
    t0 = time.perf_counter()
    s_full = parse_status_turn(s, "S", 8)
    t_full = parse_status_turn(t, "T", 8)
    status, turn = s_full & 7, t_full & (2**robot.dof - 1)
    T = from_kuka(x, y, z, a, b, c)
    if base_frame is not None:
        T = as_pose(base_frame, "base_frame") @ T
    res = solve(robot, T)
    Q = kuka_axes(res.solutions)  # KUKA's sign of an axis at 0
    labels = label_branches(robot, Q) if len(Q) else []
    keep = [i for i, br in enumerate(labels) if br.status == status and br.turn == turn]
    if not keep:  # an axis at 0 (within ZERO_TOL) has either sign: its T bit is not told apart by rounding
        zero = np.abs(Q) <= ZERO_TOL
        keep = [i for i, br in enumerate(labels) if br.status == status
                and all(zero[i, j] for j in range(robot.dof) if (br.turn ^ turn) >> j & 1)]
    info = {"status": status, "turn": turn, "s": s_full, "t": t_full, "extra_s_bits": s_full & ~7,
            "extra_t_bits": t_full & ~(2**robot.dof - 1), "candidates": len(keep)}
    if keep:
        one = res.select(keep[:1])
        return dataclasses.replace(one, solutions=Q[keep[:1]], branches=(BRANCH_TABLE[64 * status + turn],),
                                   solver="kuka", time_s=time.perf_counter() - t0, info=info)
    why = _why_not(robot, T, status, turn)
    return dataclasses.replace(res.select(np.zeros(0, int)), success=False, message=why, solver="kuka",
                               time_s=time.perf_counter() - t0, info=info)
