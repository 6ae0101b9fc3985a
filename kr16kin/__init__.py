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

import importlib
import logging
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .errors import InputError, KinematicsError, Kr16kinError, UnknownSolverError, URDFError
    from .parallel import get_num_threads, set_num_threads
    from .reach.warmup import warmup
    from .robot import Robot

__version__ = "0.1.0"

__all__ = ["Robot", "Kr16kinError", "InputError", "URDFError", "KinematicsError", "UnknownSolverError",
           "set_num_threads", "get_num_threads", "warmup", "__version__"]


#: Where each public name lives. Loaded on first use (PEP 562), so that ``import kr16kin`` is
#: instant: the ``kr16kin`` command handles Ctrl-C before Pinocchio and numba are imported, and
#: ``kr16kin.warmup`` (numba) is not loaded by ``from kr16kin import Robot``.
_LAZY = {"Robot": "robot", "set_num_threads": "parallel", "get_num_threads": "parallel", "warmup": "reach.warmup",
         **{name: "errors" for name in ("InputError", "URDFError", "KinematicsError", "UnknownSolverError",
                                        "Kr16kinError")}}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

logging.getLogger(__name__).addHandler(logging.NullHandler())
