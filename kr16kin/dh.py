"""Arms from parameter tables: Denavit-Hartenberg (standard or modified) and OPW, written as URDF.

The paper models its KR 16-2 by Denavit-Hartenberg parameters (its Eq. 3 is the standard DH
link transform); users of other arms often have only such a table from a data sheet. The
functions here turn a table into URDF text that :class:`kr16kin.Robot` (and any URDF reader:
Pinocchio, yourdfpy) loads like a vendor file; ``Robot.from_dh`` and ``Robot.from_opw`` are the
thin front doors.

Conventions (SI units, radians; six values per parameter, joint ``i`` = index ``i - 1``):

* ``"standard"`` DH (Denavit and Hartenberg 1955; Spong, Craig's "distal" form):
  ``T_i(q_i) = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; joint ``i`` turns about the z
  axis of DH frame ``i - 1``.
* ``"modified"`` DH (Craig 1986, "proximal"): ``T_i(q_i) = Rx(alpha_i) Tx(a_i) Rz(theta_i + q_i)
  Tz(d_i)``, where ``alpha_i, a_i`` are Craig's ``alpha_{i-1}, a_{i-1}`` (listed on joint ``i``'s
  row, as Craig's tables do); joint ``i`` turns about the z axis of DH frame ``i``.

In both, ``FK(q) = T_1(q_1) ... T_6(q_6)``: the base link ``base_link`` is DH frame 0, the tip
link ``tool0`` is DH frame 6; a tool composes after it. ``theta`` is the joint-zero offset (the
DH angle at ``q = 0``).

Each link carries simple shapes for the viewer (a cylinder along its joint axis, a rod to the
next joint) and a nominal 1 kg inertia (the tables carry no masses: dynamics of such an arm
are placeholders).

OPW (Brandstötter, Angerer, Hofbaur 2014, ortho-parallel base and spherical wrist), the chain::

    Rz(t1) . Tr(a1, b, c1) . Ry(t2) . Tr(0, 0, c2) . Ry(t3) . Tr(a2, 0, c3) . Rz(t4) . Ry(t5) . Rz(t6) . Tr(0, 0, c4)

with ``t = signs * q - offsets``: each joint's origin carries its ``-offset`` rotation and its
axis the sign correction (the same chain the ``opw_kinematics`` parameter sets describe).
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from pathlib import Path
from typing import Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError

__all__ = ["Convention", "dh_urdf", "dh_forward", "dh_link", "opw_urdf", "opw_forward", "write_urdf"]

Convention = Literal["standard", "modified"]


def _six(name: str, v: ArrayLike | None, default: float | None = None) -> NDArray[np.float64]:
    """``v`` as six finite floats (``default`` everywhere when ``v`` is None)."""
    if v is None:
        if default is None:
            raise InputError(f"{name} is required (six values)")
        return np.full(6, float(default))
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be six numbers, got {v!r}") from None
    if a.shape != (6,):
        raise InputError(f"{name} must have six values (one per joint), got shape {a.shape}: {v!r}")
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}[{i}] = {a[i]}: parameters must be finite")
    return a


def _seven(*v: float) -> tuple[float, ...]:
    """The seven OPW lengths as finite floats."""
    names = ("a1", "a2", "b", "c1", "c2", "c3", "c4")
    out = []
    for n, x in zip(names, v):
        try:
            f = float(x)
        except (TypeError, ValueError):
            raise InputError(f"OPW parameter {n} must be a number [m], got {x!r}") from None
        if not math.isfinite(f):
            raise InputError(f"OPW parameter {n} = {f}: must be finite")
        out.append(f)
    return tuple(out)


def _limits(lower: ArrayLike | None, upper: ArrayLike | None) -> tuple[NDArray, NDArray]:
    lo, hi = _six("lower", lower, -math.pi), _six("upper", upper, math.pi)
    bad = lo > hi
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"joint {i + 1}: lower limit {float(lo[i])!r} rad is above upper limit {float(hi[i])!r} rad")
    return lo, hi


def _rx(t: float) -> NDArray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _rz(t: float) -> NDArray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1]])


def _tr(x: float, y: float, z: float) -> NDArray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def dh_link(a: float, alpha: float, d: float, theta: float, convention: Convention = "standard") -> NDArray:
    """The 4x4 DH link transform ``T_i`` at joint angle ``theta`` (the DH angle, offset included)."""
    if convention == "standard":
        return _rz(theta) @ _tr(0, 0, d) @ _tr(a, 0, 0) @ _rx(alpha)
    return _rx(alpha) @ _tr(a, 0, 0) @ _rz(theta) @ _tr(0, 0, d)


def dh_forward(a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike, q: ArrayLike,
               convention: Convention = "standard") -> NDArray[np.float64]:
    """``T_1(q_1) ... T_6(q_6)`` by the table, ``(4, 4)`` or ``(N, 4, 4)`` for ``q`` ``(6,)`` or ``(N, 6)``:
    the reference the generated URDF is checked against."""
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty((len(Q), 4, 4))
    for n, x in enumerate(Q):
        T = np.eye(4)
        for i in range(6):
            T = T @ dh_link(float(np.ravel(a)[i]), float(np.ravel(alpha)[i]), float(np.ravel(d)[i]),
                            float(np.ravel(theta)[i]) + x[i], convention)
        out[n] = T
    return out if np.ndim(q) == 2 else out[0]


def _fmt(v: Sequence[float]) -> str:
    return " ".join(repr(float(x) + 0.0) for x in v)


def _rpy(R: NDArray) -> NDArray:
    """URDF ``rpy`` of a rotation (``R = Rz(yaw) Ry(pitch) Rx(roll)``), accurate at and near
    gimbal lock (pitch = +-pi/2, where scipy's ``as_euler`` loses ~1e-8): yaw from the first
    column, then roll and pitch from ``Rz(-yaw) R = Ry(pitch) Rx(roll)`` through entries of unit
    weight, so the reconstruction error stays at rounding level."""
    yaw = math.atan2(R[1, 0], R[0, 0]) if abs(R[1, 0]) + abs(R[0, 0]) > 0.0 else 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    Rp = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R
    roll = math.atan2(-Rp[1, 2], Rp[1, 1])
    pitch = math.atan2(-Rp[2, 0], Rp[0, 0])
    return np.array([roll, pitch, yaw])


def _origin(T: NDArray) -> str:
    """``<origin>`` of a 4x4 transform (URDF rpy: ``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    rpy = _rpy(T[:3, :3])
    rpy[np.abs(rpy) < 1e-15] = 0.0
    xyz = T[:3, 3].copy()
    xyz[np.abs(xyz) < 1e-15] = 0.0
    return f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/>'


def _link(name: str, shapes: list[tuple[NDArray, float, float]], rgba: str) -> str:
    """A link with a nominal 1 kg inertia and cylinders ``(pose, radius, length)`` (z along the cylinder)."""
    out = [f'  <link name="{name}">',
           '    <inertial><mass value="1.0"/><origin xyz="0 0 0" rpy="0 0 0"/>'
           '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>']
    for pose, r, length in shapes:
        if length < 1e-6:
            continue
        geo = f'<geometry><cylinder radius="{r!r}" length="{length!r}"/></geometry>'
        out.append(f'    <visual>{_origin(pose)}{geo}<material name="{name}_m"><color rgba="{rgba}"/></material></visual>')
        out.append(f'    <collision>{_origin(pose)}{geo}</collision>')
    out.append("  </link>")
    return "\n".join(out) + "\n"


def _rod(p: NDArray, r: float) -> tuple[NDArray, float, float]:
    """A cylinder from the origin to ``p`` (in the link frame)."""
    L = float(np.linalg.norm(p))
    if L < 1e-9:
        return np.eye(4), r, 0.0
    z = p / L
    x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.99 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = 0.5 * p
    return T, r, L


def _chain_urdf(name: str, placements: list[NDArray], axes: list[NDArray], tip: NDArray,
                lower: NDArray, upper: NDArray, size: float) -> str:
    """URDF text: ``base_link``, ``link_1..6`` (joint ``i`` at ``placements[i]`` from its parent,
    turning about ``axes[i]``), fixed ``tool0`` at ``tip`` from ``link_6``."""
    r = max(0.01, 0.04 * size)
    colours = ("0.9 0.5 0.1 1", "0.3 0.3 0.3 1")
    text = f'<?xml version="1.0"?>\n<robot name="{name}">\n'
    text += _link("base_link", [_rod(placements[0][:3, 3], r)], colours[1])
    nxt = placements[1:] + [tip]
    for i in range(6):
        ax = axes[i]
        along = _rod(0.8 * size * ax, 1.3 * r)
        along[0][:3, 3] -= 0.4 * size * ax  # centred on the joint
        text += _link(f"link_{i + 1}", [along, _rod(nxt[i][:3, 3], r)], colours[i % 2])
    parent = "base_link"
    for i in range(6):
        text += (f'  <joint name="joint_{i + 1}" type="revolute">\n    <parent link="{parent}"/>\n'
                 f'    <child link="link_{i + 1}"/>\n    {_origin(placements[i])}\n'
                 f'    <axis xyz="{_fmt(axes[i])}"/>\n'
                 f'    <limit lower="{float(lower[i])!r}" upper="{float(upper[i])!r}" effort="100" velocity="3"/>\n'
                 "  </joint>\n")
        parent = f"link_{i + 1}"
    text += '  <link name="tool0"/>\n'
    text += (f'  <joint name="joint_6-tool0" type="fixed">\n    <parent link="link_6"/>\n    <child link="tool0"/>\n'
             f"    {_origin(tip)}\n  </joint>\n")
    return text + "</robot>\n"


def dh_urdf(a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike | None = None, *,
            convention: Convention = "standard", lower: ArrayLike | None = None, upper: ArrayLike | None = None,
            name: str = "dh_arm") -> str:
    """URDF text of the arm of a DH table (see the module docstring for both conventions).

    Args:
        a, alpha, d, theta: six values each [m, rad, m, rad]; ``theta`` (joint-zero offsets)
            defaults to zeros.
        convention: ``"standard"`` or ``"modified"``.
        lower, upper: joint limits [rad] in the table's joint direction; default +-pi.
        name: the robot's name.

    Raises:
        InputError: a parameter is not six finite numbers, a limit pair is inverted, or the
            convention is unknown.
    """
    a, alpha, d = _six("a", a), _six("alpha", alpha), _six("d", d)
    theta = _six("theta", theta, 0.0)
    lo, hi = _limits(lower, upper)
    if convention not in ("standard", "modified"):
        raise InputError(f"convention must be 'standard' or 'modified', got {convention!r}")
    z = np.array([0.0, 0.0, 1.0])
    if convention == "standard":
        # joint i at (fixed part of link i - 1) . Rz(theta_i); tool0 = fixed part of link 6
        fixed = [_tr(0, 0, d[i]) @ _tr(a[i], 0, 0) @ _rx(alpha[i]) for i in range(6)]
        placements = [(_rz(theta[0]))] + [fixed[i - 1] @ _rz(theta[i]) for i in range(1, 6)]
        tip = fixed[5]
    else:
        placements = [_rx(alpha[i]) @ _tr(a[i], 0, 0) @ _rz(theta[i]) @ _tr(0, 0, d[i]) for i in range(6)]
        tip = np.eye(4)
    size = max(0.05, float(np.max(np.abs(np.concatenate([a, d])))))
    return _chain_urdf(name, placements, [z] * 6, tip, lo, hi, 0.25 * size)


def opw_forward(a1: float, a2: float, b: float, c1: float, c2: float, c3: float, c4: float, q: ArrayLike,
                offsets: ArrayLike | None = None, signs: ArrayLike | None = None) -> NDArray[np.float64]:
    """The OPW chain of the module docstring at joint values ``q`` (``(6,)`` or ``(N, 6)``), as 4x4 poses."""
    o, s = _six("offsets", offsets, 0.0), _six("signs", signs, 1.0)
    Q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty((len(Q), 4, 4))
    for n, x in enumerate(Q):
        t = s * x - o
        out[n] = (_rz(t[0]) @ _tr(a1, b, c1) @ _ry(t[1]) @ _tr(0, 0, c2) @ _ry(t[2]) @ _tr(a2, 0, c3)
                  @ _rz(t[3]) @ _ry(t[4]) @ _rz(t[5]) @ _tr(0, 0, c4))
    return out if np.ndim(q) == 2 else out[0]


def _ry(t: float) -> NDArray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s, 0], [0, 1.0, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])


