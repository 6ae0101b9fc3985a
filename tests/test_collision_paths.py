"""Collisions through IK (every solver), tracking and dense verification, checked by direct coal queries."""

from __future__ import annotations

import numpy as np
import pytest
from test_collision import Oracle

from kr16kin.ik import available
from kr16kin.motion.interpolation import JointTrajectory
from kr16kin.motion.tracking import track_path
from kr16kin.motion.verify import verify_trajectory
from kr16kin.study.cell import demo_cell
from kr16kin.study.demo import HOME, demo_paths

CELL = demo_cell()


@pytest.fixture(scope="module")
def oracle(kr16):
    return Oracle(kr16, CELL)


@pytest.fixture(scope="module")
def line_target(kr16):
    return demo_paths(kr16)["line"].poses(np.array([0.5]))[0]


def _options(solver: str) -> dict:
    return {"analytic": {}, "numeric": {"q_seed": HOME}, "bees": {"polish": True, "seed": 1}}.get(solver, {})


@pytest.mark.parametrize("solver", available())
def test_every_solver_is_flagged_through_robot_ik(kr16, oracle, line_target, solver):
    r = kr16.ik(line_target, solver=solver, scene=CELL, **_options(solver))
    assert r.collisions is not None and len(r.collisions) == len(r)
    for s in r:
        hits = oracle.hits(s.q)
        assert (s.collision is None) == (not hits)
        assert s.collision is None or s.collision in hits
    assert kr16.ik(line_target, solver=solver, **_options(solver)).collisions is None  # unchecked without scene


def test_collision_free_drops_the_colliding_and_says_so(kr16, oracle, line_target):
    r = kr16.ik(line_target, limits=False, scene=CELL)
    free = kr16.ik(line_target, limits=False, scene=CELL, collision_free=True)
    n_hit = sum(c is not None for c in r.collisions)
    assert 0 < n_hit < len(r)
    assert len(free) == len(r) - n_hit and all(c is None for c in free.collisions)
    assert free.message.startswith(f"{n_hit} of {len(r)} solutions dropped as colliding (")
    from collections import Counter

    for pair, n in Counter(c for c in r.collisions if c).items():  # counted by pair, e.g. "link_2 vs table: 4"
        assert f"{pair[0]} vs {pair[1]}: {n}" in free.message
    for q, c in zip(r.solutions, r.collisions):  # each verdict is coal's on the real hulls
        hits = oracle.hits(q)
        assert (c is None) == (not hits) and (c is None or c in hits)
    assert free.success
    for q in free.solutions:
        assert not oracle.hits(q)
    d = free.to_dict()
    assert all(s["collision"] is None for s in d["solutions"])


def test_all_colliding_is_an_unsuccessful_result(kr16):
    from kr16kin.poses import pose
    from kr16kin.cell.scene import Box, Scene

    wall = Scene([Box((3.0, 3.0, 3.0), pose([0, 0, 1.6]), "room")])  # every link but the base inside
    T = kr16.fk(HOME)
    r = kr16.ik(T, scene=wall, collision_free=True)
    assert len(r) == 0 and not r.success
    assert r.message.startswith("all ") and "vs room" in r.message


def test_bees_objective_searches_collision_free_postures(kr16, oracle, line_target):
    """avoid_collisions: every branch the BA returns is free, and they are the analytic free set."""
    r = kr16.ik(line_target, solver="bees", scene=CELL, all_branches=True, polish=True, avoid_collisions=True,
                seed=2, time_limit=30.0)
    assert len(r) > 0 and all(c is None for c in r.collisions)
    for q in r.solutions:
        assert not oracle.hits(q)
    ref = kr16.ik(line_target, scene=CELL, collision_free=True)
    assert {b.index for b in r.branches} == {b.index for b in ref.branches}
    plain = kr16.ik(line_target, solver="bees", scene=CELL, all_branches=True, polish=True, seed=2,
                    time_limit=30.0)
    assert any(c is not None for c in plain.collisions)  # without the objective the BA also finds blocked ones


def test_tracker_free_points_are_free_and_blocked_points_name_the_pair(kr16, oracle):
    for name, path in demo_paths(kr16).items():
        tr = track_path(kr16, path, 21, q_start=HOME, scene=CELL)
        for b in tr.branches:
            for k in range(21):
                if b.feasible[k]:
                    assert not oracle.hits(b.q[k]), (name, b.name, k)
                elif b.reasons[k].startswith("collision: "):
                    a, c = b.reasons[k][len("collision: "):].split(" vs ")
                    res = tr.results[k]
                    Q = [q for q, br in zip(res.solutions, res.branches) if br.index == b.index]
                    assert Q and all((a, c) in oracle.hits(q) or oracle.hits(q) for q in Q)
                    assert any((a, c) in oracle.hits(q) for q in Q)


def test_dense_verification_reports_the_first_collision(kr16, oracle):
    """Every branch of the line tracked without the cell, verified densely in it: the first colliding
    sample and its pair are coal's on the real hulls (or None where coal finds none)."""
    path = demo_paths(kr16)["line"]
    tr = track_path(kr16, path, 21, q_start=HOME)
    outcomes = set()
    for b in tr.branches:
        if not b.complete:
            continue
        jt = JointTrajectory(b.q, "quintic", velocity_limits=kr16.velocity_limits)
        dev = verify_trajectory(kr16, path, jt, 200, scene=CELL)
        sm = jt.sample(200)
        k = next((i for i, q in enumerate(sm.q) if oracle.hits(q)), None)
        if k is None:
            assert dev.collision is None and dev.to_dict()["collision"] is None
        else:
            assert dev.collision.index == k and dev.collision.time == sm.t[k]
            assert dev.collision.pair in oracle.hits(sm.q[k])
            assert dev.to_dict()["collision"]["pair"] == list(dev.collision.pair)
        outcomes.add(k is None)
        assert "collision" not in verify_trajectory(kr16, path, jt, 50).to_dict()
    assert outcomes  # (on the real shape every complete branch of the line passes the cell free; the
    # first colliding sample of a colliding motion is checked in test_collision.test_first_collision_along_samples)
