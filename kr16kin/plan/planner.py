"""Collision-free joint-space motion planning on OMPL: :func:`plan`.

Steps of one call:

1. Check the input (bad input raises); a zero time limit is answered at once.
2. The start must be free: else the result names the colliding pair.
3. Goal states (:mod:`kr16kin.plan.goals`): joint goals, and every free in-limit IK solution
   (branch and winding) of a pose goal. None left: the result says why. Goal states that the first
   joint cannot reach from the start (:mod:`kr16kin.plan.sweep`: ``link_1`` collides at an A1 value
   between them, whatever the other joints) are dropped; none left: the result names that A1 value.
4. If the straight edge from the start to a goal state is free (checked finely), that is the path.
5. Else OMPL plans in the joint box (``RealVectorStateSpace``, the URDF limits) with
   :class:`kr16kin.plan.validity.EdgeChecker` as its state validity checker and motion validator
   (OMPL's own motion checks would step about 11 deg here: too coarse), to all goal states at once
   (``GoalStates``). ``"rrtconnect"`` (default) returns the first path found; ``"rrtstar"`` and
   ``"bitstar"`` (asymptotically optimal, path length as the cost) plan for :data:`OPTIMAL_SHARE` of the
   time left.
6. :func:`kr16kin.plan.shortcut.shortcut` shortens the path (greedy straight shortcuts, the end moved
   to a nearer goal state), with the same edge checks, within the time left.
7. The path is re-checked densely (:meth:`EdgeChecker.path_hits`) before ``ok=True``.

Randomness: ``seed`` seeds OMPL's random number generator (``ompl.util.RNG.setSeed(seed + 1)``:
OMPL ignores a zero seed) before anything of OMPL is built, so the same seed gives the same path
(on the same machine: a time limit that cuts planning short can cut it at another place).

Logging: OMPL's console output is off unless ``verbose=True``. Every OMPL object is local to the
call and freed when it returns (nothing is reported at interpreter exit).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from ..cell.collision import pair_label
from ..errors import InputError
from ..joints import check_q
from .goals import check_in_limits, goal_states
from .result import PlanResult
from .shortcut import shortcut
from .sweep import blocked_between
from .validity import DEFAULT_RESOLUTION, EdgeChecker

if TYPE_CHECKING:
    from ..chain.model import Arm
    from ..cell.scene import Scene

__all__ = ["plan", "Planner", "PLANNERS"]

Planner = Literal["rrtconnect", "rrtstar", "bitstar"]
PLANNERS: tuple[str, ...] = get_args(Planner)
#: Share of the time left that the asymptotically optimal planners plan for (the rest shortens the path).
OPTIMAL_SHARE = 0.8


def _ompl() -> tuple[Any, Any, Any]:
    try:
        from ompl import base as ob, geometric as og, util as ou
    except ImportError:  # pragma: no cover - the plan extra is not installed
        raise ImportError("motion planning needs OMPL, a dependency of kr16kin that is not installed here: pip install 'ompl>=2,<3'") \
            from None
    return ob, og, ou


def _number(v: Any, what: str, unit: str) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number >= 0 [{unit}], got {v!r}") from None
    if not (math.isfinite(x) and x >= 0):
        raise InputError(f"{what} must be a number >= 0 [{unit}], got {v!r}")
    return x


def _fail(t0: float, reason: str, goals: NDArray[np.float64] | None = None, planner: str = "",
          **info: Any) -> PlanResult:
    return PlanResult(False, np.zeros((0, 6)), reason, time.perf_counter() - t0,
                      goals=goals if goals is not None else np.zeros((0, 6)), planner=planner, info=info)


def plan(robot: Arm, start: Any, goal: Any, *, scene: Scene | None = None, time_limit: float = 1.0,
         clearance: float = 0.0, seed: int | None = 0, planner: Planner = "rrtconnect",
         resolution: float = DEFAULT_RESOLUTION, simplify: bool = True, verbose: bool = False) -> PlanResult:
    """A collision-free joint path from ``start`` to ``goal`` (see the module docstring).

    Args:
        robot: the arm. start: ``(6,)`` [rad], inside the limits.
        goal: ``(6,)`` [rad], a 4x4 TCP pose in the base frame (every free IK solution is a goal
            state), or a list of either.
        scene: the cell's obstacles (None: self-collision only).
        time_limit: [s] for the search (straight moves, OMPL, shortcuts), counted once the checker is
            built and the goal states are known; 0 answers "no time" at once.
        clearance: [m] closer than this to an obstacle or to itself counts as a collision.
        seed: OMPL's random seed (None: not seeded). planner: one of :data:`PLANNERS`.
        resolution: [m] the largest motion of any point of the robot between two checks of an edge.
        simplify: shorten the path (:func:`kr16kin.plan.shortcut.shortcut`). verbose: OMPL's console log on.

    Returns:
        A :class:`PlanResult`; not ``ok`` with a one-line ``reason`` for a start in collision, no free
        goal state, no path within the time, or a zero time limit.

    Raises:
        InputError: malformed start, goal, time limit, clearance, resolution, seed or planner;
            start or joint goal outside the joint limits.
        ImportError: OMPL is not installed (the ``plan`` extra).
    """
    t0 = time.perf_counter()
    if planner not in PLANNERS:
        raise InputError(f"planner must be one of {', '.join(PLANNERS)}; got {planner!r}")
    limit = _number(time_limit, "time_limit", "s")
    clearance = _number(clearance, "clearance", "m")
    res_m = _number(resolution, "resolution", "m")
    if res_m == 0:
        raise InputError("resolution must be > 0 [m], got 0")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise InputError(f"seed must be an integer >= 0 or None, got {seed!r}")
    q0 = check_q(start, robot.dof, "start")
    if q0.ndim != 1:
        raise InputError(f"start must have shape ({robot.dof},), got {q0.shape}")
    q0 = check_in_limits(robot, q0, "start")
    ob, og, ou = _ompl()
    ou.setLogLevel(ou.LOG_INFO if verbose else ou.LOG_NONE)
    if limit == 0:
        return _fail(t0, "the time limit is 0 s: no time to plan", planner=planner)
    edges = EdgeChecker(robot, scene, clearance, res_m)
    pair = edges.first_pair(q0)
    if pair is not None:
        return _fail(t0, f"the start is in collision ({pair_label(pair)})", planner=planner)
    gs = goal_states(robot, goal, edges)
    if not len(gs.states):
        return _fail(t0, gs.reason, planner=planner)
    why = [blocked_between(robot, edges.checker, float(q0[0]), float(g[0])) for g in gs.states]
    keep = np.array([i for i, w in enumerate(why) if not w], dtype=np.int64)
    if not len(keep):
        return _fail(t0, f"no path: {why[0]}", gs.states, planner, **_counts(edges))
    G = gs.states[keep]
    ts = time.perf_counter()  # the search starts: the time limit counts from here
    order = np.argsort(np.linalg.norm(G - q0, axis=1), kind="stable")
    for k in order:  # the straight move, when it is free
        if time.perf_counter() - ts >= limit:
            break
        if edges.edge_free(q0, G[k]):
            return _done(t0, np.array([q0, G[k]]), int(keep[k]), gs, edges, planner, waypoints_raw=2, straight=True)
    left = limit - (time.perf_counter() - ts)
    if left <= 0:
        return _fail(t0, f"no path found within the time limit of {limit:g} s", G, planner, **_counts(edges))
    path = _ompl_plan(ob, og, ou, robot, edges, q0, G, left, seed, planner, simplify, ts + limit)
    if path is None:
        return _fail(t0, f"no path found within the time limit of {limit:g} s", G, planner, **_counts(edges))
    raw, P = path
    k = int(np.argmin(np.linalg.norm(G - P[-1], axis=1)))
    return _done(t0, P, int(keep[k]), gs, edges, planner, waypoints_raw=raw, straight=False)


def _counts(edges: EdgeChecker) -> dict[str, int]:
    c = edges.certified
    more = {} if c is None else {"edge_pairs_measured": c.coal_pairs, "edge_exact_checks": c.exact}
    return {"states_checked": edges.n_states, "edges_checked": edges.n_edges,
            "edge_configurations_checked": edges.n_edge_states + (c.samples if c is not None else 0), **more}


def _done(t0: float, P: NDArray[np.float64], k: int, gs: Any, edges: EdgeChecker, planner: str,
          **info: Any) -> PlanResult:
    bad = edges.path_hits(P)
    if bad >= 0:  # pragma: no cover - the validator checks at the same resolution; never seen
        return _fail(t0, f"the planned path collides on its edge {bad} under the dense re-check", gs.states,
                     planner, **_counts(edges))
    return PlanResult(True, P, "", time.perf_counter() - t0, gs.branches[k], k, gs.states, planner,
                      {**info, **_counts(edges)})


def _ompl_plan(ob: Any, og: Any, ou: Any, robot: Arm, edges: EdgeChecker, q0: NDArray[np.float64],
               G: NDArray[np.float64], left: float, seed: int | None, planner: str, simplify: bool,
               deadline: float) -> tuple[int, NDArray[np.float64]] | None:
    """OMPL's part: the path ``(raw waypoint count, (N, 6))``, or None when none was found in time."""
    if seed is not None:
        ou.RNG.setSeed(int(seed) + 1)
    n = robot.dof
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i, (lo, hi) in enumerate(zip(robot.lower, robot.upper)):
        bounds.setLow(i, float(lo))
        bounds.setHigh(i, float(hi))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)

    def vec(s: Any) -> NDArray[np.float64]:
        return np.array([s[i] for i in range(n)])

    def state_ok(s: Any) -> bool:
        return edges.state_free(vec(s))

    class Motion(ob.MotionValidator):  # type: ignore[misc, name-defined]
        def checkMotion(self, a: Any, b: Any) -> bool:  # noqa: N802 - OMPL's name
            return edges.edge_free(vec(a), vec(b))

    si.setStateValidityChecker(state_ok)
    motion = Motion(si)
    si.setMotionValidator(motion)
    si.setup()
    pdef = ob.ProblemDefinition(si)

    def state(q: NDArray[np.float64]) -> Any:
        s = space.allocState()
        for i in range(n):
            s[i] = float(q[i])
        return s

    pdef.addStartState(state(q0))
    goal = ob.GoalStates(si)
    for q in G:
        goal.addState(state(q))
    pdef.setGoal(goal)
    if planner == "rrtconnect":
        p = og.RRTConnect(si)  # OMPL's default range: a fifth of the joint box's diagonal (3.9 rad on the KR 16-2)
    else:
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        p = og.RRTstar(si) if planner == "rrtstar" else og.BITstar(si)
    p.setProblemDefinition(pdef)
    p.setup()
    status = p.solve(left if planner == "rrtconnect" else OPTIMAL_SHARE * left)
    if status != ob.PlannerStatus.EXACT_SOLUTION:
        return None
    path = pdef.getSolutionPath()
    P = np.array([vec(path.getState(k)) for k in range(path.getStateCount())])
    P[0] = q0
    P[-1] = G[int(np.argmin(np.linalg.norm(G - P[-1], axis=1)))]
    raw = len(P)
    if simplify:
        P = shortcut(P, G, edges, deadline)
    return raw, P
