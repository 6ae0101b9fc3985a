"""Compiled kernels: numba's ``njit`` with a disk cache that cannot go stale.

numba's own disk cache (``njit(cache=True)``) decides that a cached kernel is fresh by the
stamp of the kernel's own source file. A kernel that calls a compiled function of another
file, or reads a constant (a tolerance, a layout's slices) defined in another file, keeps
its old machine code after that other file changes: silently stale results.

:func:`njit` here is a drop-in replacement (same arguments) whose cache is keyed by a
stamp covering everything a kernel can depend on: the SHA-256 of its module's source and of
every module of the same package that module imports, transitively (imports anywhere in
the file, read with :mod:`ast`), plus the versions of the package, numba, numpy and Python.
A change in any of them invalidates the cache of every kernel of that module, so a stale
kernel is impossible by construction; a source that did not change keeps its cache (the
first-use compile time, a minute or two, is paid once per change, not once per process).

The cache files live where numba puts them (the module's ``__pycache__``, or
``NUMBA_CACHE_DIR`` when set, or the user cache directory when neither is writable).

Cache policy (the one rule of the package for anything computed once and kept):

* compiled kernels: :func:`njit` with ``cache=True`` (on disk, keyed by :func:`source_stamp`);
* what is derived from one robot (constants vectors of the kernels, label geometry, solver
  instances): :func:`per_robot`, a memo held weakly by the robot, so that it lives exactly as
  long as the robot and is never shared between two robots (even equal ones);
* pure functions of small hashable arguments (file stamps, parsed sources): ``functools.lru_cache``;
* compiling before timing: :func:`warm_up` over :class:`Step` s (one group of kernels each, with
  the call that compiles it), which says so once when some are not in the disk cache yet
  (:func:`cold_steps`); the steps of the package are :data:`kr16kin.study.warmup.STEPS`
  (``kr16kin warmup`` runs them all).
"""

from __future__ import annotations

import ast
import atexit
import functools
import hashlib
import importlib
import subprocess
import sys
import time
import weakref
from collections.abc import Callable, Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any, TypeVar

import numba
import numpy as np
from numba.core import caching, config, types

__all__ = ["njit", "make_njit", "source_stamp", "per_robot", "Step", "cold_steps", "warm_up", "pending", "kill_helpers", "dispatcher",
           "entry_point", "NOTICE"]


def _module_file(package_root: Path, package: str, module: str) -> Path | None:
    """The source file of the absolute module name ``module`` if it lies in ``package``."""
    parts = module.split(".")
    if parts[0] != package:
        return None
    base = package_root.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _statements(tree: ast.Module) -> Iterator[ast.AST]:
    """Every statement of ``tree``, nested ones included, and no expression (an import is a statement;
    the expressions are most of a tree's nodes, which ``ast.walk`` would visit too)."""
    todo: list[ast.AST] = list(tree.body)
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(getattr(node, field, ()))


def _imports(path: Path, package_root: Path, package: str) -> frozenset[Path]:
    """Files of ``package`` that the module at ``path`` imports (anywhere in the file)."""
    st = path.stat()
    return _parsed_imports(path, st.st_mtime_ns, st.st_size, package_root, package)


