"""One Robot shared between threads: every public call gives what it gives in one thread.

The oracle is the same call made single-threaded beforehand. The interpreter is made to
switch threads every microsecond, so that a call whose Pinocchio scratch data is shared
would read another thread's results (with shared data, FK was off by up to 2.6 m in 4 of
12 000 calls).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_q
from hammer import run_threads

from kr16kin import Robot
from kr16kin.dynamics import joint_torques

N_THREADS = 4


def _run_threads(work, n_threads: int = N_THREADS) -> list:
    return run_threads(work, n_threads)


@pytest.fixture(scope="module")
def shared() -> Robot:
    return Robot.kr16(tool=np.array([[1.0, 0, 0, 0.01], [0, 1, 0, 0], [0, 0, 1, 0.2], [0, 0, 0, 1]]))


def test_fk_jacobian_and_frames_are_thread_safe(shared):
    r = shared
    Qs = [random_q(r, 300, seed=40 + k) for k in range(N_THREADS)]
    ref = [(np.stack([r.fk(q) for q in Q]), np.stack([r.jacobian(q) for q in Q]),
            np.stack([r.jacobian(q, "tool") for q in Q]), r.joint_origins(Q[:30]),
            np.stack([r.axis_lines(q)[1] for q in Q[:30]])) for Q in Qs]

    def work(k: int):
        Q = Qs[k]
        return (np.stack([r.fk(q) for q in Q]), np.stack([r.jacobian(q) for q in Q]),
                np.stack([r.jacobian(q, "tool") for q in Q]), r.joint_origins(Q[:30]),
                np.stack([r.axis_lines(q)[1] for q in Q[:30]]))

    got = _run_threads(work)
    for k in range(N_THREADS):
        for a, b in zip(got[k], ref[k]):
            assert np.array_equal(a, b), f"thread {k}: max difference {np.abs(a - b).max():.3g}"


def test_ik_and_torques_are_thread_safe(shared):
    r = shared
    Qs = [random_q(r, 20, seed=50 + k) for k in range(N_THREADS)]
    targets = [r.fk(Q) for Q in Qs]

    def solve(k: int):
        T = targets[k]
        Q = Qs[k]
        numeric = [r.ik(t, solver="numeric", q_seed=q + 0.05, max_restarts=0, time_limit=60.0).solutions
                   for t, q in zip(T, Q)]
        analytic = [r.ik(t).solutions for t in T]
        tau = joint_torques(r, Q, 0.1 * Q, 0.2 * Q)
        return numeric, analytic, tau

    ref = [solve(k) for k in range(N_THREADS)]
    got = _run_threads(solve)
    for k in range(N_THREADS):
        for a, b in zip(got[k][0] + got[k][1] + [got[k][2]], ref[k][0] + ref[k][1] + [ref[k][2]]):
            assert np.array_equal(a, b), f"thread {k}"


# ---------------------------------------------------------------- every public query, 8 threads

HAMMER_THREADS = 8


def _canon(x):
    """The answer of a query as nested tuples of arrays, strings and numbers (wall times dropped)."""
    from kr16kin.ik.result import IKResult

    if isinstance(x, IKResult):
        return ("ik", x.solutions, x.position_residuals, x.orientation_residuals, x.within_limits, x.singular,
                x.success, x.message, tuple(b.name for b in x.branches), _canon(x.collisions))
    if isinstance(x, (list, tuple)):
        return tuple(_canon(v) for v in x)
    if isinstance(x, np.ndarray) or x is None or isinstance(x, (str, bool, int, float, np.generic)):
        return x
    if hasattr(x, "evaluate") and hasattr(x, "duration"):  # a timed trajectory
        return ("traj", x.duration, x.evaluate(np.linspace(0.0, x.duration, 25)))
    if hasattr(x, "distance") and hasattr(x, "pair"):  # a collision Clearance
        return ("clearance", x.distance, x.pair, x.points)
    if hasattr(x, "branches") and hasattr(x, "targets"):  # a Tracking
        return ("tracking", x.targets, tuple((b.name, b.q, b.feasible, b.reasons, b.steps) for b in x.branches))
    if dataclasses.is_dataclass(x):  # a batch result
        return tuple(_canon(getattr(x, f.name)) for f in dataclasses.fields(x) if "time" not in f.name)
    raise TypeError(f"no canonical form for {type(x).__name__}")


def _same(a, b) -> bool:
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=np.asarray(a).dtype.kind == "f")
    if isinstance(a, float) and isinstance(b, float) and a != a:
        return b != b
    return bool(a == b)


def _queries(r: Robot, scene, k: int) -> dict:
    """Every public query of a shared Robot, on inputs of thread ``k`` (seeded)."""
    from kr16kin.motion.paths import Line
    from kr16kin.motion.ptp import point_to_point
    from kr16kin.motion.timing import time_optimal, velocity_scaled
    from kr16kin.motion.tracking import track_path
    from kr16kin.poses import to_kuka

    Q = random_q(r, 6, seed=100 + k)
    T = r.fk_batch(Q)
    kuka = to_kuka(T[0])
    s, t_bits = r.ik(T[0]).branches[0].status, r.ik(T[0]).branches[0].turn
    knots = np.stack([Q[0], 0.5 * (Q[0] + Q[1]), Q[1]]) * 0.3
    T0 = r.fk(np.array([0.2, -1.4, 1.3, 0.1, 0.6, 0.0]) + 0.02 * k)
    T1 = T0.copy()
    T1[:3, 3] += [0.0, 0.08, -0.04]
    return {
        "fk": lambda: [r.fk(q) for q in Q],
        "fk_batch": lambda: r.fk_batch(Q),
        "fk_pinocchio": lambda: [r.fk_pinocchio(q) for q in Q],
        "jacobian": lambda: [(r.jacobian(q), r.jacobian(q, "tool")) for q in Q],
        "joint_origins": lambda: r.joint_origins(Q),
        "ik analytic": lambda: [r.ik(t) for t in T],
        "ik general": lambda: [r.ik(t, solver="general") for t in T[:2]],
        "ik numeric (defaults)": lambda: [r.ik(t, solver="numeric") for t in T[:3]],
        "ik bees": lambda: r.ik(T[0], solver="bees", max_evaluations=3000, time_limit=600.0, seed=k),
        "ik_batch": lambda: r.ik_batch(T),
        "ik_kuka": lambda: r.ik_kuka(*kuka, s, t_bits),
        "torques": lambda: joint_torques(r, Q, 0.1 * Q, 0.2 * Q),
        "time_optimal": lambda: time_optimal(r, knots, gridpoints=30),
        "velocity_scaled": lambda: velocity_scaled(r, knots, samples=201).trajectory,
        "point_to_point": lambda: point_to_point(r, knots[0], knots[-1]),
        "track_path": lambda: track_path(r, Line(T0, T1), 4),
        "in_collision": lambda: (r.in_collision(Q, scene), [r.in_collision(q, scene) for q in Q[:3]]),
        "collisions": lambda: [r.collisions(q, scene) for q in Q[:3]],
        "distance": lambda: [r.distance(q, scene) for q in Q[:3]],
        "ik with scene": lambda: r.ik(T[0], scene=scene),
    }


@pytest.fixture(scope="module")
def cell():
    from kr16kin.cell.scene import Box, Scene, Sphere

    return Scene((Box((0.6, 0.8, 0.7), np.array([[1, 0, 0, 0.9], [0, 1, 0, 0], [0, 0, 1, 0.35], [0, 0, 0, 1.0]]),
                      "table"),
                  Sphere(0.15, np.array([[1, 0, 0, 0.5], [0, 1, 0, 0.6], [0, 0, 1, 1.0], [0, 0, 0, 1.0]]), "ball")))


KINEMATIC = ["fk", "fk_batch", "fk_pinocchio", "jacobian", "joint_origins", "ik analytic", "ik general",
             "ik numeric (defaults)", "ik bees", "ik_batch", "ik_kuka", "torques", "time_optimal",
             "velocity_scaled", "point_to_point", "track_path"]
COLLISION = ["in_collision", "collisions", "distance", "ik with scene"]


@pytest.mark.parametrize("group", [KINEMATIC, COLLISION], ids=["kinematics-dynamics-timing", "collisions"])
def test_every_query_from_8_threads_is_bit_identical(shared, cell, group):
    """Each of 8 threads runs every query of the group (its own seeded inputs, in its own
    seeded order, 3 rounds) on one shared Robot; each answer equals the single-threaded one."""
    r = shared
    queries = [_queries(r, cell, k) for k in range(HAMMER_THREADS)]
    ref = [{name: _canon(queries[k][name]()) for name in group} for k in range(HAMMER_THREADS)]

    def work(k: int):
        order = np.random.default_rng(k).permutation(len(group) * 3) % len(group)
        return [(group[i], _canon(queries[k][group[i]]())) for i in order]

    got = _run_threads(work, HAMMER_THREADS)
    bad = sorted({(k, name) for k in range(HAMMER_THREADS) for name, answer in got[k]
                  if not _same(answer, ref[k][name])})
    assert not bad, f"answers that differ from the single-threaded ones (thread, query): {bad}"
