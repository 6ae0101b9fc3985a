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

    python tools/bench_firstuse.py [--repeats 1] [--ik-repeats 5] [--code DIR ...] [--out tools/results/bench_firstuse.md]

``--code DIR`` (several: compared, interleaved in each repeat) runs a ``kr16kin`` source tree in ``DIR``
instead of the installed package: a before/after comparison in one run on one machine state.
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


def timed(argv: list[str], cache: Path, cwd: Path, code: Path | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of one run of ``argv`` with ``NUMBA_CACHE_DIR=cache`` (and the package
    imported from ``code``, a folder holding a ``kr16kin`` source tree, if given); raises if it fails."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    if code is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(code), *filter(None, [env.get("PYTHONPATH")])])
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
    ap.add_argument("--code", type=Path, action="append", default=[], metavar="DIR",
                    help="a folder holding a kr16kin source tree to run instead of the installed one (put first "
                         "on PYTHONPATH); several: compared, interleaved in each repeat (default: the installed)")
    ap.add_argument("--out", type=Path, default=ROOT / "tools" / "results" / "bench_firstuse.md",
                    help="results file: a new section is appended")
    args = ap.parse_args(argv)

    cmd = command()
    codes: list[Path | None] = list(args.code) or [None]
    load0 = os.getloadavg()
    cold: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    warm: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    cold_cpu: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    warm_cpu: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    ik: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    ik_cpu: dict[int, list[float]] = {i: [] for i in range(len(codes))}
    loads: list[float] = []
    with tempfile.TemporaryDirectory(prefix="kr16kin_firstuse_") as tmp:
        for i in range(args.repeats):
            for k, code in enumerate(codes):
                cache, work = Path(tmp) / f"cache{i}_{k}", Path(tmp) / f"work{i}_{k}"
                cache.mkdir()
                work.mkdir()
                for label, walls, cpus in (("cold", cold[k], cold_cpu[k]), ("warm", warm[k], warm_cpu[k])):
                    loads.append(os.getloadavg()[0])
                    w, c = timed([*cmd, "demo", "-q", "-o", str(work / label)], cache, work, code)
                    walls.append(w)
                    cpus.append(c)
                    print(f"{code or 'installed'}: demo {label}: {w:.1f} s wall, {c:.1f} s CPU "
                          f"(load {loads[-1]:.2f})", flush=True)
                for _ in range(args.ik_repeats):
                    w, c = timed([*cmd, *IK_ARGS], cache, work, code)
                    ik[k].append(w)
                    ik_cpu[k].append(c)
                print(f"kr16kin ik: {' '.join(f'{t:.2f}' for t in ik[k][-args.ik_repeats:])} s", flush=True)
    load1 = os.getloadavg()

    med = statistics.median

    def m(v: list[float], f: str = ".1f") -> str:
        return format(med(v), f) if v else "-"

    lines = [
        f"## {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} (tools/bench_firstuse.py)",
        "",
        f"{platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numba {version('numba')}, kr16kin {version('kr16kin')}; "
        f"load average {load0[0]:.2f} before, {load1[0]:.2f} after, {min(loads):.2f}-{max(loads):.2f} at the "
        f"demos' starts (a shared machine).",
        f"Command: `{' '.join(Path(c).name for c in cmd)} demo -q`; cold with `NUMBA_CACHE_DIR` a new empty "
        f"folder, warm with that folder filled; {args.repeats} pair(s) per code, the codes interleaved; "
        f"`kr16kin {' '.join(IK_ARGS)}` {args.ik_repeats} times after each pair.",
        "",
        "| code | demo cold wall / CPU [s] | demo warm wall / CPU [s] | cold / warm (wall) | goal at most 1.6x "
        "| `kr16kin ik` wall / CPU [s] |",
        "| --- | ---: | ---: | ---: | --- | ---: |",
    ]
    for k, code in enumerate(codes):
        ratio = med(cold[k]) / med(warm[k])
        lines.append(f"| {code or 'installed'} | {m(cold[k])} / {m(cold_cpu[k])} | {m(warm[k])} / {m(warm_cpu[k])} "
                     f"| {ratio:.2f}x | {'met' if ratio <= 1.6 else 'not met'} | {m(ik[k], '.2f')} / "
                     f"{m(ik_cpu[k], '.2f')} |")
    lines += ["", "Every value (medians above): " + "; ".join(
        f"{code or 'installed'}: cold {' '.join(f'{v:.1f}' for v in cold[k])}, warm "
        f"{' '.join(f'{v:.1f}' for v in warm[k])}, ratios "
        f"{' '.join(f'{c / w:.2f}' for c, w in zip(cold[k], warm[k]))}" for k, code in enumerate(codes)) + ".", ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("a") as f:
        f.write("\n" + "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