@functools.lru_cache(maxsize=None)
def _parsed_imports(path: Path, mtime_ns: int, size: int, package_root: Path, package: str) -> frozenset[Path]:
    """:func:`_imports`, each file parsed once per process ((mtime, size) in the key: an edit is re-read)."""
    rel = path.relative_to(package_root).with_suffix("")
    mod_parts = [package, *rel.parts]
    if mod_parts[-1] == "__init__":
        mod_parts = mod_parts[:-1]
        pkg_parts = mod_parts
    else:
        pkg_parts = mod_parts[:-1]
    out: set[Path] = set()
    for node in _statements(ast.parse(path.read_bytes(), str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[:len(pkg_parts) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            names = [prefix] + [f"{prefix}.{a.name}" for a in node.names]  # a name may be a submodule
        for name in names:
            f = _module_file(package_root, package, name)
            if f is not None:
                out.add(f)
    return frozenset(out)


@functools.lru_cache(maxsize=None)
def _closure(path: Path, package_root: Path, package: str) -> tuple[Path, ...]:
    """``path`` and every file of ``package`` it imports, transitively, sorted."""
    seen: set[Path] = set()
    todo = [path]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo.extend(_imports(f, package_root, package) - seen)
    return tuple(sorted(seen))


@functools.lru_cache(maxsize=None)
def _file_hash(path: Path, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(path.read_bytes()).digest()  # (mtime, size) in the key: an edit is re-read


def source_stamp(path: str | Path, package_root: str | Path, package: str, version: str = "") -> str:
    """The cache stamp of the module at ``path``: a SHA-256 over its source, the sources of
    every module of ``package`` (rooted at ``package_root``) it imports, transitively, and the
    versions of ``package`` (``version``), numba, numpy and Python."""
    root = Path(package_root).resolve()
    h = hashlib.sha256(f"{package} {version}; numba {numba.__version__}; numpy {np.__version__}; "
                       f"{sys.version}".encode())
    for f in _closure(Path(path).resolve(), root, package):
        st = f.stat()
        h.update(str(f.relative_to(root)).encode())
        h.update(_file_hash(f, st.st_mtime_ns, st.st_size))
    return h.hexdigest()


def _call_template(disp: Any, args: tuple[Any, ...], kws: dict[str, Any]) -> Any:
    """``disp.get_call_template`` (how a compiled caller's call of ``disp`` is typed) on the
    arguments' non-literal types: one signature for every call site. numba's own compiles the
    callee for the types the call site has at that moment, a literal among them (``f(x, 20)``,
    ``f(False)``, or a counter ``n = 0`` the caller's type inference has not yet widened to
    ``int64``), then again for the widened type: a kernel compiled twice."""
    return type(disp).get_call_template(disp, tuple(types.unliteral(a) for a in args),
                                        {k: types.unliteral(v) for k, v in kws.items()})


def make_njit(package_root: str | Path, package: str, version: str = "") -> Callable[..., Any]:
    """An ``njit`` whose ``cache=True`` uses :func:`source_stamp` over ``package`` as the freshness stamp."""
    root = Path(package_root).resolve()

    class _Stamped:
        """Mixin: numba's locators, with the closure's stamp instead of the file's."""

        def get_source_stamp(self) -> str:
            return source_stamp(self._py_file, root, package, version)  # type: ignore[attr-defined]

    locators = [type(f"Stamped{c.__name__}", (_Stamped, c), {})
                for c in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                          caching.UserWideCacheLocator)]

    class _Impl(caching.CompileResultCacheImpl):
        _locator_classes = locators

    class _Cache(caching.FunctionCache):
        _impl_class = _Impl

    def njit(*args: Any, **kwargs: Any) -> Any:
        cache = kwargs.pop("cache", False)

        def decorate(func: Callable[..., Any]) -> Any:
            disp = numba.njit(**kwargs)(func)
            if not config.DISABLE_JIT:
                if cache:
                    disp._cache = _Cache(func)  # what Dispatcher.enable_caching does, with our cache class
                disp.get_call_template = functools.partial(_call_template, disp)
            return disp

        if args and callable(args[0]) and len(args) == 1:
            return decorate(args[0])
        if args:
            raise TypeError("njit takes keyword options only (signatures are not used in kr16kin)")
        return decorate

    return njit


def _version() -> str:
    try:
        return version("kr16kin")
    except Exception:  # noqa: BLE001 - a source checkout without metadata: the sources still key the cache
        return "unknown"


#: ``numba.njit`` for kr16kin's kernels: ``cache=True`` keyed by the sources (module docstring).
njit = make_njit(Path(__file__).parent, "kr16kin", _version())


_K = TypeVar("_K")
_V = TypeVar("_V")


def per_robot(fn: Callable[[_K], _V]) -> Callable[[_K], _V]:
    """``fn(robot)`` computed once per robot and kept as long as the robot lives (weakly keyed).

    The memo is ``wrapper.cache`` (a :class:`weakref.WeakKeyDictionary`).
    """
    cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    @functools.wraps(fn)
    def wrapper(robot: _K) -> _V:
        v = cache.get(robot)
        if v is None:
            v = cache.setdefault(robot, fn(robot))
        return v

    wrapper.cache = cache  # type: ignore[attr-defined]
    return wrapper


@dataclass(frozen=True)
class Step:
    """One group of kernels: the dispatchers it compiles (``"module:function"``, checked against numba's
    cache index), about how long that takes cold [s], and the call that compiles it; ``with_step``: a
    step whose kernels its call compiles too (:func:`warm_up` keeps the two in one process)."""

    name: str
    kernels: tuple[str, ...]
    cold_s: float
    run: Callable[[], Any]
    with_step: str = ""


#: Printed once on stderr before kernels are compiled (``{s}``: the expected seconds).
NOTICE = "kr16kin: compiling kernels on first use (about {s:.0f} s on an idle 2-core machine, longer on a busy one; cached afterwards)"

_done: set[str] = set()


def dispatcher(spec: str) -> Any:
    """The compiled function ``"module:function"``."""
    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def entry_point(kernel: Any, args: tuple[Any, ...]) -> Any:
    """The compiled entry of ``kernel`` for the types of ``args``, compiled (or loaded) by calling it
    with them: calling the entry skips numba's type dispatch, half a microsecond a call with five
    arguments (a single-pose IK call's hot path). The entry trusts its arguments to be of exactly
    those types (an array of another dtype, layout or dimension is read wrongly): only for callers
    that guarantee them. ``kernel`` itself when numba keeps its entries elsewhere."""
    kernel(*args)
    try:
        return kernel.overloads[tuple(map(numba.typeof, args))].entry_point
    except (AttributeError, KeyError, TypeError):  # numba internals moved: the dispatcher, correct and slower
        return kernel


def _cached(spec: str) -> bool:
    """Whether numba's disk cache holds a compiled version of ``spec`` for its current source."""
    d = dispatcher(spec)
    if d.signatures:  # already compiled or loaded in this process
        return True
    try:
        return bool(d._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals moved: assume not cached (at worst one extra notice)
        return False


def cold_steps(steps: Iterable[Step]) -> list[Step]:
    """The steps whose kernels are neither compiled in this process nor in the disk cache."""
    return [s for s in steps if s.name not in _done and not all(_cached(k) for k in s.kernels)]


def _importable(fn: Callable[[], Any]) -> str | None:
    """``"module:name"`` of a module-level function (what a new process can import and call), else None."""
    module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
    if not module or not name.isidentifier() or getattr(sys.modules.get(module), name, None) is not fn:
        return None
    return f"{module}:{name}"


#: A helper process's program: call each ``module:function`` of its arguments (they compile kernels
#: into numba's disk cache, which the calling process then loads), printing each one's spec when done.
_HELPER = ("import importlib, sys\n"
           "for spec in sys.argv[1:]:\n"
           "    module, name = spec.split(':')\n"
           "    getattr(importlib.import_module(module), name)()\n"
           "    print(spec, flush=True)\n")


def _start_helpers(cold: Sequence[Step], workers: int,
                   later: Collection[str] = ()) -> tuple[list[subprocess.Popen], set[str]]:
    """Compile the ``cold`` steps over ``workers`` processes: this one keeps the largest share
    (greedy on ``cold_s``), each other share goes to a new process; with ``later`` (names of steps
    needed only after the others), this one keeps every other step and the helpers share those
    (each helper's in the order of ``cold``). Returns those processes and the names of the steps
    they compile."""
    units: dict[str, list[Step]] = {}  # a step with the step it compiles too: one unit, one process
    for s in cold:
        units.setdefault(s.with_step if any(c.name == s.with_step for c in cold) else s.name, []).append(s)
    shares: list[list[Step]] = [[] for _ in range(workers)]
    late = [u for u in units.values() if all(s.name in later for s in u)]
    if late and workers > 1:
        shares[0] = [s for u in units.values() if u not in late for s in u]
    for unit in sorted(late or units.values(), key=lambda u: -sum(s.cold_s for s in u)):
        min(shares[1:] if late else shares, key=lambda sh: sum(x.cold_s for x in sh)).extend(unit)
    order = {s.name: i for i, s in enumerate(cold)}
    procs: list[subprocess.Popen] = []
    names: set[str] = set()
    for share in shares[1:]:
        share.sort(key=lambda s: order[s.name])
        specs = [_importable(s.run) for s in share]
        if share and all(specs):
            procs.append(subprocess.Popen([sys.executable, "-c", _HELPER, *specs],  # type: ignore[list-item]
                                          stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True))
            names.update(s.name for s in share)
    return procs, names


class _Helper:
    """A helper process and the specs of its steps it has not yet reported done."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.left = set(proc.args[3:]) if isinstance(proc.args, list) else set()

    def wait(self, spec: str | None = None) -> None:
        """Until the helper has reported ``spec`` done, or has ended (``None``: until it ends)."""
        out = self.proc.stdout
        while out is not None and (spec is None or spec in self.left):
            line = out.readline()
            if not line:  # ended (done, or failed: its steps not reported are then compiled here)
                break
            self.left.discard(line.strip())
        if spec is None or out is None or spec in self.left:
            self.proc.wait()
            self.left.clear()

    def kill(self, wait: bool = True) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            if wait:
                self.proc.wait()


#: Steps a helper process compiles after :func:`warm_up` returned (its ``later``): name -> (helper, spec).
_pending: dict[str, tuple[_Helper, str]] = {}


def kill_helpers(*, wait: bool = False) -> None:
    """Kill every background helper process (a helper of :func:`warm_up`'s ``later``, still compiling a step
    nobody may ask for). ``wait``: until each has ended, as at this process's exit; without it (the default)
    they are killed at once, for a process about to end by ``os._exit``, which runs no ``atexit`` handler
    (the CLI's second signal, :mod:`kr16kin.cli.interrupts`)."""
    for helper, _ in list(_pending.values()):
        helper.kill(wait=wait)
    _pending.clear()


atexit.register(kill_helpers, wait=True)  # no helper outlives this process


def pending(name: str) -> bool:
    """Whether the step ``name`` is being compiled in the background (a helper of :func:`warm_up`'s ``later``)."""
    return name in _pending


def warm_up(steps: Sequence[Step], *, notify: Callable[[str], None] | None = None,
            again: bool = False, workers: int = 1, later: Collection[str] = ()) -> dict[str, float]:
    """Run ``steps`` (those not yet run in this process, unless ``again``); ``{name: seconds}``.

    ``notify`` (default: a line on stderr) gets :data:`NOTICE` once if any of them is cold.
    ``workers`` > 1: the cold steps are compiled in up to that many processes at once (this one
    and helpers filling numba's disk cache; a step's call must then be a module-level function),
    and the helpers' steps run here after them (loading what they compiled: their seconds are
    the load's). A helper that fails costs only time: its steps are then compiled here.
    ``later``: names of steps needed only after the others: with helpers, those are theirs and
    this returns once its own are done, without them (not in the result); the helpers go on
    compiling in the background, and a later call of :func:`warm_up` with such a step waits for
    its helper to report it done, then runs it here (a load). A step already compiling in the
    background is never compiled here as well.
    """
    steps = [s for s in steps if again or s.name not in _done]
    cold = cold_steps([s for s in steps if s.name not in _pending])
    procs: list[subprocess.Popen] = []
    theirs: set[str] = set()
    if cold:
        say = notify or (lambda msg: print(msg, file=sys.stderr, flush=True))
        say(NOTICE.format(s=sum(s.cold_s for s in cold)))
        if workers > 1 and len(cold) > 1:
            procs, theirs = _start_helpers(cold, min(workers, len(cold)), later)
    helpers = {}
    for p in procs:
        h = _Helper(p)
        for spec in h.left:
            helpers[spec] = h
    background = {s.name for s in steps if s.name in theirs and s.name in later}
    for s in steps:
        if s.name in background:
            _pending[s.name] = (helpers[_importable(s.run)], _importable(s.run))  # type: ignore[index]
    times = {}
    try:
        for s in ([s for s in steps if s.name not in theirs and s.name not in _pending]
                  + [s for s in steps if s.name not in background and (s.name in theirs or s.name in _pending)]):
            if s.name in theirs:  # this process's share done: the helper's next
                helpers[_importable(s.run)].wait(_importable(s.run))  # type: ignore[index]
            elif s.name in _pending:  # compiling in the background since an earlier call
                helper, spec = _pending.pop(s.name)
                helper.wait(spec)
                if not any(helper is other for other, _ in _pending.values()):
                    helper.wait()  # its last step: it has ended or is ending
            t = time.perf_counter()
            s.run()
            times[s.name] = time.perf_counter() - t
            _done.add(s.name)
        for h in set(helpers.values()):
            if not any(h is other for other, _ in _pending.values()):
                h.wait()  # every step of it run here: it has ended or is ending
    except BaseException:  # interrupted: no helper outlives this process
        for h in set(helpers.values()):
            h.kill()
        kill_helpers(wait=True)
        raise
    return times
