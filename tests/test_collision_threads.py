"""One Robot shared by 8 threads: collision queries, collision-aware IK and tracking give, bit for
bit, what the same calls give single-threaded (the oracle, computed first)."""

from __future__ import annotations


import numpy as np
from conftest import random_q
from hammer import run_threads

from kr16kin import Robot
from kr16kin.motion.tracking import track_path
from kr16kin.study.cell import demo_cell
from kr16kin.study.demo import HOME, demo_paths

N_THREADS = 8


def _hammer(work, n: int = N_THREADS) -> list:
    return run_threads(work, n)


def _dist(d):
    return (d.distance, d.pair, d.points.tobytes())


def test_collision_queries_from_8_threads_are_bit_identical():
    robot = Robot.kr16()
    cell = demo_cell()
    Q = random_q(robot, 64, seed=11)
    one = {
        "in": [robot.in_collision(q, cell) for q in Q],
        "in_c": [robot.in_collision(q, cell, clearance=0.02) for q in Q],
        "batch": robot.in_collision(Q, cell).tobytes(),
        "all": [robot.collisions(q, cell) for q in Q],
        "self": [robot.collisions(q) for q in Q],
        "dist": [_dist(robot.distance(q, cell)) for q in Q],
    }

    def work(k: int):
        order = np.random.default_rng(k).permutation(len(Q))  # each thread in its own order
        res = {key: [None] * len(Q) for key in ("in", "in_c", "all", "self", "dist")}
        for i in order:
            q = Q[i]
            res["in"][i] = robot.in_collision(q, cell)
            res["in_c"][i] = robot.in_collision(q, cell, clearance=0.02)
            res["all"][i] = robot.collisions(q, cell)
            res["self"][i] = robot.collisions(q)
            res["dist"][i] = _dist(robot.distance(q, cell))
        res["batch"] = robot.in_collision(Q, cell).tobytes()
        return res

    for res in _hammer(work):
        assert res == one
    assert any(one["in"]) and not all(one["in"])


def test_collision_aware_ik_and_tracking_from_8_threads_are_bit_identical():
    robot = Robot.kr16()
    cell = demo_cell()
    path = demo_paths(robot)["line"]
    T = path.poses(np.linspace(0, 1, 2))

    def ik_all():
        out = []
        for t in T:
            r = robot.ik(t, scene=cell)
            f = robot.ik(t, scene=cell, collision_free=True)
            out.append((r.solutions.tobytes(), r.collisions, f.solutions.tobytes(), f.message))
        return out

    def track():
        tr = track_path(robot, path, 4, q_start=HOME, scene=cell)
        return [(b.q.tobytes(), tuple(b.reasons)) for b in tr.branches]

    one = (ik_all(), track())
    for res in _hammer(lambda k: (ik_all(), track())):
        assert res == one
