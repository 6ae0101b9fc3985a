"""kr16kin.jit: the kernels' disk cache cannot go stale.

A throw-away package in ``tmp_path`` holds a kernel ``f`` calling a compiled function ``g`` of
another file, once with kr16kin's ``njit`` and once with numba's own (the control). Each step
runs in a fresh interpreter (what a cache is for); after ``g``'s file changes, numba's own
cache keeps the old machine code (the bug this module exists for) and kr16kin's does not.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from kr16kin.jit import source_stamp

ROOT = Path(__file__).parent.parent

A = '''
from pathlib import Path
from numba import njit as numba_njit
from kr16kin.jit import make_njit
from .b import g

njit = make_njit(Path(__file__).parent, "stalepkg")


@njit(cache=True)
def f(x):
    return g(x) + 1.0


@numba_njit(cache=True)
def f_numba(x):
    return g(x) + 1.0
'''

B = '''
from numba import njit


@njit
def g(x):
    return {factor} * x
'''

RUN = '''
import json
from stalepkg.a import f, f_numba
print(json.dumps({"f": f(1.0), "f_numba": f_numba(1.0), "hits": sum(f.stats.cache_hits.values())}))
'''


def _run(tmp_path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(ROOT)])
    out = subprocess.run([sys.executable, "-c", RUN], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_changed_source_of_a_callee_in_another_file_is_recompiled(tmp_path):
    pkg = tmp_path / "stalepkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(A)
    (pkg / "b.py").write_text(B.format(factor="2.0"))
    first = _run(tmp_path)
    assert first == {"f": 3.0, "f_numba": 3.0, "hits": 0}
    again = _run(tmp_path)
    assert again["hits"] == 1 and again["f"] == 3.0  # unchanged sources: loaded from the cache
    stamp = source_stamp(pkg / "a.py", pkg, "stalepkg")
    (pkg / "b.py").write_text(B.format(factor="5.0"))  # same size, new content: only the callee's file
    assert source_stamp(pkg / "a.py", pkg, "stalepkg") != stamp
    changed = _run(tmp_path)
    assert changed["f_numba"] == 3.0  # the control: numba's own cache is stale (still 2 * x + 1)
    assert changed["f"] == 6.0 and changed["hits"] == 0  # ours recompiled: 5 * x + 1


def test_stamp_covers_the_transitive_imports_of_the_kernel_modules():
    kernels = ROOT / "kr16kin" / "ik" / "closed_form" / "kernels.py"
    from kr16kin.jit import _closure

    files = {p.name for p in _closure(kernels.resolve(), (ROOT / "kr16kin").resolve(), "kr16kin")}
    assert {"kernels.py", "jit.py", "tolerances.py", "layout.py", "refine.py"} <= files


def test_every_compiled_kernel_of_the_package_goes_through_kr16kin_jit():
    """No module of the package decorates with numba's own ``njit`` (whose disk cache goes stale
    across modules): a direct scan of the sources."""
    offenders = []
    for p in sorted((ROOT / "kr16kin").rglob("*.py")):
        if p.name == "jit.py":
            continue
        text = p.read_text()
        if "from numba import njit" in text or "numba.njit" in text or "@numba.jit" in text:
            offenders.append(str(p.relative_to(ROOT)))
    assert not offenders


def test_one_signature_per_callee_whatever_literals_its_callers_pass():
    """A compiled callee is compiled once for its arguments' types, not once more per literal a call
    site passes (a constant, or a counter the caller's type inference first sees as the literal 0):
    numba's own ``njit`` (the control) compiles ``g`` four times for these three callers."""
    import numba

    from kr16kin.jit import njit

    def make(decorate):
        g = decorate(lambda x, n: x * n)

        @decorate
        def const(x):
            return g(x, 3)

        @decorate
        def counter(x, m):
            k = 0
            for _ in range(m):
                k += 1
            return g(x, k)

        @decorate
        def flag(x):
            return g(x, True)

        return g, (const(2.0), counter(2.0, 4), flag(2.0))

    g, values = make(njit)
    g_numba, values_numba = make(numba.njit)
    assert values == values_numba == (6.0, 8.0, 2.0)
    assert len(g_numba.signatures) == 4  # numba's own: the literals 3, 0 (the counter), True, and int64
    assert [tuple(map(str, s)) for s in g.signatures] in ([("float64", "int64"), ("float64", "bool")],
                                                           [("float64", "bool"), ("float64", "int64")])


HELPED = '''
from numba import njit


@njit(cache=True)
def kernel_a(x):
    return x + 1.0


@njit(cache=True)
def kernel_b(x):
    return x + 2.0


def step_a():
    kernel_a(1.0)


def step_b():
    kernel_b(1.0)
'''


def test_warm_up_compiles_cold_steps_in_helper_processes(tmp_path, monkeypatch):
    """``workers=2``: one of two cold steps is compiled by a helper process into numba's disk
    cache, and this process then loads it (a cache hit, no compile) and compiles the other."""
    import importlib

    from kr16kin import jit

    (tmp_path / "k16_helped.py").write_text(HELPED)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), str(ROOT)]))  # for the helper
    m = importlib.import_module("k16_helped")
    steps = [jit.Step("k16 a", ("k16_helped:kernel_a",), 2.0, m.step_a),
             jit.Step("k16 b", ("k16_helped:kernel_b",), 1.0, m.step_b)]
    try:
        said: list[str] = []
        times = jit.warm_up(steps, notify=said.append, workers=2)
        assert len(said) == 1 and set(times) == {"k16 a", "k16 b"}
        assert sum(m.kernel_a.stats.cache_misses.values()) == 1  # the largest share: compiled here
        assert sum(m.kernel_b.stats.cache_hits.values()) == 1  # the helper's: loaded
        assert sum(m.kernel_b.stats.cache_misses.values()) == 0
    finally:
        for s in steps:
            jit._done.discard(s.name)
        sys.modules.pop("k16_helped", None)


