"""The common IK interface: :class:`IKSolver`, :class:`IKResult`, :class:`Branch`.

Every solver (closed form, numeric, Bees Algorithm, a third party's) returns the same
:class:`IKResult`, built with :func:`make_result` so that residuals, limit flags,
singularity flags and branch labels are computed the same way for all of them.

Branch labels (one rule for every solver and every arm: :func:`label_branches`, and the
closed-form kernels, both compile down to :func:`kr16kin.ik.chain_kernels.label_code`):

* shoulder ``front``/``back``: the wrist point (where axis 5 passes nearest axis 4: the wrist
  centre of an OPW arm, wherever the URDF puts joint 5's origin) lies in front of or behind
  the A1 axis, "front" being the side the wrist is on at q = 0. KUKA Status bit 0
  is 1 for ``back`` (overhead area).
* elbow ``up``/``down``: ``wrap(A3 - phi) >= 0`` or ``< 0`` (wrapped to (-pi, pi]), phi being
  the A3 angle at which A2, A3 and the wrist point are collinear (-2.99 deg on the KR 16-2).
  KUKA Status bit 1 is 1 for ``up``.
* wrist ``noflip``/``flip``: ``wrap(A5) > 0`` or ``<= 0``. KUKA Status bit 2 is 1 for ``flip``.
* KUKA Turn: bit i-1 is 1 when joint i is negative.

Ties: a value within ``TOL.label_tie`` (1e-7 rad or m) of a boundary (A3 at the stretched or
folded arm, A5 = 0, the wrist point on the A1 axis) is a tie, broken the same way by every
solver: ``front``, ``up``, ``flip``. There the two branches meet (a double root or a
continuum of solutions): configurations closer than this to the boundary are, to the
solvers' accuracy, on it, and two solutions that differ by rounding or by a numeric solver's
convergence get the same label.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Iterator, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..joints import wrap
from ..poses import rotation_angle
from ..tolerances import ORIENTATION_TOL, POSITION_TOL, TOL
from .deferred import IN_INFO, Deferrable, Deferred, Pending
from .label_geometry import _GEOMETRY as _GEOMETRY  # re-exported: the labelling constants, weak on the robot
from .label_geometry import _geometry

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = [
    "Branch",
    "IKSolution",
    "IKResult",
    "IKSolver",
    "make_result",
    "label_branches",
    "elbow_angle",
    "wrist_points",
    "wrap_angle",
    "POSITION_TOL",
    "ORIENTATION_TOL",
    "BatchIKResult",
    "batch_arrays",
    "RAW_BRANCHES",
    "SCENE",
    "VALIDATES_TARGET",
    "Deferred",
    "IN_INFO",
    "Pending",
]

_new, _setattr = object.__new__, object.__setattr__  # for IKResult._unchecked

#: Angles wrapped to (-pi, pi] (:func:`kr16kin.joints.wrap`, under its historical name here).
wrap_angle = wrap


@dataclass(frozen=True)
class Branch:
    """Which of the 8 geometric solution families a configuration belongs to."""

    shoulder: Literal["front", "back"]
    elbow: Literal["up", "down"]
    wrist: Literal["noflip", "flip"]
    status: int  # KUKA S, 0..7
    turn: int  # KUKA T, 0..63

    @property
    def index(self) -> int:
        """0..7: shoulder back (4) + elbow down (2) + wrist flip (1); same for every solver."""
        return 4 * (self.shoulder == "back") + 2 * (self.elbow == "down") + (self.wrist == "flip")

    @property
    def name(self) -> str:
        return f"{self.shoulder}/{self.elbow}/{self.wrist}"

    def __str__(self) -> str:
        return f"{self.name} S={self.status} (B{self.status:03b}) T={self.turn} (B{self.turn:06b})"


def elbow_angle(robot: Arm) -> float:
    """The A3 angle [rad] at which the arm is stretched: the wrist point (where axis 5 passes
    nearest axis 4), seen along the A3 axis, lies on the line from joint 2 through joint 3. It separates elbow
    ``up`` from ``down`` in :func:`label_branches`; at this angle + pi the arm is folded.
    Both are elbow singularities."""
    return _geometry(robot).phi


_BRANCHES: dict[tuple[int, int], Branch] = {}


def _branch(status: int, turn: int) -> Branch:
    """The (immutable, shared) Branch of a KUKA status/turn pair; status encodes the three labels."""
    b = _BRANCHES.get((status, turn))
    if b is None:
        b = _BRANCHES[(status, turn)] = Branch("back" if status & 1 else "front", "up" if status & 2 else "down",
                                               "flip" if status & 4 else "noflip", status, turn)
    return b


#: Every :class:`Branch`, at index ``64 * status + turn`` (status 0..7, turn 0..63).
BRANCH_TABLE: tuple[Branch, ...] = tuple(_branch(c >> 6, c & 63) for c in range(512))


def wrist_points(robot: Arm, Q: ArrayLike) -> NDArray[np.float64]:
    """The wrist point (where axis 5 passes nearest axis 4) in joint-1 coordinates, ``(K, 3)``,
    vectorised over the robot's joint table (mimic joints included)."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    t = robot.joint_table
    i, j = int(t.independent[0]), int(t.independent[3])
    A, W = t.angles(Q), t.rodrigues
    v = np.broadcast_to(_geometry(robot).wrist, (len(Q), 3))
    for r in range(j, i, -1):  # rows j .. i + 1: v := p_r + R_r(angle) v
        s, c = np.sin(A[:, r])[:, None], np.cos(A[:, r])[:, None]
        v = W[r, :, 9] + v @ W[r, :, 0:3].T + s * (v @ W[r, :, 3:6].T) + c * (v @ W[r, :, 6:9].T)
    return v


