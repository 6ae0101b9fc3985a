"""Geometric parameters of a 6R chain: perturb joint origins, evaluate FK and its Jacobian.

Used by :mod:`kr16kin.accuracy.calibration` (to identify the parameters) and :mod:`kr16kin.accuracy.simulate`
(to build a "real" arm with known errors). Everything ends up in URDF ``<origin>`` elements,
so a perturbed or calibrated arm is an ordinary :class:`kr16kin.Robot` that can be written
out as a URDF.

Parameters (all small, zero at the nominal geometry), per movable chain joint ``J`` and for
the fixed joint that carries the tip link:

* ``J.x``, ``J.y``, ``J.z`` [m]: added to the origin ``xyz`` (parent-link axes).
* ``J.zero`` [rad]: a rotation of the origin frame about the joint axis,
  ``R_origin <- R_origin @ Rot(axis, zero)``. This *is* the joint zero offset:
  ``Rot(axis, zero) @ Rot(axis, q) = Rot(axis, q + zero)``, so the perturbed arm at the
  controller reading ``q`` is the nominal arm at ``q + zero``. It is folded into the URDF
  origin ``rpy``; the joint limits keep meaning *controller readings*, which is what a
  controller enforces.
* ``J.tilt_u``, ``J.tilt_v`` [rad]: rotations of the origin frame about two axes
  perpendicular to the joint axis (axis misalignment), named ``rx``/``ry``/``rz`` when the
  perpendicular is a coordinate axis of the joint frame.
* tip joint: ``T.x``, ``T.y``, ``T.z``, ``T.rx``, ``T.ry``, ``T.rz``.

Rotations combine as one rotation vector ``omega = sum_k value_k b_k`` in the origin frame:
``R' = R_origin @ exp(omega)``. The FK here is vectorised over configurations and agrees with
the :class:`Robot` built from :func:`perturbed_urdf` (tested to 1e-12).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..joints import check_q
from ..poses import axis_angle_matrices
from ..chain.model import Arm

__all__ = ["Parameter", "ParametricChain", "perturbed_urdf", "perturbed_robot"]

_AXES = {0: "x", 1: "y", 2: "z"}


@dataclass(frozen=True)
class Parameter:
    """One geometric parameter: which URDF joint origin it changes, and how."""

    joint: str  # URDF joint name
    kind: str  # "x" | "y" | "z" | "zero" | "rx" | "ry" | "rz" | "tilt_u" | "tilt_v"
    vector: tuple[float, float, float]  # translation direction (parent axes) or rotation axis (origin axes)
    rotation: bool
    unit: str  # "m" or "rad"

    @property
    def name(self) -> str:
        return f"{self.joint}.{self.kind}"


def _origin(el: ET.Element) -> tuple[NDArray, NDArray]:
    o = el.find("origin")
    xyz = np.array([float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()])
    rpy = np.array([float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()])
    return xyz, rpy


def _homog(R: NDArray, p: NDArray) -> NDArray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _perp_basis(a: NDArray) -> list[tuple[str, NDArray]]:
    """Two unit vectors perpendicular to ``a``, named after a coordinate axis when they are one."""
    out = []
    for k in range(3):
        e = np.eye(3)[k]
        if abs(a @ e) < 1e-12:
            out.append((f"r{_AXES[k]}", e))
    if len(out) == 2:
        return out
    t = np.eye(3)[int(np.argmin(np.abs(a)))]
    u = np.cross(a, t)
    u /= np.linalg.norm(u)
    return [("tilt_u", u), ("tilt_v", np.cross(a, u))]


class ParametricChain:
    """The chain of a :class:`Robot` with its geometric parameters, for FK and identification.

    Attributes:
        robot: the nominal robot.
        parameters: the :class:`Parameter` list (7 per movable joint, 6 for the tip joint).
        names: their names, ``"joint_a2.zero"`` etc.
    """

    def __init__(self, robot: Arm) -> None:
        self.robot = robot
        root = ET.fromstring(robot.urdf_text)
        joints = {j.get("name"): j for j in root.findall("joint")}
        by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
        m = robot.model
        self._pre: list[NDArray] = []  # jointPlacement_i = pre_i @ origin_i
        self._origin: list[NDArray] = []
        self._axis: list[NDArray] = []
        params: list[Parameter] = []
        for i, cj in enumerate(robot.chain, start=1):
            xyz, rpy = _origin(joints[cj.name])
            O = _homog(pin.rpy.rpyToMatrix(*rpy), xyz)
            self._pre.append(m.jointPlacements[i].homogeneous @ np.linalg.inv(O))
            self._origin.append(O)
            a = np.asarray(joints[cj.name].find("axis").get("xyz", "1 0 0").split(), dtype=float)
            a /= np.linalg.norm(a)
            self._axis.append(a)
            for k in range(3):
                params.append(Parameter(cj.name, _AXES[k], tuple(np.eye(3)[k]), False, "m"))
            params.append(Parameter(cj.name, "zero", tuple(a), True, "rad"))
            for nm, b in _perp_basis(a):
                params.append(Parameter(cj.name, nm, tuple(b), True, "rad"))
        # The fixed joint whose child is the tip link (if the tip is not the last joint's child).
        self.tip_joint: str | None = None
        T_last_tip = robot.T_last_joint_tip
        if robot.tip_link != robot.chain[-1].child and robot.tip_link in by_child:
            tj = by_child[robot.tip_link]
            self.tip_joint = tj.get("name")
            xyz, rpy = _origin(tj)
            O = _homog(pin.rpy.rpyToMatrix(*rpy), xyz)
            self._tip_pre = T_last_tip @ np.linalg.inv(O)
            self._tip_origin = O
            for k in range(3):
                params.append(Parameter(self.tip_joint, _AXES[k], tuple(np.eye(3)[k]), False, "m"))
            for k in range(3):
                params.append(Parameter(self.tip_joint, f"r{_AXES[k]}", tuple(np.eye(3)[k]), True, "rad"))
        else:
            self._tip_pre, self._tip_origin = T_last_tip, np.eye(4)
        self.parameters = params
        self.names = [p.name for p in params]
        self._T_base_world = robot.T_base_world
        self._tool = robot.tool
        # index arrays: for each origin (0..5 chain, 6 tip), its translation and rotation parameters
        self._slots: list[tuple[list[int], list[int]]] = []
        owners = [cj.name for cj in robot.chain] + ([self.tip_joint] if self.tip_joint else [])
        for owner in owners:
            tr = [k for k, p in enumerate(params) if p.joint == owner and not p.rotation]
            ro = [k for k, p in enumerate(params) if p.joint == owner and p.rotation]
            self._slots.append((tr, ro))

    @property
    def size(self) -> int:
        return len(self.parameters)

    def index(self, name: str) -> int:
        """Position of the parameter ``name`` in :attr:`names`.

        Raises:
            InputError: no such parameter.
        """
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(f"unknown geometric parameter {name!r}; known: {', '.join(self.names)}") from None

    def vector(self, values: dict[str, float] | ArrayLike | None) -> NDArray[np.float64]:
        """Parameter values as a ``(size,)`` vector (a dict by name, or a vector as is)."""
        if values is None:
            return np.zeros(self.size)
        if isinstance(values, dict):
            x = np.zeros(self.size)
            for k, v in values.items():
                x[self.index(k)] = float(v)
            return x
        x = np.asarray(values, dtype=float)
        if x.shape != (self.size,):
            raise InputError(f"parameter vector must have shape ({self.size},), got {x.shape}")
        return x

    def origins(self, x: ArrayLike | dict | None) -> list[NDArray[np.float64]]:
        """The perturbed origin transforms, 6 chain joints then the tip joint (4x4 each)."""
        x = self.vector(x)
        P = np.array([p.vector for p in self.parameters])
        out = []
        nominal = self._origin + [self._tip_origin]
        for (tr, ro), O in zip(self._slots, nominal):
            dp = P[tr].T @ x[tr] if tr else np.zeros(3)
            w = P[ro].T @ x[ro] if ro else np.zeros(3)
            out.append(_homog(O[:3, :3] @ pin.exp3(w), O[:3, 3] + dp))
        if len(out) == len(self._origin):  # no tip joint parameters
            out.append(self._tip_origin)
        return out

    def frames(self, q: ArrayLike, x: ArrayLike | dict | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """Parent-link frames ``P`` and origin frames ``F`` of the 7 origins, and TCP positions.

        Returns:
            ``P (N, 7, 4, 4)``, ``F (N, 7, 4, 4)`` in the base frame, and ``p (N, 3)``.
        """
        Q = np.atleast_2d(check_q(q, 6))
        N = len(Q)
        Os = self.origins(x)
        P = np.empty((N, 7, 4, 4))
        F = np.empty((N, 7, 4, 4))
        T = np.broadcast_to(self._T_base_world, (N, 4, 4)).copy()
        for i in range(6):
            P[:, i] = T @ self._pre[i]
            F[:, i] = P[:, i] @ Os[i]
            R = axis_angle_matrices(self._axis[i], Q[:, i])
            T = F[:, i].copy()
            T[:, :3, :3] = F[:, i, :3, :3] @ R
        P[:, 6] = T @ self._tip_pre
        F[:, 6] = P[:, 6] @ Os[6]
        tcp = F[:, 6] @ self._tool
        return P, F, tcp[:, :3, 3]

    def positions(self, q: ArrayLike, x: ArrayLike | dict | None = None) -> NDArray[np.float64]:
        """TCP positions [m], ``(N, 3)``, of the arm with parameters ``x``."""
        return self.frames(q, x)[2]

    def jacobian(self, q: ArrayLike, x: ArrayLike | dict | None = None) -> NDArray[np.float64]:
        """Identification Jacobian ``d p / d x``, ``(N, 3, size)`` (exact at ``x = 0``).

        A translation along ``e`` (parent axes) moves the TCP by ``R_P e``; a rotation about
        ``b`` (origin axes) by ``(R_F b) x (p - o_F)``. Away from ``x = 0`` the rotation
        columns are first-order (the parameters are fractions of a degree).
        """
        P, F, p = self.frames(q, x)
        J = np.empty((len(p), 3, self.size))
        for slot, (tr, ro) in enumerate(self._slots):
            for k in tr:
                J[:, :, k] = P[:, slot, :3, :3] @ np.asarray(self.parameters[k].vector)
            for k in ro:
                w = F[:, slot, :3, :3] @ np.asarray(self.parameters[k].vector)
                J[:, :, k] = np.cross(w, p - F[:, slot, :3, 3])
        return J


def _fmt(v: float) -> str:
    return repr(float(v)) if v != 0 else "0"


def perturbed_urdf(chain: ParametricChain, x: ArrayLike | dict | None) -> str:
    """The URDF text of the chain's robot with the joint origins perturbed by ``x``.

    Joint zero offsets are folded into the origin ``rpy`` (see the module docstring). The
    text also carries a comment listing the non-zero parameters.
    """
    xv = chain.vector(x)
    root = ET.fromstring(chain.robot.urdf_text)
    joints = {j.get("name"): j for j in root.findall("joint")}
    owners = [cj.name for cj in chain.robot.chain] + ([chain.tip_joint] if chain.tip_joint else [])
    for owner, O in zip(owners, chain.origins(xv)):
        el = joints[owner]
        o = el.find("origin")
        if o is None:
            o = ET.SubElement(el, "origin")
        rpy = pin.rpy.matrixToRpy(O[:3, :3])
        o.set("xyz", " ".join(_fmt(v) for v in O[:3, 3]))
        o.set("rpy", " ".join(_fmt(v) for v in rpy))
    changed = [f"{n}={v:+.6g}" for n, v in zip(chain.names, xv) if v != 0]
    root.insert(0, ET.Comment(" geometric parameters applied (m, rad): " + (" ".join(changed) or "none") + " "))
    return ET.tostring(root, encoding="unicode")


def perturbed_robot(chain: ParametricChain, x: ArrayLike | dict | None) -> Arm:
    """An arm of ``chain.robot``'s class (same base, tip and tool) whose origins are perturbed by ``x``."""
    r = chain.robot
    return type(r)(perturbed_urdf(chain, x), base=r.base_link, tip=r.tip_link, tool=r.tool,
                   package_dirs=r.package_dirs)
