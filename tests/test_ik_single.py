"""The single-pose call's fast path: deferred IKResult fields read in any order, pickled or copied
before any read, the compiled entry on targets of any memory layout, the target check through its
compiled entry, and Robot.ik's options handed over without the keyword plumbing."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numba
import numpy as np
import pytest
from conftest import random_q

from kr16kin.errors import InputError
from kr16kin.ik.registry import solver_for
from kr16kin.ik.result import IKResult, make_result
from kr16kin.jit import entry_point
from kr16kin.poses import position_distance

FIELDS = [f.name for f in dataclasses.fields(IKResult)]


def first_read(r: IKResult, how: str) -> IKResult:
    """``r`` after its first access by ``how`` (the fields are made on first read)."""
    if how == "pickle":
        return pickle.loads(pickle.dumps(r))
    if how == "deepcopy":
        return copy.deepcopy(r)
    if how == "copy":
        return copy.copy(r)
    if how == "replace":
        return dataclasses.replace(r, solver="analytic")
    if how == "repr":
        assert repr(r).startswith("IKResult(solutions=array(")
        return r
    if how == "iter":
        assert [s.q.tolist() for s in r] == r.solutions.tolist()
        return r
    getattr(r, how)
    return r


@pytest.mark.parametrize("how", ["solutions", "info", "within_limits", "singular", "orientation_residuals",
                                 "branches", "pickle", "deepcopy", "copy", "replace", "repr", "iter"])
def test_fields_read_in_any_order_equal_make_result(kr16, how):
    # make_result measures the residuals by Pinocchio FK, the labels by label_branches in numpy, the
    # limits in numpy, singularity by the Jacobian's smallest singular value: independent of the kernel.
    for q in random_q(kr16, 12, seed=31):
        T = kr16.fk(q)
        for limits in (True, False):
            r = first_read(kr16.ik(T, limits=limits), how)
            assert list(vars(r)) == FIELDS
            m = make_result(kr16, T, r.solutions, solver="analytic", t_start=0.0)
            assert r.solutions.shape == (len(r), 6) and r.solutions.dtype == np.float64 and len(r) >= 1
            np.testing.assert_array_equal(r.solutions, m.solutions)
            np.testing.assert_allclose(r.position_residuals, m.position_residuals, rtol=0, atol=1e-14)
            np.testing.assert_allclose(r.orientation_residuals, m.orientation_residuals, rtol=0, atol=1e-14)
            assert r.branches == m.branches
            np.testing.assert_array_equal(r.within_limits, m.within_limits)
            np.testing.assert_array_equal(r.singular, m.singular)  # random poses: far from every singularity
            assert r.within_limits.dtype == r.singular.dtype == bool
            if limits:
                assert r.within_limits.all()
            assert [b.index for b in r.branches] == list(r.info["branch_slots"])
            assert r.info["family"] == "opw" and r.info["dropped"] == 0
            assert r.success is True and r.message == "" and np.array_equal(r.target, T)
            # a field is made once: the same object on every read
            assert r.solutions is r.solutions and r.singular is r.singular and r.info is r.info
            assert not any(type(v).__module__.startswith("kr16kin") for k, v in vars(r).items()
                           if k in ("solutions", "position_residuals", "within_limits", "info"))


def test_unreachable_result_fields_before_any_read(kr16):
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, 0.675)  # 2 m beyond the reach
    r = kr16.ik(T)
    c = pickle.loads(pickle.dumps(r))  # before any read
    for x in (r, c):
        assert len(x) == 0 and x.solutions.shape == (0, 6) and x.branches == ()
        assert x.within_limits.dtype == bool and x.within_limits.shape == x.singular.shape == (0,)
        assert x.position_residuals.shape == (0,) and x.success is False and "out of reach" in x.message
        assert x.info["geometric_branches"] == 0 and x.info["branch_slots"] == ()


def test_solver_takes_a_target_of_any_layout(kr16):
    # the compiled entry reads a float64 4x4 of any layout (numba's "A": the kernel copies it first);
    # Fortran order, strided and read-only targets give the same solutions, each reproducing the target by
    # Pinocchio FK
    s = solver_for(kr16, "analytic")
    for q in random_q(kr16, 10, seed=32):
        T = kr16.fk(q)
        wide = np.zeros((4, 8))
        wide[:, ::2] = T
        ro = T.copy()
        ro.flags.writeable = False
        want = s.solve(np.ascontiguousarray(T)).solutions
        assert len(want) >= 1
        assert np.abs(position_distance(kr16.fk_batch(want), T)).max() < 1e-9
        for t in (np.asfortranarray(T), wide[:, ::2], ro):
            np.testing.assert_array_equal(s.solve(t).solutions, want)
            np.testing.assert_array_equal(s.solve(t, q_seed=q).solutions, s.solve(T, q_seed=q).solutions)


def test_entry_point_computes_what_the_kernel_computes():
    @numba.njit
    def kernel(c, T, a, flag):
        out = np.empty(3)
        for i in range(3):
            out[i] = c[i] * T[i, i] + (a if flag else -a)
        return out

    rng = np.random.default_rng(33)
    c, T = rng.normal(size=5), rng.normal(size=(4, 4))
    e = entry_point(kernel, (c, T, 0.5, True))
    for a, flag in ((0.5, True), (-2.0, False), (3.0, True)):
        np.testing.assert_array_equal(e(c, T, a, flag), c[:3] * np.diag(T)[:3] + (a if flag else -a))


@pytest.mark.parametrize("bad, says", [
    (lambda T: T.__setitem__((1, 2), np.nan), "element [1, 2] is nan"),
    (lambda T: T.__setitem__((0, 0), 1.5), "rotation"),
    (lambda T: T.__setitem__((3, 0), 0.1), "last row"),
])
def test_bad_target_is_refused_naming_it(kr16, bad, says):
    T = kr16.fk(np.full(6, 0.3))
    bad(T)
    for call in (lambda: kr16.ik(T), lambda: kr16.ik(T, limits=False)):
        with pytest.raises(InputError, match="target") as e:
            call()
        assert says in str(e.value)


def test_slightly_off_rotation_is_projected_and_solved(kr16):
    q = np.array([0.3, -1.2, 1.0, 0.5, 0.8, -0.4])
    T = kr16.fk(q)
    T[:3, :3] += 1e-7 * np.random.default_rng(34).normal(size=(3, 3))  # a pose read back from rounded text
    r = kr16.ik(T)
    R = r.target[:3, :3]
    assert np.abs(R.T @ R - np.eye(3)).max() < 1e-14 and np.abs(r.target - T).max() < 1e-6
    assert r.target is not T and len(r) >= 1 and (r.position_residuals < 1e-9).all()


def test_limits_option_is_checked_and_other_options_still_refused(kr16):
    T = kr16.fk(np.full(6, 0.3))
    with pytest.raises(InputError, match="limits"):
        kr16.ik(T, limits="no")
    with pytest.raises(InputError, match="bogus"):
        kr16.ik(T, limits=False, bogus=1)
    raw, every = kr16.ik(T, limits=False), kr16.ik(T)
    # the raw branches, one per geometric solution (wrapped to (-pi, pi]); with limits every in-limit winding
    assert len(raw) == raw.info["geometric_branches"] and (np.abs(raw.solutions) <= np.pi + 1e-12).all()
    assert len(every) > len(raw) and every.within_limits.all()


def test_robot_ik_validates_a_target_of_any_layout_and_keeps_its_own_copy(kr16):
    # robot.ik checks the target itself (AnalyticSolver.solve_target): any layout or type gives the
    # solutions of the C-contiguous pose, each reproducing it by Pinocchio FK (not the kernel's chain);
    # the result holds a copy of the target, and no two results share memory
    for q in random_q(kr16, 8, seed=35):
        T = kr16.fk(q)
        wide = np.zeros((4, 8))
        wide[:, ::2] = T
        ro = T.copy()
        ro.flags.writeable = False
        want = kr16.ik(T)
        assert len(want) >= 1 and want.solutions.flags.c_contiguous
        fk = kr16.fk_pinocchio(want.solutions)
        assert np.abs(fk[:, :3, 3] - T[:3, 3]).max() < 1e-9 and np.abs(fk[:, :3, :3] - T[:3, :3]).max() < 1e-9
        for t in (np.asfortranarray(T), wide[:, ::2], ro, T.tolist()):
            r = kr16.ik(t)
            np.testing.assert_array_equal(r.solutions, want.solutions)
            assert r.target is not t and r.target.flags.c_contiguous and r.target.flags.writeable
        mine = T.copy()
        r, other = kr16.ik(mine), kr16.ik(mine)
        mine[:3, 3] += 1.0
        assert np.array_equal(r.target, T) and not np.may_share_memory(r.target, other.target)
        assert not np.may_share_memory(r.solutions, other.solutions)
        r.solutions[:] = 0.0
        np.testing.assert_array_equal(other.solutions, want.solutions)
        np.testing.assert_array_equal(other.position_residuals, want.position_residuals)


def test_poses_with_more_solutions_than_the_first_buffer_holds():
    # The single call writes into a buffer with room for 32 solutions (limits=True); a KR 16-2 pose has up
    # to 48 (A1 +-185 deg, A4 and A6 +-350 deg: two windings each), solved again into a larger buffer, which
    # then grows. Every solution reproduces the target by Pinocchio FK, and their number is that of the
    # in-limit windings of the raw branches (counted here in numpy), on a fresh robot (its first buffer),
    # from a 6-decimal readback too (the target projected by the first call is the one solved again).
    from math import prod

    from kr16kin import Robot
    from kr16kin.tolerances import TOL

    robot = Robot.kr16()
    lo, hi = robot.lower - TOL.limit, robot.upper + TOL.limit  # the tolerance a winding is in the limits within
    rng = np.random.default_rng(41)
    T = robot.fk_batch(rng.uniform(robot.lower, robot.upper, (300, 6)))
    T[::2] = np.round(T[::2], 6)
    most = 0
    for t in T:
        r, raw = robot.ik(t), robot.ik(t, limits=False)
        if raw.singular.any():
            continue  # coincident windings there are returned once: not a count of windings
        k = np.arange(-3, 4) * 2 * np.pi
        want = sum(prod(int(((q[j] + k >= lo[j]) & (q[j] + k <= hi[j])).sum()) for j in range(6)) for q in raw.solutions)
        assert len(r) == want and r.success
        assert np.abs(robot.fk_pinocchio(r.solutions) - r.target).max() < 1e-9
        assert position_distance(r.target, t) < 1e-5 and np.array_equal(r.target, robot.ik(t.copy()).target)
        most = max(most, len(r))
    assert most > 32  # the second call was exercised
