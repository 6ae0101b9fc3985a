"""Shared fixtures. Everything random is seeded; hypothesis is derandomised under CI."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from kr16kin import Robot

TESTS = Path(__file__).parent

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=60, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ci" if os.environ.get("CI") else os.environ.get("HYPOTHESIS_PROFILE", "dev"))


@pytest.fixture(scope="session")
def kr16() -> Robot:
    """The bundled KR 16-2 (session-wide: do not mutate it)."""
    return Robot.kr16()


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_q(robot: Robot, n: int, seed: int = 0) -> np.ndarray:
    """``n`` configurations uniform inside the joint limits."""
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, size=(n, robot.dof))