def _label_codes(robot: Arm, Q: NDArray[np.float64]) -> NDArray[np.int64]:
    """:func:`kr16kin.ik.chain_kernels.label_code` in numpy (chains with mimic joints, which the
    compiled chain does not hold): the same comparisons on the same quantities."""
    g, tie = _geometry(robot), TOL.label_tie
    back = wrist_points(robot, Q) @ g.forward < -tie
    d = wrap(Q[:, 2] - g.phi)
    up = (d >= -tie) | (d <= -np.pi + tie)
    flip = wrap(Q[:, 4]) <= tie
    status = back.astype(np.int64) | (up.astype(np.int64) << 1) | (flip.astype(np.int64) << 2)
    return 64 * status + (Q < 0) @ (1 << np.arange(6))


def label_branches(robot: Arm, Q: ArrayLike) -> list[Branch]:
    """The :class:`Branch` of every configuration in ``Q`` (``(K, 6)``), same rule for every solver
    (the module docstring; compiled, the function the closed-form kernels use)."""
    from .chain_kernels import chain_constants, labels

    Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
    if len(Q) == 0:
        return []
    if Q.shape[1] != 6:
        raise InputError(f"Q must have shape (K, 6), got {Q.shape}")
    if robot.joint_table.has_mimic:
        codes = _label_codes(robot, Q)
    else:
        codes = np.empty(len(Q), np.int64)
        labels(chain_constants(robot), Q, codes)
    return list(map(BRANCH_TABLE.__getitem__, codes.tolist()))


@dataclass(frozen=True)
class IKSolution:
    """One solution of an :class:`IKResult`, as returned by ``result[i]`` and ``result.nearest(q)``."""

    q: NDArray[np.float64]
    branch: Branch
    position_residual: float  # [m]
    orientation_residual: float  # [rad]
    within_limits: bool
    singular: bool
    collision: tuple[str, str] | None = None  # first colliding pair, when checked (see IKResult.collisions)


