"""Targets are validated the same way single and batched, and accepted rotations are projected.

Issue 12, item 9: a rotation with 1e200 entries passed ``ik_batch`` (as NaN, with 8 "valid"
branches); a pose read back with 6 decimals was accepted, then unsolvable. Now both calls run
the same per-pose check, and an accepted rotation more than 1e-14 from orthonormal is
replaced by its polar factor (checked against numpy's SVD), the pose every residual is then
measured against.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from kr16kin.errors import InputError
from kr16kin.poses import PROJECTION_TOL, as_pose, as_poses


def _bad_poses(T):
    huge = T.copy()
    huge[:3, :3] *= 1e200
    nan = T.copy()
    nan[1, 2] = np.nan
    skew = T.copy()
    skew[0, 0] += 1e-3
    mirror = T.copy()
    mirror[:3, 0] *= -1
    row = T.copy()
    row[3, 0] = 1e-3
    return {"not orthonormal (|R^T R - I| = inf": huge, "NaN or inf": nan, "not orthonormal": skew, "det = -1": mirror,
            "last row": row}


def test_batch_refuses_exactly_what_single_refuses(kr16):
    T = kr16.fk(np.array([0.3, -1.2, 1.0, 0.5, 0.7, 0.2]))
    for says, bad in _bad_poses(T).items():
        with pytest.raises(InputError, match=re.escape(says)):
            kr16.ik(bad)
        with pytest.raises(InputError, match=re.escape(says)):
            kr16.ik_batch(np.stack([T, bad, T]))


def test_six_decimal_readback_is_accepted_projected_and_solved(kr16):
    rng = np.random.default_rng(8)
    q = rng.uniform(kr16.lower, kr16.upper, (200, 6))
    T6 = np.round(kr16.fk_batch(q), 6)
    err = np.linalg.norm(np.swapaxes(T6[:, :3, :3], 1, 2) @ T6[:, :3, :3] - np.eye(3), axis=(1, 2))
    assert err.max() > 1e-6  # some are beyond the old 1e-6 tolerance
    P = as_poses(T6)
    U, _, Vt = np.linalg.svd(T6[:, :3, :3])
    np.testing.assert_allclose(P[:, :3, :3], U @ Vt, rtol=0, atol=1e-14)  # the polar factor (both to rounding)
    np.testing.assert_array_equal(P[:, :3, 3], T6[:, :3, 3])
    for k in range(len(T6)):
        single = as_pose(T6[k])
        np.testing.assert_array_equal(single, P[k])  # the same function, bit for bit
        r = kr16.ik(T6[k])
        assert r.success and np.array_equal(r.target, single)
        assert r.position_residuals.max() < 1e-14 and r.orientation_residuals.max() < 1e-14
    b = kr16.ik_batch(T6)
    assert b.valid.any(axis=1).all() and np.nanmax(b.orientation_residuals) < 1e-14
    r = kr16.ik(T6[0], solver="numeric", seed=0)
    assert r.success and r.orientation_residuals[0] < 1e-9


def test_batch_validation_without_copy_reads_and_never_writes_the_callers_array(kr16):
    """``as_poses(copy=False)`` (what ``ik_batch`` uses) hands a clean batch through as is, and
    copies (then projects) a batch that needs projecting, leaving the caller's array untouched;
    a malformed batch is refused with the copying path's message."""
    q = np.random.default_rng(10).uniform(kr16.lower, kr16.upper, (300, 6))
    T = kr16.fk_batch(q)
    assert as_poses(T, copy=False) is T and as_poses(T) is not T
    T6 = np.round(T, 6)
    before = T6.copy()
    P = as_poses(T6, copy=False)
    assert P is not T6 and np.array_equal(T6, before)
    np.testing.assert_array_equal(P, as_poses(T6))
    np.testing.assert_array_equal(kr16.ik_batch(T6).solutions, kr16.ik_batch(P).solutions)
    assert np.array_equal(T6, before)
    for says, bad in _bad_poses(T[0]).items():
        with pytest.raises(InputError, match=re.escape(says)):
            as_poses(np.stack([T[1], bad]), copy=False)
    F = np.asfortranarray(T)  # not C-contiguous: copied
    assert as_poses(F, copy=False) is not F


def test_exact_rotations_are_left_alone(kr16):
    T = kr16.fk(np.random.default_rng(9).uniform(kr16.lower, kr16.upper, (50, 6)))
    err = np.linalg.norm(np.swapaxes(T[:, :3, :3], 1, 2) @ T[:, :3, :3] - np.eye(3), axis=(1, 2))
    assert err.max() < PROJECTION_TOL
    np.testing.assert_array_equal(as_poses(T), T)
    assert all(np.array_equal(as_pose(t), t) for t in T)


@pytest.mark.parametrize("kind", ["reversed_2_parallel", "parallel3", "parallel123_reversed"])
def test_a_kernel_that_checks_its_targets_refuses_and_projects_as_as_poses_does(kind, tmp_path, monkeypatch):
    """The subproblem families' batch kernels check each target as they claim it (the check ``as_poses`` makes
    of an array it takes as given): a bad pose anywhere in the batch, whichever thread claims it, gives
    ``as_poses``' error; a pose to project gives the result of ``as_poses``' projected copy, the caller's
    array untouched; a clean batch, the result of the solver on targets validated beforehand."""
    from hp_arms import hp_robot, random_hp

    from kr16kin.ik.closed_form.solver import AnalyticSolver
    from kr16kin.parallel import set_num_threads

    rng = np.random.default_rng(4)
    robot = hp_robot(*random_hp(kind, rng), tmp_path, kind)
    T = robot.fk_batch(rng.uniform(-np.pi, np.pi, (300, 6)))
    solver = robot.solver_instances.get("analytic") or robot.ik_batch(T[:1]) and robot.solver_instances["analytic"]
    assert robot._solve_batch.__func__ is AnalyticSolver.solve_targets and solver._claims  # the path under test
    set_num_threads(2)
    try:
        for says, bad in _bad_poses(T[0]).items():
            for row in (0, 157, 299):
                B = T.copy()
                B[row] = bad
                with pytest.raises(InputError, match=re.escape(says)):
                    robot.ik_batch(B, limits=False)
        T6 = np.round(T, 6)
        before = T6.copy()
        b = robot.ik_batch(T6, limits=False)
        assert np.array_equal(T6, before)
        np.testing.assert_array_equal(b.solutions, solver.solve_batch(as_poses(T6), limits=False).solutions)
        assert b.valid.any(axis=1).mean() > 0.9  # rounded near a boundary, a pose may lose its solutions
        assert np.nanmax(np.where(b.valid, b.orientation_residuals, np.nan)) < 1e-12
        expected = solver.solve_batch(as_poses(T))
        with monkeypatch.context() as m:  # a clean batch is checked in the kernel alone
            m.setattr("kr16kin.ik.closed_form.solver.as_poses", None)
            clean = robot.ik_batch(T)
        np.testing.assert_array_equal(clean.solutions, expected.solutions)
        np.testing.assert_array_equal(clean.valid, expected.valid)
    finally:
        set_num_threads(None)
