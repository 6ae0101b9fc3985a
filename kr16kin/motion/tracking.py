"""IK along a path: one continuous joint trajectory per branch, and a single-branch reference.

The paper (Section 7) solves IK at 21 accuracy points and keeps the 8 answers of every
point apart by "state" (branch); ADAMS, driving the flange along the path, gives one of them.
Here:

* :func:`track_path` asks any registered solver (``robot.ik(T, solver=name, **options)``,
  known only through the registry) for every solution at every accuracy point and assembles
  one trajectory per branch index 0..7 (:class:`kr16kin.ik.Branch`). Among the solutions of a
  branch it keeps the one nearest in joint space to the branch's previous point, after
  *unwinding*: each joint whose range exceeds one turn (A4, A6: +-350 deg) is shifted by the
  multiple of 2 pi nearest to its previous value that stays inside the limits, so A4/A6 never
  jump by 2 pi. The first point takes the winding nearest to ``q_start`` (default: the middle
  of the joint ranges). A point where a branch has no solution is *infeasible* and reported
  with its reason (no IK solution / branch absent / outside joint limits, naming the joint /
  singular / residual above tolerance / collision with the scene or itself, naming the pair;
  :class:`Infeasible`) - never skipped silently; a solver declaring the ``raw_branches``
  capability (the closed form; :func:`kr16kin.ik.registry.capabilities`) is asked for its raw
  branches (``limits=False``) so that
  the joint limits are applied here, by winding, and a violated limit is told apart from an
  absent branch; a step larger than ``step_bound``
  between consecutive feasible points is reported as a jump.
* :func:`reference_track` is the "like ADAMS" reference: continuation of one branch from a
  start configuration in small Cartesian steps (default 5 mm), each solved by the numeric
  solver seeded with the previous answer. It follows whatever branch continuity leads to.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..ik.registry import RAW_BRANCHES, capabilities, solve, solver_for
from ..ik.result import IKResult, label_branches
from ..joints import TWO_PI as _TWO_PI
from ..joints import check_q, nearest_winding, turns
from ..poses import as_poses
from .paths import CartesianPath

if TYPE_CHECKING:
    from ..chain.model import Arm
    from ..cell.scene import Scene

__all__ = ["BranchTrack", "Tracking", "ReferenceTrack", "Infeasible", "track_path", "reference_track", "unwind",
           "DEFAULT_STEP_BOUND", "N_BRANCHES"]

N_BRANCHES = 8
_WIND_TOL = 1e-9  # [rad] a joint this far outside a limit still counts as at it
#: Largest joint step [rad] (max over joints) between consecutive accuracy points counted as continuous.
DEFAULT_STEP_BOUND = 0.5


class Infeasible(str, Enum):
    """Why a branch has no configuration at an accuracy point (the start of each ``BranchTrack.reasons`` entry)."""

    NO_SOLUTION = "no IK solution"
    ABSENT = "branch absent at this pose"
    RESIDUAL = "residual above tolerance"
    SINGULAR = "singular"
    LIMITS = "outside joint limits"
    COLLISION = "collision"
    LOST = "track lost"


@dataclass(frozen=True)
class BranchTrack:
    """The joint trajectory of one branch at the accuracy points.

    Attributes:
        index, name: the branch (0..7, ``"front/up/noflip"``...); ``name`` may be ``""`` if never found.
        q: ``(P, 6)`` [rad], NaN rows at infeasible points.
        feasible: ``(P,)`` bool.
        reasons: ``(P,)`` why each infeasible point is infeasible (``""`` when feasible).
        causes: ``(P,)`` the same as :class:`Infeasible` values (None when feasible), to compare.
        steps: ``(P,)`` max-over-joints |q_k - q_prev| [rad] to the previous feasible point (0 at the first).
        jumps: indices whose step exceeds ``step_bound``.
        step_bound: [rad].
    """

    index: int
    name: str
    q: NDArray[np.float64]
    feasible: NDArray[np.bool_]
    reasons: tuple[str, ...]
    steps: NDArray[np.float64]
    jumps: tuple[int, ...]
    step_bound: float
    causes: tuple[Infeasible | None, ...] = ()

    @property
    def n_feasible(self) -> int:
        return int(self.feasible.sum())

    @property
    def complete(self) -> bool:
        """Every point feasible and no jump."""
        return bool(self.feasible.all()) and not self.jumps

    @property
    def continuous(self) -> bool:
        return not self.jumps

    @property
    def max_step(self) -> float:
        return float(self.steps.max()) if len(self.steps) else 0.0

    def runs(self) -> list[tuple[int, int]]:
        """Maximal runs ``(first, last)`` (inclusive) of consecutive feasible points without a jump."""
        out: list[tuple[int, int]] = []
        start = None
        for k, ok in enumerate(self.feasible):
            if ok and start is not None and k in self.jumps:
                out.append((start, k - 1))
                start = k
            elif ok and start is None:
                start = k
            elif not ok and start is not None:
                out.append((start, k - 1))
                start = None
        if start is not None:
            out.append((start, len(self.feasible) - 1))
        return out

    def longest_run(self) -> tuple[int, int] | None:
        r = self.runs()
        return max(r, key=lambda ab: (ab[1] - ab[0], -ab[0])) if r else None

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "name": self.name, "n_feasible": self.n_feasible, "complete": self.complete,
                "max_step_rad": self.max_step, "step_bound_rad": self.step_bound, "jumps": list(self.jumps),
                "runs": self.runs(),
                "infeasible": {int(k): r for k, r in enumerate(self.reasons) if r}}


@dataclass(frozen=True)
class Tracking:
    """:func:`track_path`'s result: ``branches[b]`` is the :class:`BranchTrack` of branch ``b``."""

    solver: str
    s: NDArray[np.float64]
    targets: NDArray[np.float64]
    branches: tuple[BranchTrack, ...]
    results: tuple[IKResult, ...]
    time_s: float
    info: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> list[dict[str, Any]]:
        return [b.to_dict() for b in self.branches]


