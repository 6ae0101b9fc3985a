"""The robot: a URDF chain of 6 revolute joints as a Pinocchio model.

:class:`Robot` loads a URDF, picks the serial chain between a base link and a tip link
(given by name, or found automatically), locks every joint off that chain, and offers
forward kinematics (single and batched), Jacobians, limits and the Pinocchio
``model``/``data`` for everything else (dynamics, viewers).

Frames: poses are of the *tool centre point* (``tcp``: the tip link composed with the
optional ``tool`` transform) expressed in the *base* link's frame. For the bundled
KR 16-2 the base is ``base`` (= ``base_link``, KUKA's ``$ROBROOT``) and the tip is
``tool0`` (KUKA's ``$FLANGE``).

Continuous joints in a URDF are loaded as revolute joints limited to [-pi, pi]: one turn,
so solvers return one representative per branch for them (documented in the README).
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, URDFError
from .ik.registry import check_options, solver_for
from .poses import as_pose, as_poses

if TYPE_CHECKING:
    from .ik.result import IKResult

__all__ = ["Robot", "ChainJoint", "check_q"]

log = logging.getLogger(__name__)

#: Tip link names tried, in order, when ``tip=None`` and several leaves qualify.
PREFERRED_TIPS = ("tool0", "flange", "ee_link", "tool", "tcp")

JacobianFrame = Literal["base", "tool"]


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the base-to-tip chain as the URDF declares it."""

    name: str
    type: str  # "revolute" or "continuous" (as written in the URDF)
    parent: str
    child: str


