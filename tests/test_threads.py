"""One Robot shared between threads: every public call gives what it gives in one thread.

The oracle is the same call made single-threaded beforehand. The interpreter is made to
switch threads every microsecond, so that a call whose Pinocchio scratch data is shared
would read another thread's results (with shared data, FK was off by up to 2.6 m in 4 of
12 000 calls).
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import pytest
from conftest import random_q

from kr16kin import Robot
from kr16kin.dynamics import joint_torques

N_THREADS = 4


def _run_threads(work, n_threads: int = N_THREADS) -> list:
    out: list = [None] * n_threads
    errors: list[BaseException] = []
    barrier = threading.Barrier(n_threads)

    def run(k: int) -> None:
        try:
            barrier.wait()
            out[k] = work(k)
        except BaseException as exc:  # reported below
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        threads = [threading.Thread(target=run, args=(k,)) for k in range(n_threads)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(old)
    if errors:
        raise errors[0]
    return out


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
