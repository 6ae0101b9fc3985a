"""Compile (or load from numba's disk cache) the kernels a capability map runs, before timing or fanning out.

:func:`warmup` is what a Dask worker runs once (:mod:`kr16kin.reach.distributed`), and what
``kr16kin.warmup`` is: the batched FK, the batched closed-form IK of ``robot`` (the bundled
KR 16-2 by default) and the map's reduction, each called once on a tiny input. The first
call on a machine compiles (about 45 s on an idle 2-core machine); later processes load the cached
machine code.
"""

from __future__ import annotations

import numpy as np

from ..chain.model import Arm
from ..ik.registry import solve_batch
from ..jit import Step, warm_up

__all__ = ["warmup", "reach_kernels"]


def reach_kernels(robot: Arm) -> None:
    """Compile (or load) the capability map's reduction and Jacobian kernels: one call each on a tiny input."""
    from . import kernels  # compiled kernels: imported (loaded or compiled) when a map runs
    from .chunk import jacobian_tables

    q = np.zeros((1, robot.dof))
    res = solve_batch(robot, robot.fk_batch(q))
    jt = jacobian_tables(robot)
    kernels.reduce_chunk(np.ascontiguousarray(res.solutions), np.ascontiguousarray(res.within_limits), 1, *jt, True,
                         np.empty((1, 8), np.int32), np.empty(1, np.int32), np.empty(1))
    kernels.det_jacobian(q, *jt, np.empty(1))


def warmup(robot: Arm | None = None) -> dict[str, float]:
    """Load or compile the batch kernels for ``robot``; returns the seconds each step took
    (:func:`kr16kin.jit.warm_up`, run again for every robot: a robot of another family needs its own)."""
    r = Arm.kr16() if robot is None else robot
    q = np.zeros((1, r.dof))
    steps = [Step("fk_batch", ("kr16kin.chain.kernel:fk_batch",), 2.0, lambda: r.fk_batch(q)),
             Step("ik_batch", (), 45.0, lambda: solve_batch(r, r.fk_batch(q))),
             Step("reach_kernels", ("kr16kin.reach.kernels:reduce_chunk", "kr16kin.reach.kernels:det_jacobian"), 3.0,
                  lambda: reach_kernels(r))]
    return warm_up(steps, notify=lambda msg: None, again=True)
