"""kr16kin: kinematics and dynamics of 6R industrial arms (KUKA KR 16-2 first), on Pinocchio.

Quick start::

    from kr16kin import Robot
    robot = Robot.kr16()
    T = robot.fk([0, -1.57, 1.57, 0, 0.5, 0])
    result = robot.ik(T)            # every in-limit closed-form solution

``kr16kin.set_num_threads(n)`` sets the threads of the batch kernels (:mod:`kr16kin.parallel`);
``kr16kin.warmup()`` compiles them now (:mod:`kr16kin.reach.warmup`).
"""

from __future__ import annotations

import logging

from typing import Any

from .errors import InputError, KinematicsError, Kr16kinError, UnknownSolverError, URDFError
from .parallel import get_num_threads, set_num_threads
from .robot import Robot

__version__ = "0.1.0"

__all__ = ["Robot", "Kr16kinError", "InputError", "URDFError", "KinematicsError", "UnknownSolverError",
           "set_num_threads", "get_num_threads", "warmup", "__version__"]


def __getattr__(name: str) -> Any:
    # kr16kin.warmup (kr16kin.reach.warmup.warmup) is loaded on first use: it imports numba
    if name == "warmup":
        from .reach.warmup import warmup

        return warmup
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

logging.getLogger(__name__).addHandler(logging.NullHandler())
