"""A/B of the closed-form kernels' runtime on a loaded machine: run it in turn on two checkouts.

Per arm (a UR5 from example-robot-data, then the KR 16-2), 500 seeded poses: the median and the
minimum over 7 loops of single ``robot.ik(T, limits=False)`` calls [us per call], and the median over 5
``robot.ik_batch(T, limits=False)`` calls [us per pose], by the thread's CPU time. One line per run::

    PYTHONPATH=/path/to/other/checkout NUMBA_CACHE_DIR=/tmp/a python tools/ab_ik.py before
    NUMBA_CACHE_DIR=/tmp/b python tools/ab_ik.py after
"""

from __future__ import annotations

import sys
import time
from importlib.metadata import distribution

import numpy as np

from kr16kin import Robot


def per_call(robot: Robot) -> str:
    """``single-median single-min batch-median`` of ``robot`` [us]."""
    T = robot.fk_batch(np.random.default_rng(3).uniform(-2, 2, (500, 6)))
    Ts = [np.ascontiguousarray(t) for t in T]
    for t in Ts[:20]:  # compiled or loaded, and warm
        robot.ik(t, limits=False)
    single = []
    for _ in range(7):
        t0 = time.thread_time()
        for t in Ts:
            robot.ik(t, limits=False)
        single.append((time.thread_time() - t0) / len(Ts) * 1e6)
    batch = []
    for _ in range(5):
        t0 = time.thread_time()
        robot.ik_batch(T, limits=False)
        batch.append((time.thread_time() - t0) / len(T) * 1e6)
    return f"{np.median(single):.2f} {min(single):.2f} batch {np.median(batch):.3f}"


def main() -> int:
    dist = distribution("example-robot-data")
    ur5 = Robot.from_urdf(next(dist.locate_file(f) for f in dist.files or () if f.name == "ur5_robot.urdf"))
    print(sys.argv[1] if len(sys.argv) > 1 else "run", " | ".join(per_call(r) for r in (ur5, Robot.kr16())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