def unwind(q: NDArray[np.float64], ref: NDArray[np.float64], lower: NDArray[np.float64],
           upper: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """``q`` with each joint shifted by a multiple of 2 pi to lie nearest ``ref`` within [lower, upper].

    Returns None when some joint has no in-limit representative (tolerance 1e-9 rad).
    :func:`kr16kin.joints.nearest_winding` with that tolerance.
    """
    return nearest_winding(q, ref, lower, upper, _WIND_TOL)


def _targets(path: CartesianPath | ArrayLike, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    if isinstance(path, CartesianPath):
        s = path.accuracy_params(n)
        return s, path.poses(s)
    T = as_poses(path, "targets")
    if len(T) < 2:
        raise InputError(f"a path needs at least 2 target poses, got {len(T)}")
    return np.linspace(0, 1, len(T)), T


@dataclass(frozen=True)
class _Candidates:
    """What :func:`_pick` needs of one point's result, computed once for all 8 branches."""

    Q: NDArray[np.float64]  # (K, 6) the solutions
    k_lo: NDArray[np.float64]  # (K, 6) least turn k keeping Q + 2 pi k inside the limits
    k_hi: NDArray[np.float64]  # (K, 6) largest such turn
    winds: list[bool]  # (K,) that range is not empty on every joint
    good: list[bool]  # (K,) within the residual tolerances
    singular: list[bool]  # (K,)
    by_branch: dict[int, list[int]]  # solution indices per branch index


def _candidates(robot: Arm, res: IKResult, position_tol: float, orientation_tol: float) -> _Candidates | None:
    """The :class:`_Candidates` of one point's result (None when there is no solution)."""
    if len(res) == 0:
        return None
    Q = res.solutions
    k_lo, k_hi = turns(Q, robot.lower, robot.upper, _WIND_TOL)
    good = (res.position_residuals <= position_tol) & (res.orientation_residuals <= orientation_tol)
    by_branch: dict[int, list[int]] = {}
    for i, br in enumerate(res.branches):
        by_branch.setdefault(br.index, []).append(i)
    return _Candidates(Q, k_lo, k_hi, np.all(k_lo <= k_hi, axis=1).tolist(), good.tolist(), res.singular.tolist(),
                       by_branch)


def _pick(robot: Arm, res: IKResult, cand: _Candidates | None, b: int, ref: NDArray[np.float64],
          skip_singular: bool) -> tuple[NDArray[np.float64] | None, Infeasible | None, str, str]:
    """Best solution of branch ``b`` for reference ``ref``: ``(q or None, cause, detail, branch name)``.

    ``cand``: :func:`_candidates` of ``res``; ``detail`` completes the cause's message.
    """
    if cand is None:
        return None, Infeasible.NO_SOLUTION, f" ({res.message or 'unreachable'})", ""
    idx = cand.by_branch.get(b)
    if not idx:
        return None, Infeasible.ABSENT, "", ""
    name = res.branches[idx[0]].name
    idx = [i for i in idx if cand.good[i]]
    if not idx:
        return None, Infeasible.RESIDUAL, "", name
    if skip_singular:
        idx = [i for i in idx if not cand.singular[i]]
        if not idx:
            return None, Infeasible.SINGULAR, "", name
    ok = [i for i in idx if cand.winds[i]]
    Q, k_lo, k_hi = cand.Q, cand.k_lo, cand.k_hi
    if not ok:
        bad = np.flatnonzero(k_lo[idx[0]] > k_hi[idx[0]])
        why = "; ".join(f"A{j + 1} = {np.degrees(Q[idx[0], j]):.1f} deg, limits [{np.degrees(robot.lower[j]):.0f}, "
                        f"{np.degrees(robot.upper[j]):.0f}]" for j in bad)
        return None, Infeasible.LIMITS, f" ({why})", name
    if res.collisions is not None:  # checked against a scene (robot.ik(..., scene=)): windings collide alike
        hit = [res.collisions[i] for i in ok if res.collisions[i] is not None]
        ok = [i for i in ok if res.collisions[i] is None]
        if not ok:
            return None, Infeasible.COLLISION, f": {hit[0][0]} vs {hit[0][1]}", name
    Qo = Q[ok]
    Qw = Qo + _TWO_PI * np.clip(np.round((ref - Qo) / _TWO_PI), k_lo[ok], k_hi[ok])
    return Qw[int(np.argmin(np.linalg.norm(Qw - ref, axis=1)))] if len(ok) > 1 else Qw[0], None, "", name


def track_path(robot: Arm, path: CartesianPath | ArrayLike, n: int = 21, *, solver: str = "analytic",
               q_start: ArrayLike | None = None, step_bound: float = DEFAULT_STEP_BOUND,
               position_tol: float = 1e-6, orientation_tol: float = 1e-6, skip_singular: bool = True,
               on_point: Callable[[int, int], None] | None = None, scene: Scene | None = None,
               clearance: float = 0.0, **options: Any) -> Tracking:
    """IK of every branch at the ``n`` accuracy points of ``path``, one trajectory per branch.

    Args:
        robot: the arm.
        path: a :class:`kr16kin.motion.paths.CartesianPath`, or ``(P, 4, 4)`` target poses (then ``n`` is unused).
        n: number of accuracy points (>= 2).
        solver: a registered IK solver name; ``options`` go to it (e.g. ``all_branches=True``).
        q_start: configuration the first point's winding is chosen nearest to (default: mid-range).
        step_bound: [rad] largest continuous step (max over joints) between accuracy points.
        position_tol, orientation_tol: [m], [rad] a solution must reproduce its target to these.
        skip_singular: treat solutions flagged singular as infeasible.
        on_point: called as ``on_point(k, P)`` after the IK of point ``k`` of ``P`` (progress display).
        scene: a :class:`kr16kin.cell.scene.Scene`: a branch colliding with it or with itself at a point
            is infeasible there, reason ``"collision: link_4 vs pillar"`` (robot.ik flags, see
            :func:`kr16kin.ik.registry.with_collisions`).
        clearance: [m] with ``scene``: closer than this to an obstacle or to itself counts as colliding.

    Returns:
        A :class:`Tracking`; infeasible points carry their reason in each :class:`BranchTrack`.

    Raises:
        InputError: ``n < 2``, malformed targets, a bad ``q_start`` or bound.
        UnknownSolverError: ``solver`` is not registered.
    """
    if not step_bound > 0:
        raise InputError(f"step_bound must be > 0 rad, got {step_bound!r}")
    s, T = _targets(path, n)
    mid = 0.5 * (robot.lower + robot.upper)
    start = mid if q_start is None else check_q(q_start, robot.dof, "q_start")
    if start.ndim != 1:
        raise InputError(f"q_start must have shape ({robot.dof},), got {start.shape}")
    t0 = time.perf_counter()
    if "limits" not in options and RAW_BRANCHES in capabilities(solver_for(robot, solver)):
        options["limits"] = False  # raw branches: a branch outside the limits is named as such, not "absent"
    if scene is not None:
        options["scene"] = scene
        options["clearance"] = clearance
    res_list = []
    for k, Tk in enumerate(T):
        res_list.append(solve(robot, Tk, solver, **options))
        if on_point is not None:
            on_point(k, len(T))
    results = tuple(res_list)
    cands = [_candidates(robot, r, position_tol, orientation_tol) for r in results]
    P = len(T)
    tracks = []
    for b in range(N_BRANCHES):
        Q = np.full((P, robot.dof), np.nan)
        feas = np.zeros(P, bool)
        reasons, causes, steps, jumps, name = [], [], np.zeros(P), [], ""
        ref = start
        seen = False
        for k, res in enumerate(results):
            q, cause, detail, nm = _pick(robot, res, cands[k], b, ref, skip_singular)
            if cause is Infeasible.RESIDUAL:
                detail = f" ({position_tol:g} m / {orientation_tol:g} rad)"
            name = name or nm
            reasons.append("" if cause is None else cause.value + detail)
            causes.append(cause)
            if q is None:
                continue
            Q[k], feas[k] = q, True
            if seen:
                steps[k] = float(np.max(np.abs(q - ref)))
                if steps[k] > step_bound:
                    jumps.append(k)
            ref, seen = q, True
        name = name or _branch_name(b)
        tracks.append(BranchTrack(b, name, Q, feas, tuple(reasons), steps, tuple(jumps), float(step_bound),
                                  tuple(causes)))
    return Tracking(solver, s, T, tuple(tracks), results, time.perf_counter() - t0)


def _branch_name(b: int) -> str:
    return f"{'back' if b & 4 else 'front'}/{'down' if b & 2 else 'up'}/{'flip' if b & 1 else 'noflip'}"


@dataclass(frozen=True)
class ReferenceTrack:
    """:func:`reference_track`'s result.

    Attributes:
        track: the :class:`BranchTrack` at the accuracy points (index/name of the start's branch).
        s_dense, q_dense: every continuation step's parameter ``(K,)`` and configuration ``(K, 6)``
            (NaN after the track was lost).
        lost_at: parameter ``s`` where the continuation failed, or None.
        message: why it was lost (``""`` otherwise).
        time_s: wall time [s].
    """

    track: BranchTrack
    s_dense: NDArray[np.float64]
    q_dense: NDArray[np.float64]
    lost_at: float | None
    message: str
    time_s: float


def reference_track(robot: Arm, path: CartesianPath, q_start: ArrayLike, n: int = 21, *, step: float = 0.005,
                    solver: str = "numeric", step_bound: float = DEFAULT_STEP_BOUND, position_tol: float = 1e-6,
                    orientation_tol: float = 1e-6, **options: Any) -> ReferenceTrack:
    """Continuation of one branch along ``path`` from ``q_start`` in Cartesian steps of ``step`` [m].

    Every step is solved by ``solver`` seeded with the previous configuration (nearest solution
    kept, windings unwound); the accuracy points are among the steps. If a step fails (no solution
    within tolerance, or a joint step above ``step_bound``), the track is lost from there on.

    Raises:
        InputError: ``n < 2``, ``step <= 0``, or a bad ``q_start``.
    """
    q = check_q(q_start, robot.dof, "q_start")
    if q.ndim != 1:
        raise InputError(f"q_start must have shape ({robot.dof},), got {q.shape}")
    if not step > 0:
        raise InputError(f"step must be > 0 m, got {step!r}")
    s_acc = path.accuracy_params(n)
    m = max(int(np.ceil(path.length / step)), 1)
    s_dense = np.unique(np.concatenate([np.linspace(0, 1, m + 1), s_acc]))
    T = path.poses(s_dense)
    t0 = time.perf_counter()
    Qd = np.full((len(s_dense), robot.dof), np.nan)
    ref, lost, msg = q.copy(), None, ""
    for k, Tk in enumerate(T):
        res = solve(robot, Tk, solver, q_seed=ref, **options)
        ok = [i for i in range(len(res))
              if res.position_residuals[i] <= position_tol and res.orientation_residuals[i] <= orientation_tol]
        cands = [c for c in (unwind(res.solutions[i], ref, robot.lower, robot.upper) for i in ok) if c is not None]
        if not cands:
            lost, msg = float(s_dense[k]), f"no solution within tolerance ({res.message or 'residual/limits'})"
            break
        best = min(cands, key=lambda c: float(np.linalg.norm(c - ref)))
        if k and float(np.max(np.abs(best - ref))) > step_bound:
            lost, msg = float(s_dense[k]), f"joint step {np.max(np.abs(best - ref)):.3g} rad > {step_bound:g} rad"
            break
        Qd[k] = ref = best
    idx = np.searchsorted(s_dense, s_acc)
    Qa = Qd[idx]
    feas = np.all(np.isfinite(Qa), axis=1)
    steps = np.zeros(len(s_acc))
    fin = np.flatnonzero(feas)
    if len(fin) > 1:
        steps[fin[1:]] = np.max(np.abs(np.diff(Qa[fin], axis=0)), axis=1)
    br = label_branches(robot, q[None])[0]
    reasons = tuple("" if f else f"{Infeasible.LOST.value} at s = {lost:.4f}: {msg}" for f in feas)
    track = BranchTrack(br.index, br.name, Qa, feas, reasons, steps, (), float(step_bound),
                        tuple(None if f else Infeasible.LOST for f in feas))
    return ReferenceTrack(track, s_dense, Qd, lost, msg, time.perf_counter() - t0)
