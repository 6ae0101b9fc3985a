"""Bees Algorithm IK (``solver="bees"``): the KR 16 study's Section 6, made reliable.

IK is posed as minimisation over the joint-limit box, solved by the generic optimiser
:func:`kr16kin.optim.bees.minimize` (which knows nothing of robots); each iteration's whole
swarm goes through :meth:`kr16kin.Robot.fk_batch` in one call. Registered through the
``kr16kin.ik_solvers`` entry point exactly as a third-party solver would be.

Fitness (:func:`ik_fitness`), ``p``/``R`` the TCP pose of ``q``, ``p_d``/``R_d`` the target:

* ``objective="position"``: the paper's Eq. 31, ``|p - p_d|^2`` [m^2];
* ``objective="pose"`` (default): ``|p - p_d|^2 + (rho * theta)^2``, ``theta = |log3(R^T R_d)|``
  the rotation angle (the rotational part of the SE(3) log error) [rad] and ``rho`` =
  ``orientation_weight`` = :data:`ORIENTATION_WEIGHT` = 0.5 m/rad (a rotation error of 1 mrad
  weighs like 0.5 mm of position, about a third of the arm's reach per radian). The
  translational term is the plain position error rather than the log's ``v`` so that
  ``f <= min(tol_p, rho tol_o)^2`` guarantees both residual tolerances.

Collisions (``avoid_collisions=True``): the fitness of a configuration that collides with
itself or with ``scene`` (or comes closer than ``clearance`` [m]) is raised by
:data:`kr16kin.cell.collision.COLLISION_PENALTY` (1 m^2), so that the swarm searches the free
postures directly (the paper's reason for wanting every posture: obstacles); a solution
is accepted only if free (LM polish included). ``robot.ik(T, solver="bees", scene=cell,
avoid_collisions=True)`` passes the scene through.

Modes:

* default: one run of the BA, stopped when the fitness guarantees the tolerances
  (``position_tol``/``orientation_tol``, 1e-6 m / 1e-6 rad by default), on the evaluation
  budget or on the time limit. Unreachable or unsolved targets return the best
  configuration with ``success=False``, its residuals and a message.
* ``polish=True``: the BA stops at a coarse fitness (``polish_from``, 0.1, then 100x lower
  each time LM fails) and
  Levenberg-Marquardt (:class:`kr16kin.ik.numeric.LevenbergMarquardt`, Pinocchio Jacobians,
  SE(3) log error) finishes from the best site (then from the other final sites if needed);
  default tolerances 1e-10 m / 1e-10 rad. ``info["polished"]`` says so, so that pure-BA
  figures stay honest. A polished run that has not converged within ``_POLISH_RUN``
  (10 000) evaluations is stuck in a local minimum (typically a joint limit holding the
  arm a few millimetres off the target): the BA then restarts from fresh scouts (a new
  seed stream) while the evaluation and time budgets last; ``info["runs"]`` counts them.
* ``all_branches=True``: every distinct in-limit solution. Design: joints whose range
  exceeds 2 pi are folded into a 2 pi window (their other windings are added at the end,
  each ``q_i +- 2 pi`` inside the limits); the folded box is cut along the two branch
  boundaries that are box planes (elbow: ``q3 = phi``; wrist: ``q5 = 0``, see
  :func:`kr16kin.ik.result.label_branches`), and each of the (up to) four sub-boxes is searched
  by sequential niching (Beasley, Bull & Martin 1993): a BA run, then the found solution is
  penalised by a bump of radius ``niche_radius`` [rad] (only inside its own sub-box, so that
  the nearly coincident elbow-up/down pair of a stretched arm is still found) and the BA is run again, until a run
  does not converge within ``branch_evaluations`` (the sub-box holds nothing more) or
  ``max_runs`` runs. Solutions within 1e-6 rad of each other are merged; every solution is
  labelled by :func:`label_branches` through :func:`make_result`, like the analytical
  solver's. Polishing applies per solution when ``polish=True``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Literal

import numpy as np
from numpy.typing import NDArray

from ..cell.collision import collision_objective
from ..errors import InputError, check_flag
from ..joints import fold, unique, windings, wrapped_difference
from ..optim.bees import BeesParameters, minimize
from ..poses import rotation_angle
from .numeric import LevenbergMarquardt
from .result import SCENE, IKResult, elbow_angle, make_result

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["BeesSolver", "ik_fitness", "ORIENTATION_WEIGHT"]

Objective = Literal["pose", "position"]

_FOLD_MARGIN = 0.5  # [rad]
_LM_SITES = 6  # LM starts from the best point and up to this many final sites
_SAME = 1e-6  # [rad] found solutions closer than this (max over joints) are one
_POLISH_RUN = 10_000  # evaluations of one polished BA run before a restart (see the module docstring)

#: rho of the pose fitness [m/rad]: ``f = |dp|^2 + (rho theta)^2``.
ORIENTATION_WEIGHT = 0.5


@dataclass(frozen=True)
class _Run:
    """What every search of one :meth:`BeesSolver.solve` call shares (validated options, fitness, clock)."""

    T: NDArray[np.float64]  # the 4x4 base-frame target
    f: Callable[[NDArray[np.float64]], NDArray[np.float64]]  # the fitness
    objective: Objective
    params: BeesParameters
    f_done: float  # fitness that guarantees the tolerances
    polish: bool
    polish_from: float  # fitness at which BA first hands over to LM
    t0: float  # perf_counter() at the start [s]
    time_limit: float  # [s]
    ptol: float  # [m]
    otol: float  # [rad] (inf for objective="position")
    free: Callable[[NDArray[np.float64]], bool] | None = None  # accepts only collision-free q (avoid_collisions)
    M_d: Any = None  # the world-frame target as a pinocchio.SE3 (with polish)


@dataclass
class _Stats:
    """Counters of one search, as reported in ``IKResult.info``."""

    iterations: int = 0
    evaluations: int = 0
    history: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    lm_iterations: int = 0
    lm_starts: int = 0
    stop_reason: str = ""
    fitness: float = np.inf

    def as_info(self) -> dict[str, Any]:
        return {"iterations": self.iterations, "evaluations": self.evaluations, "history": self.history,
                "lm_iterations": self.lm_iterations, "lm_starts": self.lm_starts,
                "stop_reason": self.stop_reason, "fitness": self.fitness}


def ik_fitness(robot: Arm, target: NDArray[np.float64], objective: Objective = "pose",
               orientation_weight: float = ORIENTATION_WEIGHT):
    """The vectorised IK fitness ``f((P, 6)) -> (P,)`` of the 4x4 base-frame ``target``.

    Position: ``|p - p_d|^2`` (Eq. 31); pose: plus ``(rho theta)^2`` (see the module docstring).
    """
    T = np.asarray(target, dtype=float)
    p_d, R_d = T[:3, 3].copy(), T[:3, :3].copy()
    rho2 = float(orientation_weight) ** 2
    fk = robot.fk_batch

    def position(X: NDArray[np.float64]) -> NDArray[np.float64]:
        dp = fk(X)[:, :3, 3] - p_d
        return np.einsum("ni,ni->n", dp, dp)

    def pose(X: NDArray[np.float64]) -> NDArray[np.float64]:
        F = fk(X)
        dp = F[:, :3, 3] - p_d
        theta = rotation_angle(F[:, :3, :3], R_d)
        return np.einsum("ni,ni->n", dp, dp) + rho2 * theta * theta

    return position if objective == "position" else pose


def _number(name: str, v: Any, *, integer: bool = False, positive: bool = True, none: bool = False) -> None:
    if v is None and none:
        return
    ok = isinstance(v, (int, np.integer)) if integer else isinstance(v, (int, float, np.integer, np.floating))
    if isinstance(v, bool) or not ok or not np.isfinite(v) or (v <= 0 if positive else v < 0):
        what = ("a positive integer" if integer else "a positive number") + (" or None" if none else "")
        raise InputError(f"{name} must be {what}, got {v!r}")


class BeesSolver:
    """``solver="bees"``: the Bees Algorithm on the joint-limit box; see the module docstring.

    Options of :meth:`solve` (keyword-only):
        objective: ``"pose"`` (default) or ``"position"`` (the paper's; orientation ignored).
        orientation_weight: rho [m/rad] of the pose fitness (default 0.5).
        all_branches: find every distinct in-limit solution (default False: one solution).
        polish: finish with Levenberg-Marquardt (default False: pure BA).
        parameters: a preset name (``"default"``, ``"paper"``, ``"niching"``) or a
            :class:`kr16kin.optim.BeesParameters` (default: ``"default"``; ``"niching"`` with
            ``all_branches``).
        seed: seed of the BA (default 0; the same seed gives the same result).
        max_evaluations: fitness evaluations per BA run (default 400 000; all_branches: the
            per-run ``branch_evaluations`` applies, this caps the total).
        time_limit: wall-time budget [s] of the whole solve (default 5).
        position_tol, orientation_tol: success tolerances [m], [rad] (default 1e-6 for pure
            BA, 1e-10 with polish; orientation ignored for ``objective="position"``).
        polish_from: fitness at which BA first hands over to LM (default 0.1; then 100x lower
            each time LM fails, down to the pure-BA fitness).
        branch_evaluations: evaluation budget of one niching run (default 2000 with polish,
            60 000 without); niche_radius [rad] (default 0.5); max_runs successful runs per
            sub-box (default 4); retries: failed runs tolerated per sub-box (default 1).
        avoid_collisions: count collision in the fitness and accept only free solutions (default
            False); scene: the :class:`kr16kin.cell.scene.Scene` (None: self-collision only; passed
            on by ``robot.ik(..., scene=)``); clearance: [m] closer than this counts as colliding.
    """

    name = "bees"
    capabilities = frozenset({SCENE})  # solve(T, scene=...): the collision-free search (avoid_collisions)

    def __init__(self, robot: Arm) -> None:
        self.robot = robot
        self._lm = None

    @property
    def lm(self):
        if self._lm is None:
            self._lm = LevenbergMarquardt(self.robot)
        return self._lm

    # ------------------------------------------------------------------ public entry point

    def solve(
        self,
        target: NDArray[np.float64],
        *,
        q_seed: NDArray[np.float64] | None = None,
        objective: Objective = "pose",
        orientation_weight: float = ORIENTATION_WEIGHT,
        all_branches: bool = False,
        polish: bool = False,
        parameters: BeesParameters | str | None = None,
        seed: int = 0,
        max_evaluations: int = 400_000,
        time_limit: float = 5.0,
        position_tol: float | None = None,
        orientation_tol: float | None = None,
        polish_from: float = 0.1,
        branch_evaluations: int | None = None,
        niche_radius: float = 0.5,
        max_runs: int = 4,
        retries: int = 1,
        scene: Any = None,
        avoid_collisions: bool = False,
        clearance: float = 0.0,
    ) -> IKResult:
        """Solve IK for the 4x4 base-frame ``target``; see the class docstring for the options.

        Raises:
            InputError: an option of the wrong type or out of range, or an evaluation budget
                below what one BA run needs (the message names the minimum).
        """
        t0 = time.perf_counter()
        if objective not in ("pose", "position"):
            raise InputError(f"objective must be 'pose' or 'position', got {objective!r}")
        for flag, v in (("all_branches", all_branches), ("polish", polish), ("avoid_collisions", avoid_collisions)):
            check_flag(v, flag)
        _number("orientation_weight", orientation_weight)
        _number("max_evaluations", max_evaluations, integer=True)
        _number("time_limit", time_limit)
        _number("position_tol", position_tol, none=True)
        _number("orientation_tol", orientation_tol, none=True)
        _number("polish_from", polish_from)
        _number("branch_evaluations", branch_evaluations, integer=True, none=True)
        _number("niche_radius", niche_radius)
        _number("max_runs", max_runs, integer=True)
        _number("retries", retries, integer=True, positive=False)
        _number("clearance", clearance, positive=False)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed must be an integer >= 0, got {seed!r}")
        if parameters is None:
            parameters = "niching" if all_branches else "default"
        params = BeesParameters.preset(parameters) if isinstance(parameters, str) else parameters
        if not isinstance(params, BeesParameters):
            raise InputError(f"parameters must be a preset name or BeesParameters, got {type(parameters).__name__}")
        budget = (branch_evaluations or (2000 if polish else 60_000)) if all_branches else max_evaluations
        if budget < params.n_scouts:  # one scattering of the scouts: the least a BA run evaluates
            what = "branch_evaluations" if all_branches else "max_evaluations"
            raise InputError(f"{what} = {budget} is below the minimum {params.n_scouts} "
                             f"(one scattering of n_scouts = {params.n_scouts})")
        if all_branches and max_evaluations < budget:
            raise InputError(f"max_evaluations = {max_evaluations} is below the minimum {budget} for all_branches "
                             f"(one niching run of branch_evaluations = {budget})")
        default_tol = 1e-10 if polish else 1e-6
        ptol = default_tol if position_tol is None else float(position_tol)
        otol = default_tol if orientation_tol is None else float(orientation_tol)
        if objective == "position":
            otol = np.inf
        T = np.asarray(target, dtype=float)
        f = ik_fitness(self.robot, T, objective, orientation_weight)
        free = None
        if avoid_collisions:
            f, free = collision_objective(self.robot, f, scene, clearance)
        f_done = ptol ** 2 if objective == "position" else min(ptol, orientation_weight * otol) ** 2
        run = _Run(T=T, f=f, objective=objective, params=params, f_done=f_done, polish=polish,
                   polish_from=max(polish_from, f_done), t0=t0, time_limit=float(time_limit), ptol=ptol, otol=otol,
                   free=free, M_d=self.lm.world_target(T) if polish else None)
        if all_branches:
            return self._all_branches(run, seed, budget, max_evaluations, niche_radius, max_runs, retries)
        return self._one(run, seed, max_evaluations, q_seed)

    # ------------------------------------------------------------------ the search

    def _search(self, run: _Run, f, lo: NDArray, hi: NDArray, seed: Any, max_evaluations: int,
                initial: NDArray | None = None, accept=None) -> tuple[NDArray, bool, _Stats]:
        """One search in the box ``[lo, hi]``: ``(q, met, stats)``, ``met`` when ``q`` meets the tolerances.

        Pure BA: one run down to the fitness that guarantees the tolerances. With polish: BA to
        ``polish_from``, LM (in the joint limits) from the best point, then the best sites; if
        none converges (or ``accept(q)`` refuses it), the BA goes on from its sites to a 100x lower
        fitness, and so on down to the pure-BA fitness.
        """
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        p = run.params
        stats = _Stats()
        history: list[NDArray] = []
        goal = run.polish_from if run.polish else run.f_done
        best_q = None
        while True:
            left_t = run.time_limit - (time.perf_counter() - run.t0)
            left_e = max_evaluations - stats.evaluations
            if left_t <= 0 or left_e < p.n_scouts:
                stats.stop_reason = "time_limit" if left_t <= 0 else "max_evaluations"
                break
            res = minimize(f, lo, hi, parameters=p, seed=np.random.default_rng(ss.spawn(1)[0]),
                           target=max(goal, run.f_done), max_iterations=None, max_evaluations=left_e,
                           time_limit=left_t, initial=initial)
            stats.iterations += res.iterations
            stats.evaluations += res.evaluations
            history.append(res.history)
            stats.stop_reason = res.stop_reason
            if res.f < stats.fitness:
                stats.fitness, best_q = res.f, res.x
            if not run.polish:
                break
            good = res.sites[np.isfinite(res.site_f)]
            for q0 in np.concatenate([res.x[None], good[:_LM_SITES]]):
                q, its = self._lm_run(run, q0, self.robot.lower, self.robot.upper)
                stats.lm_iterations += its
                stats.lm_starts += 1
                if self._meets(run, q) and (accept is None or accept(q)):
                    stats.history = np.concatenate(history)
                    return q, True, stats
            if res.stop_reason != "target" or goal <= run.f_done:
                break
            goal /= 100.0
            initial = np.concatenate([res.x[None], good])[: p.n_scouts]
        stats.history = np.concatenate(history) if history else np.zeros(0)
        met = best_q is not None and self._meets(run, best_q) and (accept is None or accept(best_q))
        return (best_q if best_q is not None else (lo + hi) / 2), bool(met), stats

    def _lm_run(self, run: _Run, q0: NDArray, lo: NDArray, hi: NDArray) -> tuple[NDArray, int]:
        q, _, it, _, _ = self.lm.run(q0, run.M_d, objective=run.objective, tol=1e-13, max_iterations=30,
                                lower=lo, upper=hi)
        return q, it

    def _meets(self, run: _Run, q: NDArray) -> bool:
        F = self.robot.fk(q)  # one configuration: Pinocchio
        T = run.T
        if np.linalg.norm(F[:3, 3] - T[:3, 3]) > run.ptol:
            return False
        if run.objective == "position":
            return True
        return float(rotation_angle(F[:3, :3], T[:3, :3])) <= run.otol

    # ------------------------------------------------------------------ one solution

    def _one(self, run: _Run, seed: int, max_evaluations: int, q_seed) -> IKResult:
        r = self.robot
        initial = None if q_seed is None else np.clip(np.asarray(q_seed, dtype=float), r.lower, r.upper)[None]
        if not run.polish:  # the paper's method: one BA run
            q, met, st = self._search(run, run.f, r.lower, r.upper, seed, max_evaluations, initial,
                                      accept=run.free)
            runs = 1
        else:
            left, runs, total = max_evaluations, 0, 0
            while True:
                run_seed = seed if runs == 0 else np.random.SeedSequence(seed, spawn_key=(1000 + runs,))
                qk, mk, sk = self._search(run, run.f, r.lower, r.upper, run_seed, min(left, _POLISH_RUN),
                                          initial if runs == 0 else None, accept=run.free)
                runs += 1
                total += sk.evaluations
                left -= sk.evaluations
                if runs == 1 or mk or sk.fitness < st.fitness:
                    q, met, st = qk, mk, sk
                out_of_time = time.perf_counter() - run.t0 >= run.time_limit
                if met or out_of_time or left < run.params.n_scouts:
                    break
            st = dataclasses.replace(st, evaluations=total)
        info: dict[str, Any] = {"polished": run.polish, "objective": run.objective, "all_branches": False,
                                **st.as_info(), "runs": runs}
        out = make_result(r, run.T, q[None], solver=self.name, t_start=run.t0,
                          position_tol=run.ptol, orientation_tol=run.otol, info=info)
        if not out.success:
            why = (f"BA stopped on {st.stop_reason} after {st.evaluations} evaluations at fitness "
                   f"{st.fitness:.3g}" + ("; LM polish did not converge" if run.polish else "")
                   + (" (fitness >= 1: the best configuration collides)" if run.free is not None
                      and st.fitness >= 1.0 else ""))
            out = _with_message(out, f"{why}; {out.message}")
        return out

    # ------------------------------------------------------------------ every branch

    def _all_branches(self, run: _Run, seed: int, budget: int, max_total: int, radius: float,
                      max_runs: int, retries: int) -> IKResult:
        r = self.robot
        lo, hi = r.lower.copy(), r.upper.copy()
        folded = hi - lo > 2 * np.pi + 1e-12
        centre = (lo + hi) / 2
        # a 2 pi window plus a margin, so that no solution sits on the window's edge
        lo_f = np.where(folded, np.maximum(lo, centre - np.pi - _FOLD_MARGIN), lo)
        hi_f = np.where(folded, np.minimum(hi, centre + np.pi + _FOLD_MARGIN), hi)
        period = np.where(folded, 2 * np.pi, 0.0)
        lo_fold = np.where(folded, centre - np.pi, lo)  # found solutions are kept in [c - pi, c + pi)
        boxes = _sub_boxes(lo_f, hi_f, [(2, elbow_angle(r)), (4, 0.0)])
        found: list[NDArray] = []
        evals = runs = lm_its = 0
        stopped = ""
        seeds = np.random.SeedSequence(seed).spawn(len(boxes) * (max_runs + retries))

        def new(q: NDArray) -> bool:
            qf = _fold(q, lo_fold, period)
            return all(_distance(qf, g, period) > _SAME for g in found) and (run.free is None or run.free(q))

        for b, (blo, bhi) in enumerate(boxes):
            local: list[NDArray] = []  # found in this sub-box: the niches to avoid
            misses = 0
            for k in range(max_runs + retries):
                if time.perf_counter() - run.t0 >= run.time_limit:
                    stopped = "time_limit"
                    break
                if evals + budget > max_total:
                    stopped = "max_evaluations"
                    break
                f = _derated(run.f, local, radius, period) if local else run.f
                q, met, st = self._search(run, f, blo, bhi, seeds[b * (max_runs + retries) + k], budget, accept=new)
                evals, runs, lm_its = evals + st.evaluations, runs + 1, lm_its + st.lm_iterations
                if not met:
                    misses += 1
                    if misses > retries:
                        break  # nothing (more) found in this sub-box
                    continue
                found.append(_fold(q, lo_fold, period))
                local.append(found[-1])
            if stopped:
                break
        Q = unique(windings(np.array(found).reshape(-1, r.dof), lo, hi), _SAME)
        info = {"evaluations": evals, "runs": runs, "sub_boxes": len(boxes), "polished": run.polish,
                "lm_iterations": lm_its, "objective": run.objective, "all_branches": True,
                "distinct_solutions": len(found), "stop_reason": stopped or "exhausted"}
        out = make_result(r, run.T, Q, solver=self.name, t_start=run.t0, position_tol=run.ptol,
                          orientation_tol=run.otol, info=info)
        if stopped:
            msg = f"search cut short by {stopped} after {runs} BA runs; the set may be incomplete"
            out = _with_message(out, f"{msg}; {out.message}" if out.message else msg)
        elif not out.success:
            out = _with_message(out, f"no BA run converged in {runs} runs over {len(boxes)} sub-boxes "
                                     f"({evals} evaluations); {out.message}")
        return out


# ---------------------------------------------------------------------- helpers


def _with_message(res: IKResult, message: str) -> IKResult:
    return dataclasses.replace(res, message=message)


def _sub_boxes(lo: NDArray, hi: NDArray, cuts: list[tuple[int, float]]) -> list[tuple[NDArray, NDArray]]:
    """The box cut by the planes ``q_i = c`` that pass through it."""
    boxes = [(lo.copy(), hi.copy())]
    for i, c in cuts:
        nxt = []
        for a, b in boxes:
            if a[i] < c < b[i]:
                b1, a2 = b.copy(), a.copy()
                b1[i], a2[i] = c, c
                nxt += [(a, b1), (a2, b)]
            else:
                nxt.append((a, b))
        boxes = nxt
    return boxes


def _fold(q: NDArray, lo_f: NDArray, period: NDArray) -> NDArray:
    """``q`` with each folded joint (``period > 0``) moved into its window ``[lo_f, lo_f + 2 pi)``."""
    return np.where(period > 0, fold(q, lo_f), q)


def _distance(a: NDArray, b: NDArray, period: NDArray) -> float:
    """Max over joints of ``|a - b|``, modulo one turn on the folded joints."""
    return float(np.max(np.where(period > 0, wrapped_difference(a, b), np.abs(a - b))))


def _derated(f, found: list[NDArray], radius: float, period: NDArray):
    """``f`` plus a bump ``(1 - (d/radius)^2)^2`` around each found solution (d: wrapped joint distance)."""
    G = np.array(found)
    wrap = period > 0

    def g(X: NDArray) -> NDArray:
        D = np.where(wrap, wrapped_difference(X[:, None, :], G[None]), X[:, None, :] - G[None])
        u = np.einsum("nkd,nkd->nk", D, D) / radius ** 2
        return f(X) + (np.clip(1.0 - u, 0.0, None) ** 2).sum(axis=1)

    return g
