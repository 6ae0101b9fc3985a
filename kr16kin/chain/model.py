"""The arm model: the 6R chain of a URDF as a Pinocchio model, with FK, Jacobians, limits and geometry.

:class:`Arm` loads a URDF through :func:`kr16kin.chain.urdf.load_chain` (the serial chain between
a base link and a tip link, every joint off that chain locked, load-time checks) and offers
forward kinematics (single and batched), Jacobians, limits, the Pinocchio ``model`` and
read-only accessors for what other modules need (joint table, frames, geometry models).
Everything that computes with an arm (dynamics, the cell, IK, motion, planning, accuracy,
export, reach) takes an :class:`Arm`; the user's :class:`kr16kin.Robot` is its subclass with
the hand-offs to those (``robot.ik``, ``robot.in_collision``, ``robot.plan``, ...). Whatever
builds a new arm from one (:meth:`Arm.with_tool`, pickling, calibration results) keeps the
caller's class, ``type(arm)``, so a user's copy is again a :class:`kr16kin.Robot`.

Frames: poses are of the *tool centre point* (``tcp``: the tip link composed with the
optional ``tool`` transform) expressed in the *base* link's frame. For the bundled
KR 16-2 the base is ``base`` (= ``base_link``, KUKA's ``$ROBROOT``) and the tip is
``tool0`` (KUKA's ``$FLANGE``). Pinocchio's ``world`` is the URDF's root link:
``T_world_base`` places the base in it.

Threads: one :class:`Arm` may be shared between threads. Every call that needs Pinocchio
scratch space uses a ``pin.Data`` of the calling thread (:attr:`Arm.data` is that thread's).

Continuous joints in a URDF are loaded as revolute joints limited to [-pi, pi]: one turn,
so solvers return one representative per branch for them (documented in the README).
"""

from __future__ import annotations

import logging
import threading
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Literal, TypeVar, cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..dh import dh_urdf, opw_urdf, write_urdf
from ..errors import InputError, URDFError
from ..joints import check_q
from ..parallel import run_rows
from ..poses import as_pose
from .geometry import geometry_model
from .table import Chain, ChainJoint, JointTable
from .urdf import bundled_urdf, load_chain

__all__ = ["Arm", "bundled_urdf", "register_user_class", "user_class"]

log = logging.getLogger(__name__)

JacobianFrame = Literal["base", "tool"]
A = TypeVar("A", bound="Arm")