@dataclass(frozen=True)
class IKResult:
    """What every IK solver returns.

    Attributes:
        solutions: ``(K, 6)`` joint configurations [rad] (K may be 0).
        branches: the :class:`Branch` of each solution.
        position_residuals: ``(K,)`` distance [m] between FK of each solution and the target.
        orientation_residuals: ``(K,)`` rotation angle [rad] between them.
        within_limits: ``(K,)`` bool, each solution inside the joint limits.
        singular: ``(K,)`` bool, each solution at (or within tolerance of) a singularity.
        success: at least one solution reproduces the target within the solver's tolerance.
        message: why K == 0 or why ``success`` is False; ``""`` otherwise.
        solver: the solver's registered name.
        time_s: wall time of the solve [s].
        target: the 4x4 target pose.
        info: solver-specific facts (iterations, evaluations, ``polished``, ...).
        collisions: ``None`` when collisions were not checked (no ``scene=``); else one entry per
            solution, ``None`` (free) or the first colliding pair's names, e.g. ``("link_3", "table")``
            (:func:`kr16kin.ik.registry.with_collisions`).
    """

    solutions: NDArray[np.float64]
    branches: tuple[Branch, ...]
    position_residuals: NDArray[np.float64]
    orientation_residuals: NDArray[np.float64]
    within_limits: NDArray[np.bool_]
    singular: NDArray[np.bool_]
    success: bool
    message: str
    solver: str
    time_s: float
    target: NDArray[np.float64]
    info: dict[str, Any] = field(default_factory=dict)
    collisions: tuple[tuple[str, str] | None, ...] | None = None

    @classmethod
    def _unchecked(cls, solutions: Any, branches: Any, position_residuals: Any, orientation_residuals: Any,
                   within_limits: Any, singular: Any, success: bool, message: str | Deferred, solver: str, time_s: float,
                   target: Any, info: Any) -> IKResult:
        """Build from the field values in order, bypassing the frozen dataclass ``__init__``
        (one ``object.__setattr__`` per field: ~1 us, a tenth of a closed-form solve). ``message``
        may be a :class:`Deferred` (computed on first read: an unreachable pose's reason), and any
        of ``branches`` .. ``singular``, ``message``, ``target`` and ``info`` a :class:`Pending` (made on
        first read: a compiled solver's packed output); ``solutions`` is always the array."""
        obj = _new(cls)
        _setattr(obj, "__dict__", {
            "solutions": solutions, "branches": branches, "position_residuals": position_residuals,
            "orientation_residuals": orientation_residuals, "within_limits": within_limits, "singular": singular,
            "success": success, "message": message, "solver": solver, "time_s": time_s, "target": target,
            "info": info, "collisions": None})
        return obj

    def __getstate__(self) -> dict[str, Any]:
        """Every field made (pickling and copying see values, never a :class:`Pending`)."""
        return {k: getattr(self, k) for k in self.__dict__}

    def __len__(self) -> int:
        return len(self.solutions)

    @property
    def continuum(self) -> Any:
        """The :class:`kr16kin.ik.continuum.Continuum` when the arm has a continuum of solutions at every
        pose (the solutions are then its documented sample: :mod:`kr16kin.ik.continuum`), else None."""
        return self.info.get("continuum")

    @property
    def free_joints(self) -> tuple[str, ...]:
        """Names of the joints that move along the continuum of solutions (empty when there is none)."""
        c = self.info.get("continuum")
        return () if c is None else c.free_joints

    def __getitem__(self, i: int) -> IKSolution:
        return IKSolution(self.solutions[i].copy(), self.branches[i], float(self.position_residuals[i]),
                          float(self.orientation_residuals[i]), bool(self.within_limits[i]), bool(self.singular[i]),
                          None if self.collisions is None else self.collisions[i])

    def __iter__(self) -> Iterator[IKSolution]:
        Q, br, pos, ori = self.solutions, self.branches, self.position_residuals, self.orientation_residuals
        lim, sing, col = self.within_limits, self.singular, self.collisions
        return (IKSolution(Q[i].copy(), br[i], float(pos[i]), float(ori[i]), bool(lim[i]), bool(sing[i]),
                           None if col is None else col[i]) for i in range(len(Q)))

    def select(self, mask: ArrayLike) -> IKResult:
        """A result keeping the solutions where ``mask`` is True (or at the given indices)."""
        idx = np.arange(len(self))[np.asarray(mask)] if len(self) else np.zeros(0, int)
        return IKResult(self.solutions[idx], tuple(self.branches[i] for i in idx), self.position_residuals[idx],
                        self.orientation_residuals[idx], self.within_limits[idx], self.singular[idx],
                        self.success, self.message, self.solver, self.time_s, self.target, dict(self.info),
                        None if self.collisions is None else tuple(self.collisions[i] for i in idx))

    def distances(self, q: ArrayLike) -> NDArray[np.float64]:
        """Euclidean joint-space distance [rad] of each solution to ``q`` (windings count)."""
        qv = np.asarray(q, dtype=float)
        if qv.shape != (self.solutions.shape[1] if self.solutions.ndim == 2 else 6,):
            raise InputError(f"q must have shape ({self.solutions.shape[1]},), got {qv.shape}")
        return np.linalg.norm(self.solutions - qv, axis=1)

    def sorted_by(self, q_seed: ArrayLike) -> IKResult:
        """The same result with solutions sorted by distance to ``q_seed``, nearest first."""
        if len(self) == 0:
            return self
        return self.select(np.argsort(self.distances(q_seed), kind="stable"))

    def nearest(self, q: ArrayLike) -> IKSolution | None:
        """The solution nearest to ``q`` in joint space, or None when there is none."""
        if len(self) == 0:
            return None
        return self[int(np.argmin(self.distances(q)))]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (angles in rad, residuals in m and rad)."""
        return {
            "solver": self.solver,
            "success": self.success,
            "message": self.message,
            "time_s": self.time_s,
            "solutions": [
                {"q": s.q.tolist(), "branch": s.branch.name, "status": s.branch.status, "turn": s.branch.turn,
                 "position_residual": s.position_residual, "orientation_residual": s.orientation_residual,
                 "within_limits": s.within_limits, "singular": s.singular,
                 **({} if self.collisions is None else {"collision": list(s.collision) if s.collision else None})}
                for s in self
            ],
            "info": {k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool, type(None)))},
        }


#: The fields a solver may defer (after @dataclass: these fields have no default to keep). ``solutions``
#: is not one: it is read on almost every result, and a plain field reads in a tenth of the time.
DEFERRABLE = ("branches", "position_residuals", "orientation_residuals", "within_limits", "singular",
              "message", "target", "info")
for _name in DEFERRABLE:
    setattr(IKResult, _name, Deferrable(_name))


#: Solver capability (:func:`kr16kin.ik.registry.capabilities`): ``solve(T, limits=False)`` returns the raw
#: geometric branches, flagged ``within_limits`` instead of dropped.
RAW_BRANCHES = "raw_branches"
#: Solver capability: ``solve(T, scene=...)`` takes the scene of a collision query (:func:`kr16kin.ik.registry.solve`
#: passes it on).
SCENE = "scene"
#: Solver capability: ``solve_target(target, limits)`` takes the target as the caller gave it and validates it
#: itself, exactly as :func:`kr16kin.poses.as_pose` (the same errors, the same projection), then solves as
#: ``solve(T, limits=limits)`` (:func:`kr16kin.ik.registry.solve_pose` calls it: one Python frame less per call).
VALIDATES_TARGET = "validates_target"


@runtime_checkable
class IKSolver(Protocol):
    """What a solver registered under the entry-point group ``kr16kin.ik_solvers`` provides.

    A solver class is constructed once per robot (``Solver(robot)``, which may raise
    :class:`kr16kin.errors.KinematicsError` if the arm does not suit it) and then asked
    ``solve(T, q_seed=..., **options)`` for 4x4 validated targets ``T``.
    """

    name: ClassVar[str]

    def __init__(self, robot: Arm) -> None: ...

    def solve(self, target: NDArray[np.float64], *, q_seed: NDArray[np.float64] | None = None,
              **options: Any) -> IKResult: ...


def make_result(
    robot: Arm,
    target: NDArray[np.float64],
    solutions: ArrayLike,
    *,
    solver: str,
    t_start: float,
    message: str = "",
    singular: ArrayLike | None = None,
    position_tol: float = POSITION_TOL,
    orientation_tol: float = ORIENTATION_TOL,
    info: dict[str, Any] | None = None,
    branches: list[Branch] | None = None,
    position_offsets: ArrayLike | None = None,
) -> IKResult:
    """Build an :class:`IKResult`, measuring each solution's residuals by FK.

    ``success`` is True when at least one solution is within both tolerances. ``singular``
    defaults to the smallest singular value of the Jacobian being under 1e-6.
    ``position_offsets`` ``(K, 3)`` [m], if given, is added to each solution's FK position
    before its residual is measured (an error model's predicted TCP error).
    """
    Q = np.asarray(solutions, dtype=float).reshape(-1, robot.dof)
    target = np.asarray(target, dtype=float)
    if len(Q):
        T = _fk_small(robot, Q) if len(Q) <= _SMALL_BATCH else robot.fk_batch(Q)
        p = T[:, :3, 3] if position_offsets is None else T[:, :3, 3] + np.reshape(position_offsets, (len(Q), 3))
        pos = np.linalg.norm(p - target[:3, 3], axis=1)
        ori = rotation_angle(T[:, :3, :3], target[:3, :3])
        g = _geometry(robot)
        lim = np.all((Q >= g.lower - 1e-12) & (Q <= g.upper + 1e-12), axis=1)
        if singular is None:
            sing = np.array([np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] < 1e-6 for q in Q])
        else:
            sing = np.asarray(singular, dtype=bool).reshape(len(Q))
        br = tuple(branches) if branches is not None else tuple(label_branches(robot, Q))
    else:
        pos = ori = np.zeros(0)
        lim = sing = np.zeros(0, bool)
        br = ()
    ok = (pos <= position_tol) & (ori <= orientation_tol)
    success = bool(ok.any())
    if not success and not message:
        message = ("no solution" if len(Q) == 0 else
                   f"best residual {pos.min():.3g} m / {ori.min():.3g} rad exceeds tolerance "
                   f"{position_tol:g} m / {orientation_tol:g} rad")
    return IKResult(Q, br, pos, ori, lim, sing, success, message, solver, time.perf_counter() - t_start,
                    target, dict(info or {}))


#: Up to this many configurations, residual FK goes through Pinocchio one by one (less overhead).
_SMALL_BATCH = 64


def _fk_small(robot: Arm, Q: NDArray[np.float64]) -> NDArray[np.float64]:
    """TCP poses of a few configurations through Pinocchio (same frames as ``robot.fk``)."""
    return robot.fk_pinocchio(Q)


@dataclass(frozen=True)
class BatchIKResult:
    """Closed-form IK of ``N`` targets, all 8 geometric branches in a fixed order.

    Attributes:
        solutions: ``(N, 8, 6)`` [rad]; NaN where a branch does not exist or does not reproduce
            its target; each branch moved to an in-limit representative (``q + 2 pi k``) where
            one exists (with ``limits=True``).
        valid: ``(N, 8)`` the branch exists and reproduces its target within ``TOL.position``
            and ``TOL.orientation`` (measured in the compiled kernel).
        within_limits: ``(N, 8)`` valid and inside the joint limits.
        singular: ``(N, 8)`` within ``TOL.singular`` of a wrist, shoulder or elbow singularity.
        position_residuals: ``(N, 8)`` [m] TCP position error of each existing branch (NaN: none).
        orientation_residuals: ``(N, 8)`` [rad] TCP rotation error of each existing branch.
        found: ``(N,)`` how many solutions the solver found per target before filling the slots
            (the general solver and continuum arms; None: the closed forms, one per slot); more
            than the slots is a truncation, which :attr:`truncated` flags (never silent).
        continuum: the :class:`kr16kin.ik.continuum.Continuum` of an arm with a continuum of
            solutions at every pose (the slots then hold its documented sample), else None.
    """

    solutions: NDArray[np.float64]
    valid: NDArray[np.bool_]
    within_limits: NDArray[np.bool_]
    singular: NDArray[np.bool_]
    position_residuals: NDArray[np.float64]
    orientation_residuals: NDArray[np.float64]
    # not dataclass fields (code slicing a result field by field keeps working): set by with_found
    found: ClassVar[NDArray[np.int64] | None] = None
    continuum: ClassVar[Any] = None

    @classmethod
    def _unchecked(cls, arrays: tuple[NDArray, ...]) -> BatchIKResult:
        """From :func:`batch_arrays`' six arrays, bypassing the frozen ``__init__`` (six ``object.__setattr__``: 1 us)."""
        obj = _new(cls)
        d = obj.__dict__
        d["solutions"], d["valid"], d["within_limits"], d["singular"], d["position_residuals"], d["orientation_residuals"] = arrays
        return obj

    def __len__(self) -> int:
        return len(self.solutions)

    @property
    def truncated(self) -> NDArray[np.bool_]:
        """``(N,)`` the solver found more solutions for the target than the result has slots."""
        return np.zeros(len(self.solutions), bool) if self.found is None else self.found > self.solutions.shape[1]

    @property
    def counts(self) -> NDArray[np.int_]:
        """``(N,)`` number of valid in-limit branches per target."""
        return self.within_limits.sum(1)


def with_found(arrays: tuple[NDArray, ...], out: BatchIKResult | None, found: NDArray[np.int64],
               continuum: Any = None) -> BatchIKResult:
    """The :class:`BatchIKResult` of a batch solve's six ``arrays`` (those of ``out`` when given) with
    the per-target solution counts ``found`` (and the arm's ``continuum``); ``out`` itself when given."""
    out = BatchIKResult._unchecked(arrays) if out is None else out
    _setattr(out, "found", found)
    _setattr(out, "continuum", continuum)
    return out


def batch_arrays(out: object, n: int, slots: int, targets: NDArray[np.float64]) -> tuple[NDArray, ...]:
    """The six arrays a batch solve of ``n`` targets in ``slots`` slots writes, in
    :class:`BatchIKResult`'s order: fresh ones when ``out`` is None, else those of ``out``,
    checked: a :class:`BatchIKResult` with arrays of exactly these shapes and dtypes,
    C-contiguous, writeable, sharing memory neither with ``targets`` nor with each other.

    Raises:
        InputError: naming what does not fit and what was expected.
    """
    if out is None:  # three allocations, not six: the masks and the residuals each share one
        masks, res = np.empty((3, n, slots), bool), np.empty((2, n, slots))
        return np.empty((n, slots, 6)), masks[0], masks[1], masks[2], res[0], res[1]
    if not isinstance(out, BatchIKResult):
        raise InputError(f"out is a {type(out).__name__}; expected a BatchIKResult "
                         f"(the result of a batch solve of {n} targets by the same solver)")
    want = (("solutions", (n, slots, 6), np.float64), ("valid", (n, slots), np.bool_),
            ("within_limits", (n, slots), np.bool_), ("singular", (n, slots), np.bool_),
            ("position_residuals", (n, slots), np.float64), ("orientation_residuals", (n, slots), np.float64))
    arrays = []
    for name, shape, dtype in want:
        a = getattr(out, name)
        if not isinstance(a, np.ndarray) or a.shape != shape or a.dtype != dtype:
            got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise InputError(f"out.{name} is {got}; expected {np.dtype(dtype)} {shape} "
                             f"(the result of a batch solve of {n} targets by the same solver)")
        if not (a.flags.c_contiguous and a.flags.writeable):
            raise InputError(f"out.{name} must be a C-contiguous, writeable array")
        if np.may_share_memory(a, targets):
            raise InputError(f"out.{name} shares memory with the targets")
        for other, b in zip(want, arrays):
            if np.may_share_memory(a, b):
                raise InputError(f"out.{name} shares memory with out.{other[0]}")
        arrays.append(a)
    return tuple(arrays)
