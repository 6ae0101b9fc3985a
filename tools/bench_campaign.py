"""Benchmark: reading a large measurement campaign, and ``kr16kin errormodel eval`` on it.

A campaign of ``--rows`` configurations (2e6 by default, about 340 MB of CSV written the way
``write_campaign`` writes it: ``repr`` of every float) of a simulated KR 16-2, and a Fourier
model (r = 3) fitted on 300 other configurations. Each variant runs in a fresh Python process
and reports the time of its work (imports excluded) and the peak of its resident memory during
that work above what it held before (Linux ``VmHWM``, reset through ``/proc/self/clear_refs``),
with the whole process's peak (``ru_maxrss`` of ``os.wait4``); medians of ``--repeats`` runs, the variants
interleaved, after one uncounted ``eval`` per
tree (which compiles that tree's kernels):

* ``read_campaign``: the reader of this tree, and of the baseline tree;
* ``errormodel eval``: the whole command (read, FK and model on every row, statistics).

The baseline tree is ``--baseline`` (a git revision: 948c225, the layout before this work,
whose reader is the pure-Python one), exported with ``git archive`` into a temporary folder;
both trees use the same Python. The memory of the work is compared with the file size. Results:
``tools/results/bench_campaign.md``.

    python tools/bench_campaign.py [--rows 2000000] [--repeats 3] [--baseline 948c225]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "tools" / "results"

#: The child program: ``setup`` (imports), then ``work``, measured from inside: wall time, the resident memory
#: before the work and its peak during the work (Linux: ``VmHWM`` reset through ``/proc/self/clear_refs``).
CHILD = """
import json, sys, time
def rss():
    d = dict(line.split(":", 1) for line in open("/proc/self/status") if ":" in line)
    return int(d["VmRSS"].split()[0]) / 1024, int(d["VmHWM"].split()[0]) / 1024
{setup}
before = rss()[0]
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak restarts from the current size
t = time.perf_counter()
{work}
wall = time.perf_counter() - t
print(json.dumps({{"before_MB": before, "peak_MB": rss()[1], "work_s": wall}}))
"""
READ = CHILD.format(setup="from kr16kin.accuracy.campaign import read_campaign",
                    work="c = read_campaign(sys.argv[1])")
EVAL = CHILD.format(setup="from kr16kin.cli import main",
                    work="assert main(['errormodel', 'eval', sys.argv[2], sys.argv[1]]) == 0")


def write_big(path: Path, rows: int, seed: int = 1, block: int = 100_000) -> None:
    """A campaign of ``rows`` simulated measurements, written in blocks (degrees, millimetres, repr floats)."""
    from kr16kin.accuracy.simulate import SimulatedArm

    arm = SimulatedArm.create(seed=0)
    with path.open("w") as f:
        f.write("# kr16kin benchmark campaign\nq1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,x_mm,y_mm,z_mm\n")
        for k in range(0, rows, block):
            c = arm.campaign(min(block, rows - k), seed=seed + k)
            for a, b in zip(np.degrees(c.q), c.positions * 1e3):
                f.write(",".join(repr(float(v)) for v in (*a, *b)) + "\n")


def baseline_tree(rev: str, into: Path) -> Path:
    """``kr16kin`` of git revision ``rev`` as an importable source tree (its URDF package placed inside)."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "kr16kin", "urdf"], check=True,
                          capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=data, check=True)
    (into / "kr16kin" / "urdf").mkdir(exist_ok=True)
    for f in (into / "urdf").glob("*.urdf"):
        shutil.copy(f, into / "kr16kin" / "urdf" / f.name)
    (into / "kr16kin" / "urdf" / "__init__.py").write_text("")
    return into


