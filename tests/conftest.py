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


def pytest_sessionstart(session: pytest.Session) -> None:
    """With ``KR16KIN_PREWARM=1``, the whole suite under xdist (``python -m pytest``), in the controller:
    compile the cold kernels once before the workers start (tests/warm_kernels.py), instead of in each worker and
    subprocess that reaches them first. A run of named files compiles only what its tests reach."""
    config = session.config
    workers = getattr(config.option, "numprocesses", None)
    # Opt-in: on a quiet 2-core machine the suite on an empty cache took 628 s without it and
    # 210 s + 464 s with it (2026-12-25); on a loaded one it saved time (1798 -> 1320 s).
    if (os.environ.get("KR16KIN_PREWARM") != "1" or hasattr(config, "workerinput") or getattr(config.option, "dist", "no") == "no" or not workers
            or config.args_source is not pytest.Config.ArgsSource.TESTPATHS):
        return
    import warm_kernels

    reporter = config.pluginmanager.get_plugin("terminalreporter")
    warm_kernels.prewarm(int(workers), reporter.write_line if reporter else print)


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
