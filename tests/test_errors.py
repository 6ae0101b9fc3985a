"""Every error the README promises comes from kr16kin.errors and names the offending value.

Each case is a call a user gets wrong; the test asserts the class (from ``kr16kin.errors``, so
also a ``ValueError`` where the input is at fault) and that the message quotes the value or
the expected minimum. Before, several of these raised numpy's or Python's own errors, and
two ran silently (``limits="no"`` taken as True; an ``all_branches`` budget too small to run
anything reported "no solution").
"""

from __future__ import annotations

import numpy as np
import pytest

import kr16kin.errors as errors
from kr16kin import InputError, Robot, UnknownSolverError
from kr16kin.optim import BeesParameters, minimize


@pytest.fixture(scope="module")
def target(kr16) -> np.ndarray:
    return kr16.fk(np.array([0.3, -1.2, 1.1, 0.4, 0.6, 0.2]))


CASES = [
    ("pose as text", lambda r, T: r.ik("eye"), InputError, r"target must be a 4x4 .*'eye'"),
    ("pose as dict", lambda r, T: r.ik({}), InputError, r"target must be a 4x4 .*\{\}"),
    ("tool as text", lambda r, T: Robot.kr16(tool="x"), InputError, r"tool must be a 4x4 .*'x'"),
    ("batch as text", lambda r, T: r.ik_batch("x"), InputError, r"targets must be a 4x4 .*'x'"),
    ("q as text", lambda r, T: r.fk("x"), InputError, r"q must be an array of 6 joint values.*'x'"),
    ("q_seed shape", lambda r, T: r.ik(T, q_seed=np.zeros(5)), InputError, r"q_seed must have shape \(6,\)"),
    ("limits not bool", lambda r, T: r.ik(T, limits="no"), InputError, r"limits must be True or False, got 'no'"),
    ("batch limits", lambda r, T: r.ik_batch(T[None], limits=3), InputError, r"limits must be True or False, got 3"),
    ("general limits", lambda r, T: r.ik(T, solver="general", limits="no"), InputError,
     r"limits must be True or False, got 'no'"),
    ("unknown solver", lambda r, T: r.ik(T, solver="nope"), UnknownSolverError, r"'nope'; available: analytic"),
    ("unhashable solver", lambda r, T: r.ik(T, solver=[]), UnknownSolverError, r"\[\]"),
    ("unknown option", lambda r, T: r.ik(T, colour=1), InputError, r"no option 'colour'"),
    ("bees seed < 0", lambda r, T: r.ik(T, solver="bees", seed=-1), InputError, r"seed must be an integer >= 0, got -1"),
    ("numeric seed text", lambda r, T: r.ik(T, solver="numeric", seed="x"), InputError,
     r"seed must be an integer >= 0, got 'x'"),
    ("bees preset", lambda r, T: r.ik(T, solver="bees", parameters="nope"), InputError, r"unknown BA preset 'nope'"),
    ("all_branches budget", lambda r, T: r.ik(T, solver="bees", all_branches=True, max_evaluations=100), InputError,
     r"max_evaluations = 100 is below the minimum 60000 for all_branches"),
    ("niching run budget", lambda r, T: r.ik(T, solver="bees", all_branches=True, branch_evaluations=5), InputError,
     r"branch_evaluations = 5 is below the minimum 60 "),
    ("single-run budget", lambda r, T: r.ik(T, solver="bees", max_evaluations=10), InputError,
     r"max_evaluations = 10 is below the minimum 30 "),
    ("limit tolerance", lambda r, T: r.within_limits(np.zeros(6), tol="a"), InputError, r"tol must be a number"),
    ("jacobian frame", lambda r, T: r.jacobian(np.zeros(6), frame="world"), InputError, r"got 'world'"),
    ("optimiser seed", lambda r, T: minimize(lambda X: X.sum(1), [0.0], [1.0], seed=-2), InputError,
     r"seed must be an integer >= 0.*-2"),
    ("optimiser box", lambda r, T: minimize(lambda X: X.sum(1), [1.0], [0.0]), InputError,
     r"lower\[0\] = 1.0 must be < upper\[0\] = 0.0"),
    ("optimiser parameter", lambda r, T: BeesParameters(n_scouts=0), InputError, r"n_scouts must be >= 1, got 0"),
]


@pytest.mark.parametrize("name, call, cls, match", CASES, ids=[c[0] for c in CASES])
def test_bad_input_raises_a_kr16kin_error_naming_the_value(kr16, target, name, call, cls, match):
    with pytest.raises(cls, match=match) as e:
        call(kr16, target)
    assert type(e.value).__module__ == "kr16kin.errors" and isinstance(e.value, ValueError)


def test_every_exception_lives_in_errors_and_shares_one_base():
    import kr16kin.viz.browser as browser
    import kr16kin.viz.server as server

    classes = [getattr(errors, n) for n in errors.__all__]
    assert all(issubclass(c, errors.Kr16kinError) and c.__module__ == "kr16kin.errors" for c in classes)
    assert server.ViewerServerError is errors.ViewerServerError and browser.BrowserError is errors.BrowserError


def test_general_arm_batch_refuses_a_limits_flag_that_is_not_a_bool():
    """On an arm of no closed-form family ``ik_batch`` goes to the general solver, which took
    ``limits="no"`` for True."""
    from dh_arms import DH_ARMS

    t = DH_ARMS["xarm6"]
    r = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, convention=t["convention"], name="xarm6")
    T = r.fk(np.full(6, 0.3))
    assert r.default_solver() == "general"
    for bad in ("no", 0, None):
        with pytest.raises(InputError, match=f"limits must be True or False, got {bad!r}"):
            r.ik_batch(T[None], limits=bad)
        with pytest.raises(InputError, match=f"limits must be True or False, got {bad!r}"):
            r.ik(T, limits=bad)
    assert r.ik_batch(T[None], limits=np.bool_(False)).valid.any()