def _inverse_pose(T: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


class Arm:
    """A 6R arm: Pinocchio model of one URDF chain, with FK, Jacobians and limits.

    Build one with :meth:`kr16` (the bundled KUKA KR 16-2) or :meth:`from_urdf`; a user holds
    the subclass :class:`kr16kin.Robot`.

    Attributes:
        model: the Pinocchio model of the chain (other joints locked at zero); ``nq = 6``.
        urdf_path: the file it was loaded from (``None`` for XML text).
        base_link, tip_link: the chain's ends; ``chain``: its 6 independent joints as the URDF
            declares them; ``mimic_joints``: the chain's mimic joints (usually none).
        continuous: ``(6,)`` bool, joints that are continuous in the URDF.
        tool: ``(4, 4)`` the TCP in the tip link's frame.
        solver_instances: the IK solvers built for this robot, by name (kept by the registry);
            ``collision_checkers`` likewise for :mod:`kr16kin.cell.collision`.
    """

    def __init__(
        self,
        urdf_text: str | bytes,
        *,
        path: str | Path | None = None,
        base: str | None = None,
        tip: str | None = None,
        tool: Any = None,
        package_dirs: list[str] | None = None,
        collision_meshes: Literal["hull", "exact"] = "hull",
    ) -> None:
        if collision_meshes not in ("hull", "exact"):
            raise InputError(f"collision_meshes must be 'hull' or 'exact', got {collision_meshes!r}")
        #: How collision meshes are checked: ``"hull"`` their convex hull (default, never optimistic),
        #: ``"exact"`` the triangle surface (a BVH; an obstacle wholly inside is not a contact).
        self.collision_meshes = collision_meshes
        where = str(path) if path is not None else "<string>"
        c: Chain = load_chain(urdf_text, where=where, base=base, tip=tip)
        self._chain = c
        self.name = c.name
        self.base_link, self.tip_link = c.base_link, c.tip_link
        self.chain: list[ChainJoint] = list(c.joints)
        self.mimic_joints: list[ChainJoint] = list(c.mimics)
        self.continuous = np.array([j.type == "continuous" for j in self.chain])
        self.urdf_path = Path(path) if path is not None else None
        self.package_dirs = list(package_dirs or ([str(Path(path).parent)] if path else []))
        self.model = c.model
        self._tls = threading.local()
        #: The name of the solver ``ik`` uses without ``solver=``, found on first use by
        #: :func:`kr16kin.ik.registry.default_solver` (``None`` until then).
        self.default_solver_name: str | None = None
        #: IK solver instances by name, built and kept by :func:`kr16kin.ik.registry.solver_for`
        #: (a solver holds its robot, so the robot holds it: both go together).
        self.solver_instances: dict[str, Any] = {}
        #: Collision checkers by (scene, margin), built and kept by :mod:`kr16kin.cell.collision` (they hold
        #: the robot, like solvers).
        self.collision_checkers: dict[Any, Any] = {}
        self._tip_frame = c.tip_frame
        self._T_world_base = c.T_world_base
        self._T_base_world: NDArray[np.float64] = np.linalg.inv(c.T_world_base).astype(np.float64, copy=False)
        self._T_base_world.flags.writeable = False
        self.tool = np.eye(4) if tool is None else np.array(as_pose(tool, "tool"))
        self.tool.flags.writeable = False
        self._tool_is_identity = bool(np.array_equal(self.tool, np.eye(4)))
        self._base_is_identity = bool(np.array_equal(self._T_world_base, np.eye(4)))
        self._W = np.ascontiguousarray(c.table.rodrigues)
        self._has_mimic = c.table.has_mimic
        self._F = self._chain.T_last_joint_tip @ self.tool  # tip-link transform and tool, after the last joint

    def __reduce__(self) -> tuple[Any, ...]:
        # rebuilt from its URDF text: Pinocchio data and thread-local scratch are not pickled
        return (_rebuild, (type(self), self._chain.xml, self.urdf_path, self.base_link, self.tip_link, np.array(self.tool),
                           self.package_dirs, self.collision_meshes))

    # ---------------------------------------------------------------- constructors

    @classmethod
    def kr16(cls: type[A], tool: Any = None) -> A:
        """The bundled KUKA KR 16-2 (base ``base``, tip ``tool0``)."""
        with resources.as_file(bundled_urdf()) as p:
            return cls.from_urdf(p, base="base", tip="tool0", tool=tool)

    @classmethod
    def from_urdf(
        cls: type[A],
        path: str | Path,
        base: str | None = None,
        tip: str | None = None,
        *,
        tool: Any = None,
        package_dirs: list[str] | None = None,
        collision_meshes: Literal["hull", "exact"] = "hull",
    ) -> A:
        """Load the 6R chain of a URDF file.

        Args:
            path: the URDF file.
            base, tip: link names of the chain's ends. ``None`` picks the root link and the
                leaf with 6 revolute joints above it (``tool0``, ``flange``, ``ee_link`` preferred).
            tool: optional 4x4 tool transform from the tip link to the tool centre point.
            package_dirs: where ``package://`` meshes are looked for (``dir/pkg/...``, or ``dir/...``
                when ``dir`` is the package; :func:`kr16kin.chain.meshes.resolve`); relative mesh paths
                are taken from the URDF's folder, then these. Default: the URDF's folder.
            collision_meshes: ``"hull"`` (default): each collision mesh is checked as its convex
                hull, a solid (never optimistic); ``"exact"``: as its triangle surface (a BVH).

        Raises:
            URDFError: the file is missing or unusable (see :mod:`kr16kin.chain` for the checks).
            InputError: ``tool`` is not a rigid transform.
        """
        p = Path(path)
        try:
            text = p.read_bytes()  # decoded by the XML parser, which honours a declared encoding
        except OSError as exc:
            raise URDFError(p, f"cannot read file ({exc.strerror or exc})") from None
        return cls(text, path=p, base=base, tip=tip, tool=tool, package_dirs=package_dirs,
                   collision_meshes=collision_meshes)

    @classmethod
    def from_dh(cls: type[A], a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike | None = None, *,
                convention: Literal["standard", "modified"] = "standard", lower: ArrayLike | None = None,
                upper: ArrayLike | None = None, tool: Any = None, name: str = "dh_arm",
                path: str | Path | None = None) -> A:
        """The arm of a Denavit-Hartenberg table (six values each, metres and radians): ``fk(q)`` is
        the DH product ``T_1(q_1) ... T_6(q_6)`` from DH frame 0 (``base_link``) to DH frame 6
        (``tool0``), then ``tool``. Writes a URDF (``path``, or a file in the temporary directory;
        :attr:`urdf_path`) and loads it; conventions in :mod:`kr16kin.dh`.

        Raises:
            InputError: a parameter is not six finite numbers, a limit pair is inverted or the
                convention unknown.
        """
        text = dh_urdf(a, alpha, d, theta, convention=convention, lower=lower, upper=upper, name=name)
        return cls.from_urdf(write_urdf(text, name, path), base="base_link", tip="tool0", tool=tool)

    @classmethod
    def from_opw(cls: type[A], a1: float, a2: float, b: float, c1: float, c2: float, c3: float, c4: float, *,
                 offsets: ArrayLike | None = None, signs: ArrayLike | None = None, lower: ArrayLike | None = None,
                 upper: ArrayLike | None = None, tool: Any = None, name: str = "opw_arm",
                 path: str | Path | None = None) -> A:
        """The arm of the seven OPW parameters [m] (Brandstötter et al. 2014; chain, ``offsets``
        and ``signs`` in :mod:`kr16kin.dh`), ``base_link`` to ``tool0``; writes and loads a URDF
        like :meth:`from_dh`.

        Raises:
            InputError: a parameter is not finite, a sign not +-1, or a limit pair inverted.
        """
        text = opw_urdf(a1, a2, b, c1, c2, c3, c4, offsets=offsets, signs=signs, lower=lower, upper=upper,
                        name=name)
        return cls.from_urdf(write_urdf(text, name, path), base="base_link", tip="tool0", tool=tool)

    def with_tool(self: A, tool: Any) -> A:
        """A copy of this arm (of its class) whose TCP is ``tip @ tool``."""
        return type(self)(self._chain.xml, path=self.urdf_path, base=self.base_link, tip=self.tip_link,
                          tool=tool, package_dirs=self.package_dirs, collision_meshes=self.collision_meshes)

    # ---------------------------------------------------------------- properties

    @property
    def dof(self) -> int:
        return self.model.nq

    @property
    def joint_names(self) -> list[str]:
        """Names of the 6 independent joints, base to tip."""
        return [j.name for j in self.chain]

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
        return self._chain.xml

    @property
    def link_masses(self) -> dict[str, float]:
        """Mass [kg] of each moving body of the chain, by joint name."""
        return {n: float(self.model.inertias[i].mass) for i, n in enumerate(self.model.names) if i > 0}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {self.base_link!r} -> {self.tip_link!r}, dof={self.dof})"

    # ---------------------------------------------------------------- accessors (read-only)

    @property
    def data(self) -> pin.Data:
        """A Pinocchio data for :attr:`model`, the calling thread's own (created on first use)."""
        try:
            return self._tls.data
        except AttributeError:
            d = self._tls.data = self.model.createData()
            return d

    @property
    def joint_table(self) -> JointTable:
        """Every movable chain joint (mimic joints included): axes, placements, Rodrigues tables."""
        return self._chain.table

    @property
    def joint_ids(self) -> tuple[int, ...]:
        """Pinocchio joint ids (in :attr:`model`) of the 6 independent joints, base to tip."""
        return tuple(int(i) + 1 for i in self._chain.table.independent)

    @property
    def joint_axes(self) -> NDArray[np.float64]:
        """``(6, 3)`` unit axis of each independent joint in its own frame."""
        t = self._chain.table
        return cast("NDArray[np.float64]", t.axes[t.independent])

    @property
    def tip_frame_id(self) -> int:
        """Pinocchio frame id of the tip link in :attr:`model`."""
        return self._tip_frame

    @property
    def base_frame_id(self) -> int:
        """Pinocchio frame id of the base link in :attr:`model`."""
        return self._chain.base_frame

    @property
    def T_world_base(self) -> NDArray[np.float64]:
        """``(4, 4)`` the base link's frame in Pinocchio's world frame (read-only)."""
        return self._T_world_base

    @property
    def T_base_world(self) -> NDArray[np.float64]:
        """``(4, 4)`` Pinocchio's world frame in the base link's frame (read-only)."""
        return self._T_base_world

    @property
    def T_last_joint_tip(self) -> NDArray[np.float64]:
        """``(4, 4)`` the tip link's frame in the last chain joint's frame (read-only)."""
        return self._chain.T_last_joint_tip

    def visual_model(self) -> pin.GeometryModel:
        """The URDF's visual geometry for :attr:`model` (reduced like it), built on each call.

        Raises:
            URDFError: a mesh is missing or is not a mesh (named, with the folders searched).
        """
        return geometry_model(self._chain, pin.GeometryType.VISUAL, self.urdf_path, self.package_dirs)

    def collision_model(self) -> pin.GeometryModel:
        """The URDF's collision geometry for :attr:`model` (reduced like it), built on each call.

        Primitives as the URDF gives them; each mesh (``package://``, ``file://``, absolute or
        relative to the URDF, :func:`kr16kin.chain.meshes.resolve`) loaded and validated by
        :func:`kr16kin.chain.meshes.load`, as its convex hull (a solid; :attr:`collision_meshes`
        ``"hull"``, the default) or its exact triangle surface (``"exact"``, a BVH).

        Raises:
            URDFError: a mesh is missing, unreadable or invalid (the file named, with the
                folders searched or the reason).
        """
        return geometry_model(self._chain, pin.GeometryType.COLLISION, self.urdf_path, self.package_dirs,
                              self.collision_meshes)

    # ---------------------------------------------------------------- limits

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool | NDArray[np.bool_]:
        """Whether ``q`` (``(6,)`` or ``(N, 6)``) lies within the position limits (+- ``tol`` rad)."""
        a = check_q(q, self.dof)
        if isinstance(tol, bool) or not isinstance(tol, (int, float, np.integer, np.floating)) or not tol >= 0:
            raise InputError(f"tol must be a number >= 0 [rad], got {tol!r}")
        ok = np.all((a >= self.lower - tol) & (a <= self.upper + tol), axis=-1)
        return bool(ok) if a.ndim == 1 else ok

    # ---------------------------------------------------------------- kinematics

    def fk(self, q: ArrayLike, *, base_frame: Any = None) -> NDArray[np.float64]:
        """Pose of the TCP in the base frame: ``(4, 4)`` for ``(6,)``, ``(N, 4, 4)`` for ``(N, 6)``.

        A single configuration goes through Pinocchio; a batch through :meth:`fk_batch`.
        ``base_frame``: a workpiece frame (4x4, its pose in the robot's base frame, as KUKA's
        ``$BASE``); the TCP pose is then given in it, ``inv(base_frame) @ T``.

        Raises:
            InputError: ``q`` of the wrong shape or holding NaN/inf, a malformed ``base_frame``.
        """
        if base_frame is not None:
            return _inverse_pose(as_pose(base_frame, "base_frame")) @ self.fk(q)
        a = check_q(q, self.dof)
        return self.fk_batch(a) if a.ndim == 2 else self._fk_one(a)

    def _fk_one(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        try:
            d = self._tls.data
        except AttributeError:
            d = self.data
        pin.forwardKinematics(self.model, d, a)
        T = pin.updateFramePlacement(self.model, d, self._tip_frame).homogeneous
        if not self._base_is_identity:
            T = self._T_base_world @ T
        return T if self._tool_is_identity else T @ self.tool

    def fk_pinocchio(self, q: ArrayLike) -> NDArray[np.float64]:
        """Like :meth:`fk` but always through Pinocchio, one configuration at a time."""
        a = check_q(q, self.dof)
        if a.ndim == 1:
            return self._fk_one(a)
        out = np.empty((len(a), 4, 4))
        for k, x in enumerate(a):
            out[k] = self._fk_one(x)
        return out

    def fk_batch(self, q: ArrayLike) -> NDArray[np.float64]:
        """Vectorised FK for ``(N, 6)`` configurations -> ``(N, 4, 4)`` (no Python loop over N).

        A compiled kernel (:func:`kr16kin.chain.kernel.fk_batch`) over the chain's Rodrigues
        tables (:attr:`joint_table`), any batch size. Agrees with Pinocchio to about 1e-15
        (tested to 1e-12). Used by the Bees Algorithm to evaluate whole swarms at once.
        """
        a = check_q(q, self.dof)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if self._has_mimic:
            a = self._chain.table.angles(a)
        a = np.ascontiguousarray(a)
        out = np.empty((a.shape[0], 4, 4))
        run_rows(self._fk_kernel, len(a), (a, self._W, self._T_base_world, self._F, out), (0, 4))
        return out[0] if single else out

    @cached_property
    def _fk_kernel(self) -> Callable[..., Any]:
        # imported on first use: importing the kernel module loads numba and compiles or loads the kernel
        from .kernel import fk_batch

        return fk_batch

    def fk_position_batch(self, q: ArrayLike) -> NDArray[np.float64]:
        """TCP positions [m] only, ``(N, 3)``: what the paper's position fitness needs."""
        return self.fk_batch(np.atleast_2d(q))[:, :3, 3]

    def joint_origins(self, q: ArrayLike) -> NDArray[np.float64]:
        """Origins of the 6 independent joints' frames in the base frame, ``(6, 3)`` (or ``(N, 6, 3)``)."""
        a = check_q(q, self.dof)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        out = np.empty((a.shape[0], self.dof, 3))
        d, ids = self.data, self.joint_ids
        for k, x in enumerate(a):
            pin.forwardKinematics(self.model, d, x)
            for i, jid in enumerate(ids):
                out[k, i] = (self._T_base_world @ d.oMi[jid].homogeneous)[:3, 3]
        return out[0] if single else out

    def axis_lines(self, q: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The 6 independent joints' axes as lines in the base frame at ``q`` (default zero).

        Returns:
            ``(points, directions)``, both ``(6, 3)``: each joint frame's origin [m] and its unit
            axis direction.
        """
        a = np.zeros(self.dof) if q is None else check_q(q, self.dof)
        if a.ndim != 1:
            raise InputError(f"axis_lines takes one configuration (6,), got {a.shape}")
        d = self.data
        pin.forwardKinematics(self.model, d, a)
        M = [self._T_base_world @ d.oMi[i].homogeneous for i in self.joint_ids]
        points = np.array([m[:3, 3] for m in M])
        directions = np.array([m[:3, :3] @ h for m, h in zip(M, self.joint_axes)])
        return points, directions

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
        try:
            d = self._tls.data
        except AttributeError:
            d = self.data
        pin.computeJointJacobians(self.model, d, a)
        pin.updateFramePlacements(self.model, d)
        J_tip_local = pin.getFrameJacobian(self.model, d, self._tip_frame, pin.LOCAL)
        # Move from the tip frame to the TCP (tip @ tool): spatial velocity transform.
        X = pin.SE3(self.tool).inverse().action
        J_local = X @ J_tip_local
        if frame == "tool":
            return J_local
        R = (self._T_base_world @ d.oMf[self._tip_frame].homogeneous @ self.tool)[:3, :3]
        out = np.empty_like(J_local)
        out[:3] = R @ J_local[:3]
        out[3:] = R @ J_local[3:]
        return out


#: The class that defaults below the facade build when no arm is given to copy (:func:`user_class`).
_USER_CLASS: list[type[Arm]] = []


def register_user_class(cls: type[Arm]) -> None:
    """Make ``cls`` the class of the arms built where no caller's arm gives one (``SimulatedArm.create()``,
    ``load_model``): :mod:`kr16kin.robot` registers :class:`kr16kin.Robot` when it is imported."""
    _USER_CLASS[:] = [cls]


def user_class() -> type[Arm]:
    """The class of a new arm where no caller's arm gives one: :class:`kr16kin.Robot` once
    :mod:`kr16kin.robot` is imported (``from kr16kin import Robot`` does), else :class:`Arm`."""
    return _USER_CLASS[0] if _USER_CLASS else Arm


def _rebuild(cls: type[A], xml: str, path: Path | None, base: str, tip: str, tool: NDArray[np.float64],
             package_dirs: list[str], collision_meshes: Literal["hull", "exact"] = "hull") -> A:
    return cls(xml, path=path, base=base, tip=tip, tool=tool, package_dirs=package_dirs,
                 collision_meshes=collision_meshes)