def measure(code: str, args: list[str], tree: Path | None) -> dict[str, float]:
    """Run ``python -c code args`` in a fresh process: its own report plus wall time and ``ru_maxrss`` [MB]."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", code, *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, cwd=tempfile.gettempdir(), text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"the child exited with {proc.returncode}")
    report = json.loads(out.strip().splitlines()[-1])
    return {**report, "wall_s": time.perf_counter() - t, "maxrss_MB": usage.ru_maxrss / 1024.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=2_000_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", default="948c225")
    ap.add_argument("--keep", metavar="DIR", help="write the campaign here and keep it (reused when present)")
    args = ap.parse_args()
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="kr16kin-bench-campaign-"))
    work.mkdir(parents=True, exist_ok=True)
    csv = work / f"campaign_{args.rows}.csv"
    if not csv.exists():
        t = time.perf_counter()
        write_big(csv, args.rows)
        print(f"wrote {csv} ({csv.stat().st_size / 1e6:.0f} MB) in {time.perf_counter() - t:.0f} s", flush=True)
    model = work / "model.json"
    if not model.exists():
        from kr16kin.cli import main as cli

        assert cli(["errormodel", "simulate", "-n", "300", "--seed", "7", "-o", str(work / "train.csv")]) == 0
        assert cli(["errormodel", "fit", str(work / "train.csv"), "--harmonics", "3", "-o", str(model)]) == 0
    base = baseline_tree(args.baseline, Path(tempfile.mkdtemp(prefix="kr16kin-baseline-")))
    variants = {
        ("read_campaign", "this tree"): (READ, [str(csv)], None),
        ("read_campaign", f"baseline {args.baseline}"): (READ, [str(csv)], base),
        ("errormodel eval", "this tree"): (EVAL, [str(csv), str(model)], None),
        ("errormodel eval", f"baseline {args.baseline}"): (EVAL, [str(csv), str(model)], base),
    }
    for key, (code, a, tree) in variants.items():  # compile each tree's kernels once, uncounted
        if key[0] == "errormodel eval":
            measure(code, a, tree)
    runs: dict[tuple[str, str], list[dict[str, float]]] = {k: [] for k in variants}
    for r in range(args.repeats):
        for key, (code, a, tree) in variants.items():
            m = measure(code, a, tree)
            runs[key].append(m)
            print(f"repeat {r + 1}: {key[0]:<16} {key[1]:<18} work {m['work_s']:7.1f} s, peak during the work "
                  f"{m['peak_MB'] - m['before_MB']:7.0f} MB above {m['before_MB']:.0f} MB, process peak "
                  f"{m['maxrss_MB']:.0f} MB", flush=True)
    size_mb = csv.stat().st_size / 1e6
    med = {k: {q: statistics.median(m[q] - (m["before_MB"] if q == "peak_MB" else 0) for m in v)
               for q in ("work_s", "peak_MB", "maxrss_MB")} for k, v in runs.items()}
    lines = [
        f"# Reading a campaign of {args.rows:,} rows ({size_mb:.0f} MB of CSV)",
        "",
        f"`python tools/bench_campaign.py --rows {args.rows} --repeats {args.repeats} --baseline {args.baseline}`; "
        f"{platform.python_implementation()} {platform.python_version()}, numpy {np.__version__}, "
        f"{os.cpu_count()} CPUs shared with other work (times are upper bounds; the two trees ran interleaved). "
        f"Medians of {args.repeats} fresh processes. *Memory of the work*: the peak resident memory while it "
        "ran above what the process held before it (imports done), from `VmHWM` reset through "
        "`/proc/self/clear_refs`; *process peak*: `ru_maxrss` of the whole process (interpreter, "
        "Pinocchio, numba included).",
        "",
        "| what | tree | time [s] | memory of the work [MB] | / file size | process peak [MB] |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for key, m in med.items():
        lines.append(f"| {key[0]} | {key[1]} | {m['work_s']:.1f} | {m['peak_MB']:.0f} | {m['peak_MB'] / size_mb:.2f} "
                     f"| {m['maxrss_MB']:.0f} |")
    b = f"baseline {args.baseline}"
    for what in ("read_campaign", "errormodel eval"):
        new, old = med[(what, "this tree")], med[(what, b)]
        lines.append("")
        lines.append(f"{what}: {old['work_s'] / new['work_s']:.1f}x faster ({old['work_s']:.1f} -> "
                     f"{new['work_s']:.1f} s); memory of the work {old['peak_MB']:.0f} -> {new['peak_MB']:.0f} MB "
                     f"({old['peak_MB'] / size_mb:.2f} -> {new['peak_MB'] / size_mb:.2f} x the file); process peak "
                     f"{old['maxrss_MB']:.0f} -> {new['maxrss_MB']:.0f} MB.")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_campaign.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()
