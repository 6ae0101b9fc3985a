"""Tracking: one continuous trajectory per branch, infeasible points flagged, the numeric reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kr16kin.study.demo import HOME, demo_paths
from kr16kin.errors import InputError, UnknownSolverError
from kr16kin.ik.result import wrap_angle
from kr16kin.ik.closed_form.detect import detect
from kr16kin.motion.paths import Line
from kr16kin.poses import orientation_distance
from kr16kin.ik.registry import RAW_BRANCHES, SCENE, capabilities, get
from kr16kin.motion.tracking import DEFAULT_STEP_BOUND, Infeasible, reference_track, track_path, unwind

#: Stated continuity bound of the tests: on the demo paths (350-430 mm, 21 points) no joint of any
#: branch moves more than 0.1 rad (5.7 deg) between consecutive accuracy points.
STEP_BOUND = 0.1


@pytest.fixture(scope="module")
def paths(kr16):
    return demo_paths(kr16)


@pytest.mark.parametrize("name", ["line", "arc"])
def test_every_branch_continuous_and_exact(kr16, paths, name):
    path = paths[name]
    tr = track_path(kr16, path, 21, q_start=HOME)
    assert len(tr.branches) == 8
    found = 0
    for b in tr.branches:
        Q = b.q[b.feasible]
        if not len(Q):
            continue
        found += 1
        # every feasible configuration reaches its accuracy point (FK round trip) inside the limits
        T = kr16.fk_batch(Q)
        np.testing.assert_allclose(T[:, :3, 3], tr.targets[b.feasible, :3, 3], atol=1e-9)
        assert np.all(orientation_distance(T, tr.targets[b.feasible]) < 1e-9)
        assert np.all((Q >= kr16.lower - 1e-12) & (Q <= kr16.upper + 1e-12))
        # continuity: no joint step above the bound between consecutive feasible points
        run = np.flatnonzero(b.feasible)
        assert np.all(np.diff(run) == 1), f"branch {b.index} has a gap: {run}"
        steps = np.abs(np.diff(Q, axis=0)).max(axis=1)
        assert steps.max() < STEP_BOUND, (b.index, steps.max())
        assert b.continuous and b.max_step == pytest.approx(steps.max())
        # the branch label of every configuration is the branch it is filed under
        assert {br.index for br in _labels(kr16, Q)} == {b.index}
    assert found >= 6  # 6 of the 8 branches exist inside the limits on the demo paths


def _labels(robot, Q):
    from kr16kin.ik.result import label_branches

    return label_branches(robot, Q)


def test_21_point_tracks_agree_with_81_point_tracks(kr16, paths):
    """Branch assembly does not depend on the sampling: every 4th point of an 81-point track is the 21-point one."""
    path = paths["arc"]
    a = track_path(kr16, path, 21, q_start=HOME)
    b = track_path(kr16, path, 81, q_start=HOME)
    for x, y in zip(a.branches, b.branches):
        assert np.array_equal(x.feasible, y.feasible[::4])
        np.testing.assert_allclose(x.q[x.feasible], y.q[::4][x.feasible], atol=1e-12)


def test_windings_unwrapped_across_pi(kr16):
    """Tool turning about its axis from 170 to 190 deg: the raw closed form wraps A6 at +-180 deg, the
    track does not (and A6 keeps turning the same way), on every branch that exists."""
    R0 = np.diag([-1.0, 1.0, -1.0]) @ Rotation.from_euler("z", 170, degrees=True).as_matrix()
    R1 = np.diag([-1.0, 1.0, -1.0]) @ Rotation.from_euler("z", 190, degrees=True).as_matrix()
    T0, T1 = np.eye(4), np.eye(4)
    T0[:3, :3], T0[:3, 3] = R0, [0.8, -0.1, 0.6]
    T1[:3, :3], T1[:3, 3] = R1, [0.8, 0.1, 0.6]
    path = Line(T0, T1, orientation="slerp")
    raw = np.array([kr16.ik(T, limits=False).solutions[0] for T in path.accuracy_points(21)])
    assert np.abs(np.diff(raw[:, 5])).max() > np.pi  # the wrapped closed form jumps
    tr = track_path(kr16, path, 21)
    checked = 0
    for b in tr.branches:
        if b.n_feasible < 21:
            continue
        if b.jumps:  # only where a joint meets its limit: the back branches' A1 reaches -185 deg
            for k in b.jumps:
                dq = b.q[k] - b.q[k - 1]
                j = int(np.argmax(np.abs(dq)))
                assert j == 0 and abs(abs(dq[j]) - 2 * np.pi) < 0.1
                assert min(abs(b.q[k - 1, j] - kr16.lower[j]), abs(b.q[k - 1, j] - kr16.upper[j])) < np.radians(1)
            continue
        checked += 1
        assert b.max_step < 0.1
        d6 = np.diff(b.q[:, 5])
        assert np.all(d6 > 0) or np.all(d6 < 0)
    assert checked >= 2


def test_unwind():
    lo, hi = np.full(2, -6.1), np.full(2, 6.1)
    q = unwind(np.array([3.0, -3.0]), np.array([-3.2, 3.2]), lo, hi)
    np.testing.assert_allclose(q, [3.0 - 2 * np.pi, -3.0 + 2 * np.pi])
    assert unwind(np.array([3.0]), np.array([0.0]), np.array([-1.0]), np.array([1.0])) is None


def test_out_of_reach_points_flagged_per_point(kr16):
    """A line running out of the workspace: exactly the points beyond reach are flagged, with the reason."""
    p = detect(kr16).params
    T0 = kr16.fk(np.zeros(6))  # flange along +x at the height of joint 2's axis minus a2
    x = np.linspace(1.2, 2.2, 21)
    start, end = T0.copy(), T0.copy()
    start[0, 3], end[0, 3] = x[0], x[-1]
    tr = track_path(kr16, Line(start, end), 21)
    # independent reach: wrist centre (c4 behind the flange) within c2 + sqrt(c3^2 + a2^2) of the shoulder
    wrist = tr.targets[:, :3, 3] - p.c4 * tr.targets[:, :3, 2]
    d = np.hypot(np.hypot(wrist[:, 0], wrist[:, 1]) - p.a1, wrist[:, 2] - p.c1)
    beyond = d > p.c2 + np.hypot(p.c3, p.a2)
    assert 5 <= beyond.sum() <= 15
    empty = np.array([len(r) == 0 for r in tr.results])
    assert np.array_equal(empty, beyond)
    for b in tr.branches:
        assert not b.feasible[beyond].any()
        assert all(b.reasons[k].startswith("no IK solution") and "reach" in b.reasons[k]
                   for k in np.flatnonzero(beyond)), b.reasons
    assert any(b.feasible[~beyond].all() for b in tr.branches)  # the reachable part is tracked


def test_limit_violations_named(kr16, paths):
    tr = track_path(kr16, paths["line"], 21, q_start=HOME)
    down = tr.branches[2]  # front/down/noflip leaves the A3 range on the demo line
    bad = [r for r in down.reasons if r]
    assert bad and all(r.startswith("outside joint limits (A") for r in bad)
    assert "A3 = -140.2 deg, limits [-130, 154]" in down.reasons[0]  # the joint, its value and its range
    assert not down.complete and down.n_feasible == 21 - len(bad)
    assert [c is Infeasible.LIMITS for c in down.causes] == [bool(r) for r in down.reasons]  # typed causes
    # independent check: the raw closed-form branch really violates the named joint's range there
    q_raw = [r.solutions[[b.index for b in r.branches].index(2)] for r in tr.results]
    for k, why in enumerate(down.reasons):
        j = int(why.split("(A")[1][0]) - 1 if why else None
        if j is not None:
            assert not kr16.lower[j] <= q_raw[k][j] <= kr16.upper[j]


def test_raw_branches_asked_only_of_solvers_that_declare_them(kr16, paths):
    """Tracking reads the solver's declared capabilities, not its signature: the closed form
    declares raw branches (limits=False); the numeric solver declares nothing and is called
    without that option (it would refuse it); every point's cause is typed and matches feasibility."""
    assert RAW_BRANCHES in capabilities(get("analytic"))
    assert not capabilities(get("numeric")) and RAW_BRANCHES not in capabilities(get("bees"))
    assert SCENE in capabilities(get("bees"))  # robot.ik(..., scene=) passes the scene to its search
    tr = track_path(kr16, paths["line"], 3, q_start=HOME, solver="numeric", max_restarts=3, time_limit=10.0)
    assert all(len(r) == 1 for r in tr.results)
    for b in tr.branches:
        assert all((c is None) == f for c, f in zip(b.causes, b.feasible))
        assert all(c in (None, Infeasible.ABSENT, Infeasible.SINGULAR, Infeasible.RESIDUAL) for c in b.causes)


