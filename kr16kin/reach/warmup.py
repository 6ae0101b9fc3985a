"""Compile (or load from numba's disk cache) the kernels a capability map runs, before timing or fanning out.

:func:`warmup` is what a Dask worker runs once (:mod:`kr16kin.reach.distributed`), and what
``kr16kin.warmup`` is: the batched FK, the batched closed-form IK of ``robot`` (the bundled
KR 16-2 by default) and the map's reduction, each called once on a tiny input. The first
call on a machine compiles (about 45 s on an idle 2-core machine); later processes load the cached
machine code.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..ik.registry import solve_batch

if TYPE_CHECKING:
    from ..chain.model import Arm as Robot

__all__ = ["warmup"]


def warmup(robot: Robot | None = None) -> dict[str, float]:
    """Load or compile the batch kernels for ``robot``; returns the seconds each step took."""
    from ..chain.model import Arm as Robot
    from . import kernels
    from .chunk import jacobian_tables

    r = Robot.kr16() if robot is None else robot
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    q = np.zeros((1, r.dof))
    T = r.fk_batch(q)
    times["fk_batch"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = solve_batch(r, T)
    times["ik_batch"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    jt = jacobian_tables(r)
    kernels.reduce_chunk(np.ascontiguousarray(res.solutions), np.ascontiguousarray(res.within_limits), 1, *jt, True,
                         np.empty((1, 8), np.int32), np.empty(1, np.int32), np.empty(1))
    kernels.det_jacobian(q, *jt, np.empty(1))
    times["reach_kernels"] = time.perf_counter() - t0
    return times
