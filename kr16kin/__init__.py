"""kr16kin: kinematics and dynamics of 6R industrial arms (KUKA KR 16-2 first), on Pinocchio.

Quick start::

    from kr16kin import Robot
    robot = Robot.kr16()
    T = robot.fk([0, -1.57, 1.57, 0, 0.5, 0])
    result = robot.ik(T)            # every in-limit closed-form solution
"""

from __future__ import annotations

import logging

from .errors import InputError, KinematicsError, Kr16kinError, UnknownSolverError, URDFError
from .robot import Robot

__version__ = "0.1.0"

__all__ = ["Robot", "Kr16kinError", "InputError", "URDFError", "KinematicsError", "UnknownSolverError",
           "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