def test_warm_up_keeps_a_step_with_the_step_it_compiles_too(monkeypatch):
    """A step naming ``with_step`` goes to the process of that step (its call compiles that step's
    kernels too: in another process they would be compiled twice). No process is started here."""
    import subprocess as sp

    from kr16kin import jit

    big = jit.Step("big", (), 10.0, os.getpid)
    small = jit.Step("small", (), 6.0, os.getpid)
    rides = jit.Step("rides", (), 5.0, os.getpid, "big")
    started: list[list[str]] = []
    monkeypatch.setattr(sp, "Popen", lambda argv, **kwargs: started.append(argv[3:]))
    procs, theirs = jit._start_helpers([big, small, rides], 2)
    assert theirs == {"small"}  # greedy alone would have sent "rides" (5 s) to join "small" (6 s)
    assert started == [["posix:getpid"]]
    rides_alone = jit.Step("rides", (), 5.0, os.getpid)
    started.clear()
    assert jit._start_helpers([big, small, rides_alone], 2)[1] == {"small", "rides"}  # the control


def test_warm_up_leaves_later_steps_compiling_in_the_background(tmp_path, monkeypatch):
    """``later``: the helper's step is not waited for (warm_up returns with this process's step done and
    the other pending); a later warm_up of it waits for the helper's report, then loads what the helper
    compiled (a cache hit, no compile here)."""
    import importlib

    from kr16kin import jit

    (tmp_path / "k16_later.py").write_text(HELPED)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), str(ROOT)]))  # for the helper
    m = importlib.import_module("k16_later")
    a = jit.Step("k16 later a", ("k16_later:kernel_a",), 1.0, m.step_a)
    b = jit.Step("k16 later b", ("k16_later:kernel_b",), 5.0, m.step_b)  # the larger: a helper's all the same
    try:
        times = jit.warm_up([a, b], notify=lambda msg: None, workers=2, later={"k16 later b"})
        assert set(times) == {"k16 later a"} and jit.pending("k16 later b") and not jit.pending("k16 later a")
        assert sum(m.kernel_a.stats.cache_misses.values()) == 1 and not m.kernel_b.signatures  # not touched here
        said: list[str] = []
        assert set(jit.warm_up([a, b], notify=said.append, workers=2)) == {"k16 later b"}
        assert not said and not jit.pending("k16 later b")  # waited for, not announced or compiled again
        assert sum(m.kernel_b.stats.cache_hits.values()) == 1 and sum(m.kernel_b.stats.cache_misses.values()) == 0
    finally:
        jit.kill_helpers(wait=True)
        for s in (a, b):
            jit._done.discard(s.name)
        sys.modules.pop("k16_later", None)


def test_later_steps_go_to_the_helpers_and_the_others_stay(monkeypatch):
    """With ``later``, this process keeps every step not named (whatever their sizes) and the helpers get
    the named ones, each helper's in the given order; no process is started here."""
    import subprocess as sp

    from kr16kin import jit

    now = jit.Step("now", (), 1.0, os.getpid)
    first = jit.Step("first", (), 2.0, os.getcwd)
    second = jit.Step("second", (), 9.0, os.getppid)
    started: list[list[str]] = []
    monkeypatch.setattr(sp, "Popen", lambda argv, **kwargs: started.append(argv[3:]))
    procs, theirs = jit._start_helpers([now, first, second], 2, {"first", "second"})
    assert theirs == {"first", "second"}
    assert started == [["posix:getcwd", "posix:getppid"]]