def test_jumps_reported(kr16, paths):
    tr = track_path(kr16, paths["line"], 3, q_start=HOME, step_bound=0.01)
    b = tr.branches[0]
    assert b.jumps == (1, 2) and not b.continuous and not b.complete
    assert b.runs() == [(0, 0), (1, 1), (2, 2)]


def test_reference_track_equals_closed_form(kr16, paths):
    """The numeric continuation (another solver) lands on the closed form's branch at every accuracy point."""
    for path in paths.values():
        an = track_path(kr16, path, 21, q_start=HOME)
        b = an.branches[0]
        ref = reference_track(kr16, path, b.q[0], 21, max_restarts=0)
        assert ref.lost_at is None and ref.track.feasible.all()
        assert ref.track.index == 0
        np.testing.assert_allclose(ref.track.q, b.q, atol=1e-8)
        assert np.all(np.isfinite(ref.q_dense)) and len(ref.s_dense) >= path.length / 0.005


def test_bees_tracking_matches_analytic(kr16, paths):
    pytest.importorskip("kr16kin.ik.bees", reason="the BA solver (kr16kin.ik.bees) is not installed yet")
    an = track_path(kr16, paths["line"], 5, q_start=HOME)
    ba = track_path(kr16, paths["line"], 5, solver="bees", q_start=HOME, all_branches=True, polish=True)
    for x, y in zip(an.branches, ba.branches):
        both = x.feasible & y.feasible
        assert y.feasible.sum() >= x.feasible.sum() - 1  # BA finds (nearly) every in-limit branch
        # the same solutions up to a winding (A4 = +-pi are equally near the start's A4 = 0)
        np.testing.assert_allclose(wrap_angle(y.q[both] - x.q[both]), 0, atol=1e-6)
        assert y.continuous


def test_bad_input(kr16, paths):
    with pytest.raises(InputError, match="integer >= 2, got 1"):
        track_path(kr16, paths["line"], 1)
    with pytest.raises(InputError, match="at least 2 target poses"):
        track_path(kr16, np.eye(4)[None], 21)
    with pytest.raises(InputError, match="step_bound"):
        track_path(kr16, paths["line"], 5, step_bound=0)
    with pytest.raises(UnknownSolverError):
        track_path(kr16, paths["line"], 5, solver="nope")
    with pytest.raises(InputError, match="zero-length line"):
        Line(np.eye(4), np.eye(4))
    with pytest.raises(InputError, match="step must be > 0"):
        reference_track(kr16, paths["line"], HOME, step=0)
    assert DEFAULT_STEP_BOUND == 0.5
