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