def check_q(q: ArrayLike, dof: int = 6, what: str = "q") -> NDArray[np.float64]:
    """Return ``q`` as a float array of shape ``(dof,)`` or ``(N, dof)``.

    Raises:
        InputError: wrong shape, or NaN/inf (the message names the first bad entry).
    """
    a = np.asarray(q, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != dof:
        raise InputError(f"{what} must have shape ({dof},) or (N, {dof}), got {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"{what}{list(idx)} = {a[idx]}: joint values must be finite")
    return a


# ----------------------------------------------------------------------------- URDF


def _parse(path: str, text: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(path, f"not valid XML ({exc})") from None
    if root.tag != "robot":
        raise URDFError(path, f"root element is <{root.tag}>, expected <robot>")
    return root


def _chain(path: str, root: ET.Element, base: str | None, tip: str | None) -> tuple[str, str, list[ChainJoint]]:
    """Find the serial chain base -> tip; return base, tip and the movable joints on it."""
    links = {el.get("name") for el in root.findall("link")}
    parent_of: dict[str, ET.Element] = {}  # child link -> joint element
    for j in root.findall("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            raise URDFError(path, f"joint {j.get('name')!r} lacks <parent> or <child>")
        parent_of[c.get("link")] = j
    roots = sorted(links - set(parent_of))
    if len(roots) != 1:
        raise URDFError(path, f"expected one root link, found {roots}")
    for name, what in ((base, "base"), (tip, "tip")):
        if name is not None and name not in links:
            raise URDFError(path, f"{what} link {name!r} is not in the URDF (links: {', '.join(sorted(links))})")

    def root_path(link: str) -> list[ET.Element]:
        """Joints from the root down to ``link``."""
        out = []
        while link in parent_of:
            j = parent_of[link]
            out.append(j)
            link = j.find("parent").get("link")
        return out[::-1]

    def movable_path(start: str, end: str) -> list[ET.Element]:
        """Movable joints on the way to ``end`` that do not also lead to ``start``.

        The base may be any link whose placement does not depend on those joints (an
        ancestor of the tip, or a fixed frame hanging off one, such as ``base``).
        """
        shared = {id(j) for j in root_path(start)}
        return [j for j in root_path(end)
                if id(j) not in shared and j.get("type") in ("revolute", "continuous", "prismatic")]

    base = base or roots[0]
    if tip is None:
        children = {j.find("parent").get("link") for j in parent_of.values()}
        leaves = sorted(links - children)
        ok = [lk for lk in leaves if len(movable_path(base, lk)) == 6]
        if not ok:
            found = ", ".join(f"{lk}: {len(movable_path(base, lk))}" for lk in leaves)
            raise URDFError(path, f"no leaf link has 6 movable joints between it and {base!r} "
                                  f"(movable joints per leaf: {found}); pass tip= to choose the chain")
        # Several leaves may end the same chain (tool0, ee_link, ...): prefer a known name;
        # otherwise they must share their 6 joints.
        named = [t for t in PREFERRED_TIPS if t in ok]
        if named:
            tip = named[0]
        else:
            chains = {lk: tuple(j.get("name") for j in movable_path(base, lk)) for lk in ok}
            if len(set(chains.values())) > 1:
                raise URDFError(path, f"several chains of 6 joints from {base!r}: tips {ok}; pass tip=")
            tip = ok[0]
    base_movable = [j for j in root_path(base) if j.get("type") != "fixed"]
    tip_ids = {id(j) for j in root_path(tip)}
    if any(id(j) not in tip_ids for j in base_movable):
        raise URDFError(path, f"base link {base!r} hangs below movable joints off the chain to {tip!r}")
    joints = movable_path(base, tip)
    names = [f"{j.get('name')} ({j.get('type')})" for j in joints]
    if len(joints) != 6 or any(j.get("type") == "prismatic" for j in joints):
        raise URDFError(
            path,
            f"expected 6 revolute joints between {base!r} and {tip!r}, found {len(joints)}: {', '.join(names) or 'none'}",
        )
    chain = [ChainJoint(j.get("name"), j.get("type"), j.find("parent").get("link"), j.find("child").get("link"))
             for j in joints]
    return base, tip, chain


def _make_continuous_revolute(root: ET.Element, names: set[str]) -> None:
    """Rewrite continuous joints as revolute on [-pi, pi] (Pinocchio would give them nq = 2)."""
    for j in root.findall("joint"):
        if j.get("name") in names and j.get("type") == "continuous":
            j.set("type", "revolute")
            lim = j.find("limit")
            if lim is None:
                lim = ET.SubElement(j, "limit", effort="0", velocity="0")
            lim.set("lower", repr(-math.pi))
            lim.set("upper", repr(math.pi))


# ----------------------------------------------------------------------------- Robot


def bundled_urdf() -> Any:
    """The bundled KR 16-2 URDF (an ``importlib.resources`` traversable).

    An installed wheel holds it as package data ``kr16kin.urdf``; a source checkout keeps it in
    the repository's top-level ``urdf/`` (which the wheel maps to ``kr16kin/urdf``). When the
    checkout's ``kr16kin/`` is imported ahead of the installed package (``python -m pytest``
    from the repository puts the current directory first on ``sys.path``), the top-level file
    is the one used: the same file the wheel ships.
    """
    try:
        return resources.files("kr16kin.urdf") / "kr16_2.urdf"
    except ModuleNotFoundError:
        src = Path(__file__).resolve().parent.parent / "urdf" / "kr16_2.urdf"
        if src.is_file():
            return src
        raise URDFError(str(src), "the bundled KR 16-2 URDF is missing (package kr16kin.urdf not installed)") from None


class Robot:
    """A 6R arm: Pinocchio model of one URDF chain, with FK, Jacobians and limits.

    Build one with :meth:`kr16` (the bundled KUKA KR 16-2) or :meth:`from_urdf`.

    Attributes:
        model: the Pinocchio model of the chain (other joints locked at zero).
        data: a Pinocchio data for ``model`` (not thread-safe; make your own for threads).
        urdf_path: the file it was loaded from (``None`` for XML text).
        base_link, tip_link: the chain's ends; ``chain``: its joints as the URDF declares them.
        continuous: ``(6,)`` bool, joints that are continuous in the URDF.
    """

    def __init__(
        self,
        urdf_text: str,
        *,
        path: str | Path | None = None,
        base: str | None = None,
        tip: str | None = None,
        tool: Any = None,
        package_dirs: list[str] | None = None,
    ) -> None:
        where = str(path) if path is not None else "<string>"
        root = _parse(where, urdf_text)
        self.base_link, self.tip_link, self.chain = _chain(where, root, base, tip)
        chain_names = [j.name for j in self.chain]
        self.continuous = np.array([j.type == "continuous" for j in self.chain])
        _make_continuous_revolute(root, set(chain_names))
        self.urdf_path = Path(path) if path is not None else None
        self.package_dirs = list(package_dirs or ([str(Path(path).parent)] if path else []))
        self.name = root.get("name", "robot")
        self._xml = ET.tostring(root, encoding="unicode")
        try:
            full = pin.buildModelFromXML(self._xml)
        except Exception as exc:  # pinocchio raises plain RuntimeError/ValueError
            raise URDFError(where, f"Pinocchio could not build a model ({exc})") from None
        lock = [full.getJointId(n) for n in full.names[1:] if n not in chain_names]
        self._lock = lock
        self._full_model = full
        self.model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
        if list(self.model.names[1:]) != chain_names:
            raise URDFError(where, f"chain joints {chain_names} do not match the model's {list(self.model.names[1:])}")
        self.data = self.model.createData()
        self._tip_frame = self.model.getFrameId(self.tip_link)
        self._base_frame = self.model.getFrameId(self.base_link)
        for fid, lk in ((self._tip_frame, self.tip_link), (self._base_frame, self.base_link)):
            if fid >= len(self.model.frames):
                raise URDFError(where, f"link {lk!r} has no frame in the Pinocchio model")
        pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        self._T_world_base = self.data.oMf[self._base_frame].homogeneous.copy()
        self.tool = np.eye(4) if tool is None else as_pose(tool, "tool")
        self._tool_is_identity = bool(np.array_equal(self.tool, np.eye(4)))
        self._base_is_identity = bool(np.array_equal(self._T_world_base, np.eye(4)))
        self._build_batch_tables()

    # ---------------------------------------------------------------- constructors

    @classmethod
    def kr16(cls, tool: Any = None) -> Robot:
        """The bundled KUKA KR 16-2 (base ``base``, tip ``tool0``)."""
        with resources.as_file(bundled_urdf()) as p:
            return cls.from_urdf(p, base="base", tip="tool0", tool=tool)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        base: str | None = None,
        tip: str | None = None,
        *,
        tool: Any = None,
        package_dirs: list[str] | None = None,
    ) -> Robot:
        """Load the 6R chain of a URDF file.

        Args:
            path: the URDF file.
            base, tip: link names of the chain's ends. ``None`` picks the root link and the
                leaf with 6 revolute joints above it (``tool0``, ``flange``, ``ee_link`` preferred).
            tool: optional 4x4 tool transform from the tip link to the tool centre point.
            package_dirs: where ``package://`` meshes are looked for (viewer only).

        Raises:
            URDFError: the file is missing or does not parse, a link is missing, or the chain
                between base and tip has other than 6 revolute/continuous joints.
        """
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise URDFError(p, f"cannot read file ({exc.strerror or exc})") from None
        return cls(text, path=p, base=base, tip=tip, tool=tool, package_dirs=package_dirs)

    def with_tool(self, tool: Any) -> Robot:
        """A copy of this robot whose TCP is ``tip @ tool``."""
        return Robot(self._xml, path=self.urdf_path, base=self.base_link, tip=self.tip_link,
                     tool=tool, package_dirs=self.package_dirs)

    # ---------------------------------------------------------------- properties

    @property
    def dof(self) -> int:
        return self.model.nq

    @property
    def joint_names(self) -> list[str]:
        return list(self.model.names[1:])

    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower position limits [rad], ``(6,)``."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper position limits [rad], ``(6,)``."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def velocity_limits(self) -> NDArray[np.float64]:
        """Joint speed limits [rad/s], ``(6,)``, from the URDF."""
        return np.array(self.model.velocityLimit, dtype=float)

    @property
    def effort_limits(self) -> NDArray[np.float64]:
        """Joint torque limits [N m], ``(6,)``, from the URDF."""
        return np.array(self.model.effortLimit, dtype=float)

    @property
    def urdf_text(self) -> str:
        """The URDF as loaded (continuous chain joints rewritten as revolute, see module doc)."""
        return self._xml

    @property
    def link_masses(self) -> dict[str, float]:
        """Mass [kg] of each moving body of the chain, by joint name."""
        return {n: float(self.model.inertias[i].mass) for i, n in enumerate(self.model.names) if i > 0}

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, {self.base_link!r} -> {self.tip_link!r}, dof={self.dof})"

    # ---------------------------------------------------------------- limits

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool | NDArray[np.bool_]:
        """Whether ``q`` (``(6,)`` or ``(N, 6)``) lies within the position limits (+- ``tol`` rad)."""
        a = check_q(q, self.dof)
        ok = np.all((a >= self.lower - tol) & (a <= self.upper + tol), axis=-1)
        return bool(ok) if a.ndim == 1 else ok

    # ---------------------------------------------------------------- kinematics

    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Pose of the TCP in the base frame: ``(4, 4)`` for ``(6,)``, ``(N, 4, 4)`` for ``(N, 6)``.

        A single configuration goes through Pinocchio; a batch through :meth:`fk_batch`.

        Raises:
            InputError: ``q`` of the wrong shape or holding NaN/inf.
        """
        a = check_q(q, self.dof)
        if a.ndim == 2:
            return self.fk_batch(a)
        pin.framesForwardKinematics(self.model, self.data, a)
        T = self.data.oMf[self._tip_frame].homogeneous
        if not self._base_is_identity:
            T = self._T_base_world @ T
        return T if self._tool_is_identity else T @ self.tool

    @cached_property
    def _T_base_world(self) -> NDArray[np.float64]:
        return np.linalg.inv(self._T_world_base)

    def fk_pinocchio(self, q: ArrayLike) -> NDArray[np.float64]:
        """Like :meth:`fk` but always through Pinocchio, one configuration at a time."""
        a = check_q(q, self.dof)
        if a.ndim == 1:
            return self.fk(a)
        return np.stack([self.fk(x) for x in a])

    def _build_batch_tables(self) -> None:
        """Per joint, the constant matrices of ``M_i @ Rot(axis_i, q_i) = A0 + sin q A1 + cos q A2``."""
        A0, A1, A2, P = [], [], [], []
        for i in range(1, self.model.njoints):
            jm = self.model.joints[i]
            short = jm.shortname()
            axis = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}.get(short)
            if axis is None:
                axis = np.asarray(jm.extract().axis, dtype=float)
            a = np.asarray(axis, dtype=float)
            a = a / np.linalg.norm(a)
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            M = self.model.jointPlacements[i]
            R = M.rotation
            # Rodrigues: Rot = I + sin q K + (1 - cos q) K^2
            A0.append(R @ (np.eye(3) + K @ K))
            A1.append(R @ K)
            A2.append(-R @ K @ K)
            P.append(M.translation.copy())
            if self.model.parents[i] != i - 1:
                raise URDFError(str(self.urdf_path), "the reduced model is not a serial chain")
        # One (3, 10) block per joint, [A0 | A1 | A2 | P], so that a whole batch of rotations R
        # (N, 3, 3) is advanced by a single matrix product R.reshape(3N, 3) @ W_i.
        self._W = np.concatenate([np.array(A0), np.array(A1), np.array(A2), np.array(P)[:, :, None]], axis=2)
        fr = self.model.frames[self._tip_frame]
        if fr.parentJoint != self.model.njoints - 1:
            raise URDFError(str(self.urdf_path), f"tip {self.tip_link!r} is not attached to the last chain joint")
        self._T_last_tip = fr.placement.homogeneous.copy()

    def fk_batch(self, q: ArrayLike) -> NDArray[np.float64]:
        """Vectorised FK for ``(N, 6)`` configurations -> ``(N, 4, 4)`` (no Python loop over N).

        A compiled kernel (:func:`kr16kin.fk_kernel.fk_batch`) over the per-joint tables
        ``self._W``, any batch size. Agrees with Pinocchio to about 1e-15 (tested to 1e-12).
        Used by the Bees Algorithm to evaluate whole swarms at once.
        """
        a = check_q(q, self.dof)
        single = a.ndim == 1
        a = np.ascontiguousarray(np.atleast_2d(a))
        out = np.empty((a.shape[0], 4, 4))
        self._fk_kernel(a, self._W, self._T_base_world, self._T_last_tip @ self.tool, out)
        return out[0] if single else out

    @cached_property
    def _fk_kernel(self) -> Any:
        # imported on first use, so that ``import kr16kin`` does not load numba
        from kr16kin.fk_kernel import fk_batch

        return fk_batch

    def fk_position_batch(self, q: ArrayLike) -> NDArray[np.float64]:
        """TCP positions [m] only, ``(N, 3)``: what the paper's position fitness needs."""
        return self.fk_batch(np.atleast_2d(q))[:, :3, 3]

    def joint_origins(self, q: ArrayLike) -> NDArray[np.float64]:
        """Origins of the 6 joint frames in the base frame, ``(6, 3)`` (or ``(N, 6, 3)``)."""
        a = check_q(q, self.dof)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        out = np.empty((a.shape[0], self.dof, 3))
        for k, x in enumerate(a):
            pin.forwardKinematics(self.model, self.data, x)
            for i in range(self.dof):
                out[k, i] = (self._T_base_world @ self.data.oMi[i + 1].homogeneous)[:3, 3]
        return out[0] if single else out

    def jacobian(self, q: ArrayLike, frame: JacobianFrame = "base") -> NDArray[np.float64]:
        """Geometric Jacobian of the TCP, ``(6, 6)``: rows ``[v; omega]``, columns the joints.

        Args:
            q: configuration ``(6,)``.
            frame: ``"base"`` (default): linear velocity of the TCP origin and angular velocity,
                both in base-frame axes (Pinocchio's LOCAL_WORLD_ALIGNED at the TCP);
                ``"tool"``: both in the TCP frame's own axes (Pinocchio's LOCAL).

        Raises:
            InputError: bad ``q`` or an unknown ``frame``.
        """
        a = check_q(q, self.dof)
        if a.ndim != 1:
            raise InputError(f"jacobian takes one configuration (6,), got {a.shape}")
        if frame not in ("base", "tool"):
            raise InputError(f"frame must be 'base' or 'tool', got {frame!r}")
        pin.computeJointJacobians(self.model, self.data, a)
        pin.updateFramePlacements(self.model, self.data)
        J_tip_local = pin.getFrameJacobian(self.model, self.data, self._tip_frame, pin.LOCAL)
        # Move from the tip frame to the TCP (tip @ tool): spatial velocity transform.
        X = pin.SE3(self.tool).inverse().action
        J_local = X @ J_tip_local
        if frame == "tool":
            return J_local
        R = (self._T_base_world @ self.data.oMf[self._tip_frame].homogeneous @ self.tool)[:3, :3]
        out = np.empty_like(J_local)
        out[:3] = R @ J_local[:3]
        out[3:] = R @ J_local[3:]
        return out

    # ---------------------------------------------------------------- IK entry points

    def ik(self, target: Any, solver: str = "analytic", *, q_seed: ArrayLike | None = None, **options: Any) -> IKResult:
        """Inverse kinematics of the TCP pose ``target`` with a registered solver.

        Args:
            target: 4x4 pose, :class:`pinocchio.SE3` (KUKA XYZABC: use :func:`kr16kin.poses.from_kuka`).
            solver: a name from :func:`kr16kin.ik.available`.
            q_seed: if given, solutions are sorted by joint-space distance to it.
            **options: passed to the solver.

        Returns:
            An :class:`kr16kin.ik.IKResult`; an unreachable target gives an empty result with a message.

        Raises:
            UnknownSolverError: ``solver`` is not registered.
            InputError: a malformed target or seed.
        """
        T = as_pose(target, "target")
        s = solver_for(self, solver)
        if q_seed is None and not options:  # the common call, without the keyword plumbing
            return s.solve(T)
        seed = None if q_seed is None else check_q(q_seed, self.dof, "q_seed")
        if seed is not None and seed.ndim != 1:
            raise InputError(f"q_seed must have shape ({self.dof},), got {seed.shape}")
        if options:
            check_options(solver, s, options)
        result = s.solve(T, q_seed=seed, **options)
        return result.sorted_by(seed) if seed is not None else result

    @property
    def family(self) -> Any:
        """The closed-form IK family of this arm (:class:`kr16kin.ik.closed_form.family.Family`):
        its kind, parameters, and whether it is exact or was snapped (``refined``, ``snap``: how
        far the snapped model is from this one), proven by FK when the solver was built.

        Raises:
            KinematicsError: no closed-form family fits (the message says why each was refused).
        """
        return solver_for(self, "analytic").family

    def ik_batch(self, targets: Any, **options: Any) -> Any:
        """Closed-form IK of ``(N, 4, 4)`` targets: every geometric branch, ``(N, 8, 6)``.

        See :meth:`kr16kin.ik.closed_form.solver.AnalyticSolver.solve_batch`.
        """
        s = solver_for(self, "analytic")
        if options:
            check_options("analytic", s, options, "solve_batch")
        return s.solve_batch(as_poses(targets, "targets"), **options)

