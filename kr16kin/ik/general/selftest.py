"""The general solver's construction-time self-test: which eliminations to trust on this chain.

Poses made by FK from ``SELF_TEST_POSES`` seeded random configurations must give back their
configurations. On an uncoupled chain the test also orders the 12 formulations (eigen joint and
loop direction, :mod:`.elimination`) by how many of the union's solutions each misses (then by
whether it gives back the generating configurations, then by how few candidates it has beyond its
solutions: clustered roots where solutions share its eigen joint's angle); the
first ``QUICK_FORMULATIONS`` are tried alone first, and when each finds every solution of the
three and the generating configuration at every pose (any arm without special geometry), one
formulation runs per pose: of the three, the one with the fewest candidates beyond its solutions
(clustered roots where solutions share its eigen joint's angle) first. On a coupled chain (:mod:`.coupled`) a missed
configuration refuses the chain rather than answer it wrongly. ``solutions(T, forms, adaptive=)``
is the solver's (:meth:`kr16kin.ik.general.solver.GeneralSolver._solutions`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError
from ...tolerances import TOL
from ..result import wrap_angle
from .elimination import Formulation

if TYPE_CHECKING:
    from ...chain.model import Arm as Robot

__all__ = ["SELF_TEST_POSES", "QUICK_FORMULATIONS", "wrapped_distance", "coupled_self_test", "rank_formulations"]

#: Poses of the construction-time self-test that orders the formulations.
SELF_TEST_POSES = 6
#: Formulations of the quick self-test: when these agree, the rest are not tested.
QUICK_FORMULATIONS = 3
_TWO_PI = 2.0 * np.pi

Solutions = Callable[..., Any]


def wrapped_distance(A: NDArray, b: NDArray) -> NDArray:
    """Max over joints of the distance mod 2 pi between the rows of ``A`` and ``b`` (broadcast)."""
    d = np.abs(A - b) % _TWO_PI
    return np.minimum(d, _TWO_PI - d).max(axis=-1)


def _poses(robot: Robot) -> tuple[NDArray, list[NDArray]]:
    """The seeded self-test configurations (inside the limits, within one turn) and their poses."""
    rng = np.random.default_rng(12345)
    Qs = rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi), (SELF_TEST_POSES, 6))
    return Qs, [np.ascontiguousarray(robot.fk(q0)) for q0 in Qs]


def coupled_self_test(solutions: Solutions, robot: Robot, forms: list) -> list[dict]:
    """Each self-test pose must give back its configuration: some special geometries (a coupling on
    the elbow of a spherical-wrist arm) defeat both coupled formulations.

    Raises:
        KinematicsError: a self-test pose's configuration was not found.
    """
    Qs, Ts = _poses(robot)
    stats = []
    for q0, T in zip(Qs, Ts):
        S = solutions(T, forms)[0]
        stats.append({"solutions": len(S), "generating_found": bool(len(S) and
                                                                  wrapped_distance(S, wrap_angle(q0)).min() < 1e-6)})
    missed = sum(not x["generating_found"] for x in stats)
    if missed:
        raise KinematicsError(f"{robot.name}: the general solver's coupled elimination degenerates on this "
                              f"chain's geometry (it missed the configuration of {missed} of {SELF_TEST_POSES} "
                              'self-test poses); use solver="numeric" or solver="bees" instead.')
    return stats


def _quick(solutions: Solutions, forms: list[Formulation], Qs: NDArray,
           Ts: list[NDArray]) -> tuple[list[Formulation], list[dict], int] | None:
    """The first ``QUICK_FORMULATIONS`` formulations alone: the order kept and one formulation to run
    when each finds every solution of the three and the generating configuration everywhere; else None."""
    stats = []
    runs = [[solutions(T, [F], adaptive=False) for T in Ts] for F in forms[:QUICK_FORMULATIONS]]
    found = [[r[0] for r in rs] for rs in runs]
    for f, F in enumerate(forms[:QUICK_FORMULATIONS]):
        for k, q0 in enumerate(Qs):
            union, mine = np.concatenate([found[g][k] for g in range(len(found))]), found[f][k]
            if not len(mine) or wrapped_distance(mine[None], wrap_angle(q0)[None, None]).min() >= 1e-6:
                return None
            if wrapped_distance(mine[None], union[:, None]).min(axis=1).max() >= TOL.duplicate:
                return None
        extra = sum(r[3]["candidates"] - len(r[0]) for r in runs[f])
        stats.append({"formulation": (F.direction, F.e), "missed": 0, "generating_found": SELF_TEST_POSES,
                      "extra_candidates": extra})
    # the one whose candidates meet least first (solutions sharing its eigen joint's angle give clustered
    # roots, two candidates per solution, and a cross-check formulation at such poses); stable otherwise
    order = sorted(range(len(stats)), key=lambda f: stats[f]["extra_candidates"])
    return [forms[f] for f in order] + list(forms[len(stats):]), [stats[f] for f in order], 1


def rank_formulations(solutions: Solutions, robot: Robot, forms: list[Formulation],
                      family: bool) -> tuple[list[Formulation], list[dict], int]:
    """``(ordered formulations, their statistics, how many to run per pose)`` (the module docstring);
    ``family``: the arm has a closed-form family (its special geometry skips the quick test)."""
    Qs, Ts = _poses(robot)
    if not family:
        quick = _quick(solutions, forms, Qs, Ts)
        if quick is not None:
            return quick
    found: list[list[Any]] = [[None] * SELF_TEST_POSES for _ in forms]
    extra = [0] * len(forms)  # candidates beyond the solutions (clustered roots), summed over the poses
    for k in range(len(Qs)):
        for f, F in enumerate(forms):
            try:
                S, _, _, info = solutions(Ts[k], [F], adaptive=False)
                found[f][k] = S
                extra[f] += info["candidates"] - len(S)
            except np.linalg.LinAlgError:
                found[f][k] = np.zeros((0, 6))
    stats = []
    for f, F in enumerate(forms):
        missed = hit = 0
        for k, q0 in enumerate(Qs):
            union = np.concatenate([found[g][k] for g in range(len(forms))])
            mine = found[f][k]
            for q in union:
                if len(mine) == 0 or wrapped_distance(mine, q).min() >= TOL.duplicate:
                    missed += 1
            hit += int(len(mine) > 0 and wrapped_distance(mine, wrap_angle(q0)).min() < 1e-6)
        stats.append({"formulation": (F.direction, F.e), "missed": missed, "generating_found": hit,
                      "extra_candidates": extra[f]})
    order = sorted(range(len(forms)), key=lambda f: (stats[f]["missed"], -stats[f]["generating_found"],
                                                     stats[f]["extra_candidates"], f))
    perfect = sum(1 for f in order if stats[f]["missed"] == 0 and stats[f]["generating_found"] == SELF_TEST_POSES)
    return [forms[f] for f in order], [stats[f] for f in order], 1 if perfect >= 1 else 3
