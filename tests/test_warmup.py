"""First use is not silent: the kernel warm-up and its notice, checked against numba's own disk
cache (a fresh module compiled in a temporary folder: cold, then cached for a new process)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from kr16kin import jit
from kr16kin.cli import main
from kr16kin.study import warmup as W


def test_every_step_names_compiled_kernels():
    for step in W.STEPS:
        for spec in step.kernels:
            assert isinstance(jit.dispatcher(spec), CPUDispatcher), spec


def test_suite_prewarm_names_compiled_kernels_and_splits_by_time():
    """tests/warm_kernels.py (the suite's compile before the workers): every group names real kernels,
    and the split gives each process about the same expected compile time, each group once."""
    import warm_kernels

    groups = warm_kernels.groups()
    assert {s.name for s in W.STEPS} <= {s.name for s in groups}
    for step in groups:
        for spec in step.kernels:
            assert isinstance(jit.dispatcher(spec), CPUDispatcher), spec
    parts = warm_kernels.split(groups, 2)
    assert sorted(s.name for p in parts for s in p) == sorted(s.name for s in groups)
    loads = [sum(s.cold_s for s in p) for p in parts]
    assert max(loads) - min(loads) <= max(s.cold_s for s in groups)  # greedy longest-first bound


@pytest.fixture()
def fresh_kernel(tmp_path, monkeypatch):
    mod = tmp_path / "k16_fresh_kernel.py"
    mod.write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True)
        def plus_one(x):
            return x + 1.0
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    m = importlib.import_module("k16_fresh_kernel")
    step = W.Step("test kernel", ("k16_fresh_kernel:plus_one",), 0.1, lambda: m.plus_one(1.0))
    yield tmp_path, step
    jit._done.discard(step.name)
    sys.modules.pop("k16_fresh_kernel", None)


def test_notice_once_when_cold_then_silent(fresh_kernel, monkeypatch):
    tmp_path, step = fresh_kernel
    monkeypatch.setattr(W, "STEPS", (step,))
    assert W.cold_steps() == [step]  # nothing in numba's cache yet
    said = []
    W.warm_up(notify=said.append)
    assert said == [W.NOTICE.format(s=0.1)]
    W.warm_up(notify=said.append)
    assert len(said) == 1  # done in this process
    # a new process finds the kernel in numba's disk cache: no notice
    code = (f"import sys; sys.path.insert(0, {str(tmp_path)!r});"
            "from kr16kin.study import warmup as W; import k16_fresh_kernel as m;"
            "s = W.Step('t', ('k16_fresh_kernel:plus_one',), 0.1, lambda: m.plus_one(1.0));"
            "print(len(W.cold_steps([s])))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "0"


def test_warmup_command_reports_every_step(capsys):
    assert main(["warmup"]) == 0
    out = capsys.readouterr().out
    for step in W.STEPS:
        assert step.name in out
    assert "total" in out
    assert W.cold_steps() == []  # all compiled (or loaded) now


def test_each_step_compiles_or_loads_the_kernels_it_names():
    """In a new process, each step leaves its kernels compiled (or loaded from the cache): a step
    whose call misses its kernel would leave it out of the cache and bring the notice back on
    every run (the collision step once called the prefilter with a batch below its minimum)."""
    code = ("from kr16kin import jit\nfrom kr16kin.study import warmup as W\n"
            "for s in W.STEPS:\n"
            "    W.warm_up([s.name], notify=lambda m: None)\n"
            "    missing = [k for k in s.kernels if not jit.dispatcher(k).signatures]\n"
            "    print(s.name, missing)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    lines = out.strip().splitlines()
    assert len(lines) == len(W.STEPS)
    assert all(line.endswith(" []") for line in lines), out


def test_steps_for_a_command():
    from kr16kin import Robot

    kr16 = Robot.kr16()
    assert W.steps_for(kr16, ("analytic",)) == ["forward kinematics", "closed-form IK (OPW family)"]
    assert W.steps_for(kr16, ("numeric",)) == ["forward kinematics"]
    assert W.steps_for(kr16, ("bees",))[-1] == "Bees Algorithm"


@pytest.mark.parametrize("kind, step", [("spherical_2_parallel", "spherical-wrist families"),
                                        ("reversed", "spherical-wrist families"),
                                        ("parallel3_reversed", "three parallel axes"),
                                        ("parallel123", "axes 1-3 parallel")])
def test_steps_for_a_subproblem_family(kind, step, tmp_path):
    """An arm of a subproblem family (IK-Geo's form, tests/hp_arms.py, detected by the family detector) names
    the entries of the kernel module its closed form runs (a reversed chain the same: one module solves both)."""
    from hp_arms import hp_robot, random_hp

    H, P = random_hp(kind, np.random.default_rng(3))
    robot = hp_robot(H, P, tmp_path, kind)
    names = W.steps_for(robot, batch=True)
    assert names == ["forward kinematics", f"closed-form IK ({step})", f"closed-form IK batches ({step})"]
    module = f"kr16kin.ik.closed_form.{robot.family.type.kernel_module}"
    named = {k for s in W.STEPS if s.name in names for k in s.kernels}
    assert {f"{module}:single", f"{module}:batch"} <= named


def test_steps_for_an_arm_without_closed_form():
    from kr16kin import Robot

    p2 = np.pi / 2
    xarm = Robot.from_dh(a=[0, 0.28948866, 0.0775, 0, 0.076, 0], alpha=[-p2, 0, -p2, p2, -p2, 0],
                         d=[0.267, 0, 0, 0.3425, 0, 0.097], theta=[0, -1.3849179, 1.3849179, 0, 0, 0], name="xarm6")
    assert W.steps_for(xarm) == ["forward kinematics", "general 6R IK"]  # its default solver