def opw_urdf(a1: float, a2: float, b: float, c1: float, c2: float, c3: float, c4: float, *,
             offsets: ArrayLike | None = None, signs: ArrayLike | None = None, lower: ArrayLike | None = None,
             upper: ArrayLike | None = None, name: str = "opw_arm") -> str:
    """URDF text of the OPW arm of the seven parameters [m] (module docstring), ``base_link`` to ``tool0``.

    Args:
        a1, a2, b, c1, c2, c3, c4: the OPW lengths [m].
        offsets: joint-zero offsets [rad] (``t = signs * q - offsets``), default zeros.
        signs: +-1 per joint, the URDF joint direction against the OPW one, default all +1.
        lower, upper: joint limits [rad] in the URDF's joint direction; default +-pi.
        name: the robot's name.

    Raises:
        InputError: a parameter is not finite, ``signs`` not +-1, or a limit pair inverted.
    """
    prm = _seven(a1, a2, b, c1, c2, c3, c4)
    o, s = _six("offsets", offsets, 0.0), _six("signs", signs, 1.0)
    if not np.all(np.abs(s) == 1.0):
        raise InputError(f"signs must be +1 or -1 per joint, got {s.tolist()}")
    lo, hi = _limits(lower, upper)
    a1, a2, b, c1, c2, c3, c4 = prm
    Y, Z = np.array([0.0, 1, 0]), np.array([0.0, 0, 1])
    steps = [((0, 0, 0), Z), ((a1, b, c1), Y), ((0, 0, c2), Y), ((a2, 0, c3), Z), ((0, 0, 0), Y), ((0, 0, 0), Z)]
    placements, axes = [], []
    for i, (xyz, ax) in enumerate(steps):
        R = _ry(-o[i]) if ax is Y else _rz(-o[i])
        placements.append(_tr(*xyz) @ R)
        axes.append(s[i] * ax)
    size = max(0.05, abs(c2), abs(c3), abs(a1))
    return _chain_urdf(name, placements, axes, _tr(0, 0, c4), lo, hi, 0.25 * size)


def write_urdf(text: str, name: str, path: str | Path | None = None) -> Path:
    """Write URDF ``text`` to ``path``, or (``None``) to a file named by its content's hash in the
    temporary directory (``<tmp>/kr16kin_urdf/<name>-<hash>.urdf``, reused when it exists)."""
    if path is None:
        folder = Path(tempfile.gettempdir()) / "kr16kin_urdf"
        folder.mkdir(parents=True, exist_ok=True)
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "arm"
        path = folder / f"{safe}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
        if path.exists() and path.read_text() == text:
            return path
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(text)
    tmp.replace(path)
    return path
