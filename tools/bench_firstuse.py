"""First use: ``kr16kin demo`` on an empty kernel cache against the same demo warm, in one run.

Each repeat runs, as separate processes from the shell's point of view (the installed console
script, or ``python -m kr16kin`` without one):

* cold: ``kr16kin demo`` with ``NUMBA_CACHE_DIR`` set to a fresh empty folder, so that every
  kernel the demo uses is compiled (what a new user's first demo does);
* warm: the same demo again with that folder now filled (what every later demo does);
* ``kr16kin ik`` of one pose, a new process with the filled cache (a shell user's single query
  after the first compile), ``--ik-repeats`` times.

The runs write and then use Python's bytecode (``PYTHONDONTWRITEBYTECODE`` is removed from their
environment: an installed package has it, and without it every new process compiles the package's
sources again, a few tenths of a second of each ``kr16kin ik``).

Reported: the median wall time of each, the CPU time of the demo processes (user + system, from
``getrusage`` of the children), the cold/warm ratio against issue 31's goal (at most 1.6x) and the
``kr16kin ik`` median against its goal (at most 1.5 s), with the load average before and after
(a shared machine slows the cold run, which is mostly one-threaded compiling, more than the warm one).

    python tools/bench_firstuse.py [--repeats 1] [--ik-repeats 5] [--out tools/results/bench_firstuse.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The single query timed from the shell (docs/cli.md's example pose).
IK_ARGS = ["ik", "1200", "0", "1400", "0", "90", "0", "--kuka"]


def command() -> list[str]:
    """The console script next to this interpreter, else ``python -m kr16kin``."""
    exe = Path(sys.executable).with_name("kr16kin")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("kr16kin")
    return [found] if found else [sys.executable, "-m", "kr16kin"]


def timed(argv: list[str], cache: Path, cwd: Path) -> tuple[float, float]:
    """Wall and CPU seconds of one run of ``argv`` with ``NUMBA_CACHE_DIR=cache``; raises if it fails."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # a user's install has its bytecode (pip writes it): so do these runs
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    r = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=1, help="cold/warm demo pairs (each cold one on a new cache)")
    ap.add_argument("--ik-repeats", type=int, default=5, help="runs of `kr16kin ik` after the compile")
    ap.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "bench_firstuse.md")
    args = ap.parse_args(argv)

    cmd = command()
    load0 = os.getloadavg()
    cold, warm, cold_cpu, warm_cpu, ik, ik_cpu = [], [], [], [], [], []
    with tempfile.TemporaryDirectory(prefix="kr16kin_firstuse_") as tmp:
        for i in range(args.repeats):
            cache, work = Path(tmp) / f"cache{i}", Path(tmp) / f"work{i}"
            cache.mkdir()
            work.mkdir()
            for label, walls, cpus in (("cold", cold, cold_cpu), ("warm", warm, warm_cpu)):
                w, c = timed([*cmd, "demo", "-q", "-o", str(work / label)], cache, work)
                walls.append(w)
                cpus.append(c)
                print(f"demo {label}: {w:.1f} s wall, {c:.1f} s CPU", flush=True)
            for _ in range(args.ik_repeats):
                w, c = timed([*cmd, *IK_ARGS], cache, work)
                ik.append(w)
                ik_cpu.append(c)
            print(f"kr16kin ik: {' '.join(f'{t:.2f}' for t in ik[-args.ik_repeats:])} s", flush=True)
    load1 = os.getloadavg()

    med = statistics.median
    ratio = med(cold) / med(warm)
    lines = [
        "# First use: the demo on an empty kernel cache against the same demo warm (tools/bench_firstuse.py)",
        "",
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; {platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numba {version('numba')}, kr16kin {version('kr16kin')}; "
        f"load average {load0[0]:.2f} before, {load1[0]:.2f} after (a shared machine).",
        f"Command: `{' '.join(Path(c).name for c in cmd)} demo -q`; cold with `NUMBA_CACHE_DIR` a new empty "
        f"folder, warm with that folder filled; {args.repeats} pair(s); `kr16kin {' '.join(IK_ARGS)}` "
        f"{len(ik)} times after the compile.",
        "",
        "| run | median wall [s] | CPU [s] (median) | goal |",
        "| --- | ---: | ---: | --- |",
        f"| demo, cold cache | {med(cold):.1f} | {med(cold_cpu):.1f} | |",
        f"| demo, warm cache | {med(warm):.1f} | {med(warm_cpu):.1f} | |",
        f"| cold / warm | {ratio:.2f}x | {med(cold_cpu) / med(warm_cpu):.2f}x | at most 1.6x: "
        f"{'met' if ratio <= 1.6 else 'not met'} |",
        f"| `kr16kin ik`, a new process | {med(ik):.2f} | {med(ik_cpu):.2f} | at most 1.5 s: "
        f"{'met' if med(ik) <= 1.5 else 'not met'} |",
        "",
        "Every value: " + "; ".join(f"{n} {' '.join(f'{v:.2f}' for v in vals)}"
                                    for n, vals in (("cold", cold), ("warm", warm), ("ik", ik),
                                                   ("ik CPU", ik_cpu))) + ".",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
