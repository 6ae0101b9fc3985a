"""Running ``kr16kin`` commands and Python examples as separate processes under a time and a memory cap, files checksummed.

:func:`run_many` starts one driver process that imports the command line and loads the
kernels once, then forks one child per command: each child is its own process (its own exit
status, stdout and stderr files, ``RLIMIT_AS`` cap, ``alarm`` time cap) running
``kr16kin.cli.main(argv)`` as the console script does, so that dozens of commands cost one
start-up instead of one each. :func:`run_code` does the same for Python sources, each child
running its source as ``python -c`` would (a fresh ``__main__`` namespace, ``sys.argv ==
["-c"]``, exit status 1 and the traceback on stderr for an uncaught exception) in a folder of
its own: the children share nothing but what the driver imported before the forks. :func:`script`
runs the real console script (start-up included) for the signal tests.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

#: Address-space cap of each command [bytes] (numba/LLVM and Pinocchio map about 1.5 GB of it).
MEMORY_CAP = 4 * 2**30

_DRIVER = r"""
import json, os, resource, signal, sys, time, traceback
from kr16kin.cli import build_parser, main
from kr16kin.cli.common import prepare
from kr16kin import Robot
build_parser()                       # every command module imported once, before the forks
prepare(Robot.kr16(), ("analytic",))  # kernels loaded once
cases, out, cap = json.load(open(sys.argv[1])), sys.argv[2], int(sys.argv[3])
results = []
for case in cases:
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:
        code = 99
        try:
            os.chdir(case["cwd"])
            for fd, name in ((1, case["stdout"]), (2, case["stderr"])):
                os.dup2(os.open(name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), fd)
            if cap:
                soft, hard = resource.getrlimit(resource.RLIMIT_AS)
                resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
            signal.alarm(case["timeout"])  # SIGALRM's default action ends the child
            if case.get("cpu"):  # a cap on CPU seconds too (SIGXCPU ends the child): the same on a loaded machine
                resource.setrlimit(resource.RLIMIT_CPU, (case["cpu"], resource.getrlimit(resource.RLIMIT_CPU)[1]))
            if "code" in case:  # as `python -c code`: a fresh __main__, exit 1 with the traceback
                sys.argv = ["-c"]
                try:
                    exec(compile(case["code"], case["name"], "exec"), {"__name__": "__main__", "__builtins__": __builtins__})
                    code = 0
                except SystemExit as exc:
                    code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
                except BaseException:
                    code = 1
                    traceback.print_exc()
            else:
                try:
                    code = main(case["argv"])
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else 2
        except BaseException:
            traceback.print_exc()
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    results.append({"status": status, "seconds": time.monotonic() - t0})
json.dump(results, open(out, "w"))
"""


@dataclass
class Run:
    """One command's outcome: ``code`` (``-N`` when ended by signal N), its output, its time."""

    argv: list[str]
    code: int
    stdout: str
    stderr: str
    seconds: float

    @property
    def lines(self) -> list[str]:
        """The non-empty lines of stderr."""
        return [line for line in self.stderr.splitlines() if line.strip()]


def run_many(cases: list[list[str]], cwd: Path, *, timeout: int = 60, memory: int = MEMORY_CAP) -> list[Run]:
    """Each ``argv`` of ``cases`` as a forked ``kr16kin`` process in ``cwd`` (module doc)."""
    work = cwd / ".runs"
    work.mkdir()
    spec = [{"argv": argv, "cwd": str(cwd), "stdout": str(work / f"{i}.out"), "stderr": str(work / f"{i}.err"),
             "timeout": timeout} for i, argv in enumerate(cases)]
    runs = _drive(spec, work, timeout * len(cases), memory)
    for p in work.iterdir():
        p.unlink()
    work.rmdir()
    return runs


def run_code(sources: dict[str, str], folder: Path, *, cpu: int = 600, timeout: int = 3600,
             memory: int = 0) -> dict[str, Run]:
    """Each ``{name: source}`` of ``sources`` as a forked Python process (module doc), in its own empty
    folder under ``folder`` (made here), capped at ``cpu`` CPU seconds and ``timeout`` wall seconds (a cold
    example compiling kernels on a machine shared with a dozen processes took over 600 s of wall time for
    far less CPU); ``memory`` 0: no address-space cap. ``Run.argv`` is ``["-c", name]``."""
    spec = []
    for i, (name, code) in enumerate(sources.items()):
        cwd = folder / f"example{i}"
        cwd.mkdir(parents=True)
        spec.append({"name": name, "code": code, "argv": ["-c", name], "cwd": str(cwd),
                     "stdout": str(folder / f"example{i}.out"), "stderr": str(folder / f"example{i}.err"),
                     "timeout": timeout, "cpu": cpu})
    work = folder / ".runs"
    work.mkdir()
    return dict(zip(sources, _drive(spec, work, timeout * len(spec), memory)))


def _drive(spec: list[dict], work: Path, timeout: int, memory: int) -> list[Run]:
    """Run the cases of ``spec`` through :data:`_DRIVER` (one process, one fork per case)."""
    (work / "cases.json").write_text(json.dumps(spec))
    subprocess.run([sys.executable, "-c", _DRIVER, str(work / "cases.json"), str(work / "results.json"),
                    str(memory)], check=True, timeout=60 + timeout)
    results = json.loads((work / "results.json").read_text())
    runs = []
    for s, r in zip(spec, results):
        code = os.waitstatus_to_exitcode(r["status"])
        runs.append(Run(s["argv"], code, Path(s["stdout"]).read_text(errors="replace"),
                        Path(s["stderr"]).read_text(errors="replace"), r["seconds"]))
    return runs


def script(argv: list[str], cwd: Path, **popen: object) -> subprocess.Popen:
    """The ``kr16kin`` console script of this environment, started in ``cwd`` (pipes for stdout and stderr)."""
    exe = Path(sys.executable).with_name("kr16kin")
    return subprocess.Popen([str(exe), *argv], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_cap, **popen)  # type: ignore[call-overload]


def _cap() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, resource.getrlimit(resource.RLIMIT_AS)[1]))


def checksums(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (relative names), FIFOs and devices named by their kind."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink() or not p.exists():
            out[rel] = "link"
        elif p.is_fifo():
            out[rel] = "fifo"
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif p.is_dir():
            out[rel] = "dir"
    return out
