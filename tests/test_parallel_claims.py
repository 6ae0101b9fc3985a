"""Batches whose kernel claims its own rows (kr16kin.parallel.run_claims): every row solved once, by one
thread; the caller returns only once every thread that took rows has left the kernel; a subproblem family's
batch (spherical wrist, three parallel axes, axes 1-3 parallel) split over threads equals the serial call bit for bit (the oracle: the same kernel on one thread)
and the single-pose calls (the solutions Pinocchio's FK reproduces).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import kr16kin.parallel as par
from hp_arms import hp_robot, random_hp
from kr16kin.parallel import run_claims, set_num_threads

FIELDS = ("solutions", "valid", "within_limits", "singular", "position_residuals", "orientation_residuals")


@pytest.fixture()
def threads():
    yield set_num_threads
    set_num_threads(None)


def test_run_claims_waits_for_a_helper_held_up_inside_the_kernel():
    """The kernel's contract in Python (a lock for the atomic operations): the first helper to claim rows
    sleeps on them, so the calling thread spins out and must wait for it; every row is counted once."""
    n_rows, lock = 400, threading.Lock()
    out = np.zeros(n_rows, int)
    who: dict[str, int] = {}
    me = threading.current_thread().name

    def kernel(out, claims, spins):
        name = threading.current_thread().name
        with lock:
            claims[1] += 1
        done = 0
        while True:
            with lock:
                a = int(claims[0])
                b = min(n_rows, a + 10)
                claims[0] = b
            if a >= b:
                break
            out[a:b] += 1
            done += b - a
            with lock:
                first = name != me and name not in who
                who[name] = who.get(name, 0) + b - a
            time.sleep(0.3 if first else 0.002)
        with lock:
            claims[1] -= 1
        for _ in range(spins):
            with lock:
                if claims[1] == 0:
                    return done
        return done if spins <= 0 else -1 - done

    par._serial_left = 0
    run_claims(kernel, n_rows, (out,), np.zeros(4, np.int64), threads=2, min_rows=1)
    assert (out == 1).all()  # the sleeping helper's rows were written before run_claims returned
    assert sum(who.values()) == n_rows and len(who) == 2, who
    # a split in which the calling thread solved no row (the helper took them all) did not pay: the next batches
    # of this size run on the calling thread
    def late(out, claims, spins):
        if spins == 0:
            return kernel(out, claims, spins)
        while int(claims[0]) < n_rows:  # the calling thread starts only once the helper has claimed every row
            time.sleep(0.001)
        return kernel(out, claims, spins)

    par._serial_left = par._serial_run = 0
    out[:] = 0
    run_claims(late, n_rows, (out,), np.zeros(4, np.int64), threads=2, min_rows=1)
    assert (out == 1).all() and par._serial_left > 0
    par._serial_left = par._serial_run = 0
    out[:] = 0  # the same split, left out of the gate by its caller (a pass whose result it discards)
    run_claims(late, n_rows, (out,), np.zeros(4, np.int64), threads=2, min_rows=1, judged=lambda: False)
    assert (out == 1).all() and par._serial_left == 0
    # a batch too small to split: one call on the calling thread, claims[2] = 1
    who.clear()
    claims = np.zeros(4, np.int64)
    run_claims(kernel, 10, (np.zeros(10, int),), claims, threads=2, min_rows=64)
    assert list(who) == [me] and claims[2] == 1


def _exact(robot, Q, T):
    Q = Q[~np.isnan(Q[:, 0])]
    return len(Q) and (np.abs(robot.fk_batch(Q) - T).max((1, 2)) < 1e-9).all()


@pytest.mark.parametrize("kind", ["spherical_2_parallel", "reversed_2_intersecting", "parallel3", "parallel123_reversed"])
def test_claimed_batch_split_equals_serial_and_single(kind, threads, tmp_path):
    rng = np.random.default_rng(7)
    robot = hp_robot(*random_hp(kind, rng), tmp_path, kind)
    q = rng.uniform(-np.pi, np.pi, (600, 6))
    q[:40, 4] = 0.0  # wrist singular
    T = robot.fk_batch(q)
    T[40:80, :3, 3] *= 20.0  # out of reach: no branch
    threads(1)
    ref = robot.ik_batch(T, limits=False)
    assert ref.valid[80:].any(1).all() and not ref.valid[40:80].any()
    from kr16kin.ik.registry import solver_for

    s = solver_for(robot, "analytic")
    kernel = s._batch_entry
    rows: list[int] = []
    s._batch_entry = lambda *a: rows.append(kernel(*a)) or rows[-1]  # each thread's rows (its call's return)
    try:
        for n in (2, 3):
            threads(n)
            for _ in range(3):
                par._serial_left = 0  # split whatever the last splits did
                rows.clear()
                got = robot.ik_batch(T, limits=False)
                for name in FIELDS:
                    assert getattr(got, name).tobytes() == getattr(ref, name).tobytes(), (n, name)
                # a helper's count comes when its call returns to Python, after it has left the kernel (which is
                # all run_claims waits for): a few microseconds after ik_batch returned
                deadline = time.monotonic() + 10
                while sum(r if r >= 0 else -1 - r for r in rows) < len(T) and time.monotonic() < deadline:
                    time.sleep(0.001)
                assert sum(r if r >= 0 else -1 - r for r in rows) == len(T) and len([r for r in rows if r]) <= n
    finally:
        s._batch_entry = kernel
    for k in range(80, len(T), 37):  # the single call returns the batch's valid slots, each exact by Pinocchio
        single = robot.ik(T[k], limits=False).solutions
        Qb = ref.solutions[k][ref.valid[k]]
        assert len(single) == len(Qb) and _exact(robot, Qb, T[k])
        assert (np.abs(single[:, None] - Qb[None]).max(-1).min(1) == 0.0).all()


def test_a_dropped_batch_results_memory_is_reused_and_a_kept_one_is_never_written(threads, tmp_path):
    """Small batches write into the memory of the thread's last result once nothing refers to it (the solver
    keeps it): a result, or any one of its arrays or a view of one, still held is never written again; calls from
    several threads at once each get their own."""
    from kr16kin.ik.closed_form.solver import KEEP_MAX

    rng = np.random.default_rng(3)
    robot = hp_robot(*random_hp("spherical_2_parallel", rng), tmp_path, "kept")
    T1, T2 = (robot.fk_batch(rng.uniform(-np.pi, np.pi, (200, 6))) for _ in range(2))
    threads(2)
    ref = {k: {f: getattr(robot.ik_batch(T), f).copy() for f in FIELDS} for k, T in (("1", T1), ("2", T2))}
    assert not np.array_equal(ref["1"]["solutions"], ref["2"]["solutions"], equal_nan=True)

    def same(r, k):
        return all(np.array_equal(getattr(r, f), ref[k][f], equal_nan=True) for f in FIELDS)

    r1, r2 = robot.ik_batch(T1), robot.ik_batch(T2)
    assert same(r1, "1") and same(r2, "2")
    assert not any(np.shares_memory(getattr(r1, f), getattr(r2, g)) for f in FIELDS for g in FIELDS)
    del r1, r2
    addr = robot.ik_batch(T1).solutions.ctypes.data  # dropped at once: its memory is the next call's
    r = robot.ik_batch(T2)
    assert r.solutions.ctypes.data == addr and same(r, "2")
    del r
    for field in FIELDS:  # one array of a result, or a view of one, keeps all of its memory from being written
        held = getattr(robot.ik_batch(T1), field)[5:]
        for _ in range(2):
            assert same(robot.ik_batch(T2), "2")
        assert np.array_equal(held, ref["1"][field][5:], equal_nan=True), field
    from kr16kin.ik.registry import solver_for

    kept = solver_for(robot, "analytic")._kept
    big = np.concatenate([T1] * (KEEP_MAX // 200 + 1))
    assert same(robot.ik_batch(big[:200]), "1") and kept.blocks[0].shape[0] == 200
    robot.ik_batch(big)
    assert kept.blocks[0].shape[0] == 200  # a batch of more than KEEP_MAX poses is not kept
    bad: list[str] = []

    def calls(k0):
        for i in range(60):
            k = "12"[(i + k0) % 2]
            if not same(robot.ik_batch(T1 if k == "1" else T2), k):
                bad.append(k)

    workers = [threading.Thread(target=calls, args=(k0,)) for k0 in (0, 1, 0)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert not bad
