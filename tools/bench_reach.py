"""Benchmark: batch kernels on 1 and 2 threads, capability maps in-process and on a LocalCluster, one run.

1. ``robot.ik_batch`` (fresh result arrays, each timed call right after an untimed one as in
   a loop; and ``out=`` a previous result) and ``robot.fk_batch`` (N random in-limit poses)
   on 1 and 2 threads, repeats interleaved; a
   Python loop over Pinocchio's FK as the FK peer; and, as the machine's own reference for
   what a second thread can give at that moment, a compiled multiply-add loop over an
   L1-resident array (no memory traffic, no kr16kin code) on 1 and 2 threads. The two CPUs
   of a virtual machine can share one physical core's execution units (SMT siblings on the
   host, other guests): code bound by SIMD throughput then gains far less than 2x from a
   second thread, and the reference shows when that happens.
2. A capability map (``--map-resolution``, 64 orientations) in-process on 2 threads and on
   a 2-worker ``LocalCluster`` (1 thread each), repeats interleaved; identical arrays checked.
3. The full KR 16-2 map at 5 cm x 64 orientations in-process, written to a zarr store.
4. Per-chunk cost (CPU time of one thread, so that other users of the machine do not
   inflate it) on a sample of chunks, and from it an estimate of a 1 cm map on 100 workers.

The machine is shared: the load average is recorded beside every measurement (``uptime``),
wall-time medians are reported with it, and CPU times beside them. Results go to
``tools/results/bench_reach.md``.

Repeats: 45 for the kernels, 9 for the maps. A single repeat's 1 -> 2 thread ratio on this
kind of machine ranges over 1.0-3.6x; with 15 repeats the median of the ratios ranged over
1.60-1.95x in five runs of one day, so one run's verdict on a 1.7x target was decided by the spread.

    python tools/bench_reach.py [--n 200000] [--repeats 45] [--map-repeats 9] [--skip-full]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import threading
import time
from dataclasses import fields
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin

import kr16kin
from kr16kin import Robot
from kr16kin.parallel import set_num_threads
from kr16kin.reach import capability_map, uniform
from kr16kin.reach.capability import DEFAULT_CHUNK
from kr16kin.reach.chunk import MapSpec, compute_block
from kr16kin.reach.grid import make_grid

RESULTS = Path(__file__).parent / "results" / "bench_reach.md"


def load() -> str:
    return " / ".join(f"{x:.2f}" for x in os.getloadavg())


def _cpu_times() -> tuple[int, int]:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return v[3] + v[4], sum(v[:8])  # idle + iowait, total


def cpu_idle(window_s: float = 0.5) -> float:
    """Fraction of all CPUs idle over the next ``window_s`` seconds (from /proc/stat)."""
    i0, t0 = _cpu_times()
    time.sleep(window_s)
    i1, t1 = _cpu_times()
    return (i1 - i0) / max(1, t1 - t0)


# Sessions share the CPUs fairly (Linux autogroup scheduling): while another session is busy,
# a second thread of ours does not get a second core. Thread scaling is only measurable when
# the machine is otherwise idle, so each repeat waits (up to WAIT_S) for such a moment.
MIN_IDLE = 0.85
WAIT_S = 120.0


def wait_idle() -> float:
    """Wait until at least MIN_IDLE of the CPUs are idle (or WAIT_S passes); the idle fraction last seen."""
    end = time.monotonic() + WAIT_S
    idle = cpu_idle()
    while idle < MIN_IDLE and time.monotonic() < end:
        idle = cpu_idle()
    return idle


def timed(fn) -> tuple[float, float]:
    """(wall, CPU of this process) seconds of one call."""
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


IDLE: list[float] = []  # idle fraction before each repeat, for the report


def interleaved(fns: dict, repeats: int, primed: tuple[str, ...] = ()) -> dict[str, tuple[float, float, list[float]]]:
    """Median wall and CPU time of each function; calls interleaved, each repeat started on an idle machine.

    A function named in ``primed`` is called once untimed right before each timed call: the
    timed call then meets the memory state of a loop of such calls (pages just freed by the
    previous call), not that of memory left free for seconds, which a virtual machine may
    have handed back to its host (every page of it then faults again on first touch).
    """
    walls: dict[str, list[float]] = {k: [] for k in fns}
    cpus: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        IDLE.append(wait_idle())
        for k, f in fns.items():
            if k in primed:
                f()
            w, c = timed(f)
            walls[k].append(w)
            cpus[k].append(c)
    return {k: (float(np.median(walls[k])), float(np.median(cpus[k])), walls[k]) for k in fns}


def idle_note(first: int) -> str:
    v = IDLE[first:]
    ok = sum(x >= MIN_IDLE for x in v)
    return (f"{ok} of {len(v)} repeats started with >= {MIN_IDLE:.0%} of the CPUs idle "
            f"(median {np.median(v):.0%} idle just before a repeat)")


def with_threads(n: int, fn):
    def run() -> None:
        set_num_threads(n)
        try:
            fn()
        finally:
            set_num_threads(None)
    return run


@numba.njit(nogil=True, cache=True)
def _probe_kernel(a: np.ndarray, b: np.ndarray, reps: int) -> float:  # pragma: no cover - compiled
    for _ in range(reps):
        for i in range(a.shape[0]):
            b[i] = a[i] * b[i] * 0.999 + 0.001
    return b[0]


_PROBE = [(np.random.default_rng(k).random(512), np.random.default_rng(k + 9).random(512)) for k in range(2)]
_PROBE_REPS = 1_000_000  # about 0.07 s on one thread


def probe(threads: int) -> None:
    """The machine reference: the same total multiply-add work split over ``threads`` threads."""
    ts = [threading.Thread(target=_probe_kernel, args=(*_PROBE[i], _PROBE_REPS // threads)) for i in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()


def kernels_section(robot: Robot, n: int, repeats: int, loop_n: int) -> tuple[list[str], dict]:
    rng = np.random.default_rng(0)
    Q = rng.uniform(robot.lower, robot.upper, (n, 6))
    T = robot.fk_batch(Q)
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tip_link)
    Ql = Q[:loop_n]

    def pin_loop() -> None:
        for q in Ql:
            pin.framesForwardKinematics(model, data, q)
            data.oMf[fid].homogeneous

    # same answers first: parallel equals serial bit for bit
    set_num_threads(1)
    ik1, fk1 = robot.ik_batch(T), robot.fk_batch(Q)
    set_num_threads(2)
    ik2, fk2 = robot.ik_batch(T), robot.fk_batch(Q)
    set_num_threads(None)
    out = robot.ik_batch(T)
    robot.ik_batch(T, out=out)
    same = all(np.array_equal(getattr(ik1, f.name).view(np.uint8), getattr(b, f.name).view(np.uint8))
               for b in (ik2, out) for f in fields(ik1)) and np.array_equal(fk1, fk2)
    probe(1)
    load_before, first = load(), len(IDLE)
    r = interleaved({"ik1": with_threads(1, lambda: robot.ik_batch(T)), "ik2": with_threads(2, lambda: robot.ik_batch(T)),
                     "ik1o": with_threads(1, lambda: robot.ik_batch(T, out=out)),
                     "ik2o": with_threads(2, lambda: robot.ik_batch(T, out=out)),
                     "fk1": with_threads(1, lambda: robot.fk_batch(Q)), "fk2": with_threads(2, lambda: robot.fk_batch(Q)),
                     "pin": pin_loop, "probe1": lambda: probe(1), "probe2": lambda: probe(2)}, repeats,
                    primed=("ik1", "ik2", "fk1", "fk2"))
    load_after = load()
    us = {k: 1e6 * v[0] / (loop_n if k == "pin" else n) for k, v in r.items()}
    cpu = {k: 1e6 * v[1] / (loop_n if k == "pin" else n) for k, v in r.items()}

    def speedup(one: str, two: str) -> tuple[float, float, float]:
        """Median, min and max of the per-repeat ratios (same repeat, adjacent calls)."""
        x = np.array(r[one][2]) / np.array(r[two][2])
        return float(np.median(x)), float(x.min()), float(x.max())

    sp_ik, sp_iko, sp_fk, sp_probe = (speedup("ik1", "ik2"), speedup("ik1o", "ik2o"), speedup("fk1", "fk2"),
                                      speedup("probe1", "probe2"))
    fk_vs_pin = us["pin"] / us["fk2"]
    rows = [
        f"N = {n} random in-limit poses, {repeats} interleaved repeats; load average {load_before} before, "
        f"{load_after} after; {idle_note(first)}. Parallel results bit-identical to serial: "
        f"{'yes' if same else 'NO'}.",
        "",
        "| call | threads | us / pose (wall, median) | poses / s | CPU us / pose |",
        "|---|---:|---:|---:|---:|",
    ]
    for k, name, th in (("ik1", "robot.ik_batch(T)", 1), ("ik2", "robot.ik_batch(T)", 2),
                        ("ik1o", "robot.ik_batch(T, out=res)", 1), ("ik2o", "robot.ik_batch(T, out=res)", 2),
                        ("fk1", "robot.fk_batch", 1), ("fk2", "robot.fk_batch", 2),
                        ("pin", "Python loop over pinocchio.framesForwardKinematics", 1)):
        rows.append(f"| `{name}` | {th} | {us[k]:.3f} | {1e6 / us[k]:,.0f} | {cpu[k]:.3f} |")

    def sp(x: tuple[float, float, float]) -> str:
        return f"{x[0]:.2f}x (repeats {x[1]:.2f}-{x[2]:.2f}x)"

    rows += ["", f"Speed-up 1 -> 2 threads (median of per-repeat ratios): ik_batch {sp(sp_ik)}; with `out=` "
                 f"{sp(sp_iko)}; fk_batch {sp(sp_fk)}. The machine reference (a compiled multiply-add loop over an "
                 f"L1-resident array: bound by the core's SIMD throughput, no memory traffic, no kr16kin code; "
                 f"{1e3 * r['probe1'][0]:.0f} ms on 1 thread): {sp(sp_probe)}. Batched FK (2 threads) "
                 f"vs the Pinocchio loop: {fk_vs_pin:.1f}x (1 thread: {us['pin'] / us['fk1']:.1f}x)."]
    return rows, {"ik2_us": us["ik2"], "sp_ik": sp_ik[0], "sp_iko": sp_iko[0],
                  "sp_probe": sp_probe[0], "fk_vs_pin": fk_vs_pin, "same": same}


def map_section(robot: Robot, resolution: float, repeats: int) -> tuple[list[str], dict]:
    from kr16kin.reach.distributed import local_client

    kw = {"resolution": resolution, "orientations": 64}
    client = local_client(2)
    try:
        client.run(kr16kin.warmup)
        ref = capability_map(robot, **kw)
        on = capability_map(robot, client=client, **kw)  # the plugin warms the workers up: outside the timing
        same = all(np.array_equal(ref[v].values, on[v].values, equal_nan=True)
                   for v in ("index", "branch_index", "manipulability"))
        poses = int(ref.attrs["poses_solved"])
        load_before, first = load(), len(IDLE)
        r = interleaved({"in": with_threads(2, lambda: capability_map(robot, **kw)),
                         "dask": lambda: capability_map(robot, client=client, **kw)}, repeats)
        load_after = load()
    finally:
        client.close()
    rate = {k: poses / v[0] for k, v in r.items()}
    ratio = float(np.median(np.array(r["in"][2]) / np.array(r["dask"][2])))
    nvox = int(np.prod(ref["index"].shape))
    rows = [
        f"{resolution * 100:g} cm x 64 orientations: {nvox} voxels, {poses:,} poses solved (voxels the reach bound "
        f"rules out are not solved), {len(make_grid(robot, resolution, DEFAULT_CHUNK).blocks())} chunks of {DEFAULT_CHUNK}^3 voxels; "
        f"{repeats} interleaved repeats; load average {load_before} before, {load_after} after; {idle_note(first)}. "
        f"Identical arrays in-process and on the cluster: {'yes' if same else 'NO'}.",
        "",
        "| where | wall s (median) | poses / s |",
        "|---|---:|---:|",
        f"| in-process, 2 threads | {r['in'][0]:.2f} | {rate['in']:,.0f} |",
        f"| LocalCluster, 2 worker processes x 1 thread | {r['dask'][0]:.2f} | {rate['dask']:,.0f} |",
        "",
        f"LocalCluster throughput / in-process throughput (median of per-repeat ratios): {ratio:.2f}.",
    ]
    return rows, {"ratio": ratio, "same": same}


def full_section(robot: Robot) -> tuple[list[str], dict]:
    tmp = Path(tempfile.mkdtemp(prefix="kr16kin-map-"))
    try:
        store = tmp / "kr16_5cm.zarr"
        load_before, idle = load(), wait_idle()
        w, c = time.perf_counter(), time.process_time()
        ds = capability_map(robot, resolution=0.05, orientations=64, store=store)
        wall, cpu = time.perf_counter() - w, time.process_time() - c
        load_after = load()
        size = sum(f.stat().st_size for f in store.rglob("*") if f.is_file())
        idx = ds["index"].values
        poses = int(ds.attrs["poses_solved"])
        reach_v = float((idx > 0).sum() * 0.05**3)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = [
        f"Full KR 16-2 map, 5 cm x 64 orientations, in-process on {kr16kin.get_num_threads()} threads, written to a "
        f"zarr store: {' x '.join(map(str, idx.shape))} = {idx.size:,} voxels, {poses:,} poses solved in "
        f"{wall:.1f} s wall ({poses / wall:,.0f} poses/s; process CPU {cpu:.1f} s); store {size / 1e6:.1f} MB on "
        f"disk; reachable volume {reach_v:.2f} m^3. Load average {load_before} before ({idle:.0%} of the CPUs idle "
        f"at the start), {load_after} after.",
    ]
    return rows, {"wall": wall, "poses": poses}


def estimate_section(robot: Robot, sample: int) -> list[str]:
    """CPU time per solved pose on sampled chunks of the 5 cm grid, scaled to a 1 cm map on 100 workers."""
    g5 = make_grid(robot, 0.05, 8)
    spec = MapSpec(g5, uniform(64))
    rng = np.random.default_rng(1)
    blocks = g5.blocks()
    set_num_threads(1)
    per_pose, per_chunk = [], []
    try:
        for i in rng.permutation(len(blocks)):
            b = blocks[i]
            if not g5.candidates(g5.centres(b)).any():
                continue
            c = time.process_time()
            r = compute_block(robot, spec, b)
            dt = time.process_time() - c
            per_pose.append(dt / r.n_targets)
            per_chunk.append(dt)
            if len(per_pose) == sample:
                break
    finally:
        set_num_threads(None)
    s_pose = float(np.median(per_pose))
    # 1 cm grid: count the voxels the bound lets through, plane by plane (exact, not extrapolated)
    g1 = make_grid(robot, 0.01, 16)
    X, Y = np.meshgrid(g1.x, g1.y, indexing="ij")
    n_cand = 0
    for z in g1.z:
        P = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], -1)
        n_cand += int(g1.candidates(P).sum())
    poses = n_cand * 64
    tasks = int(np.prod(g1.n_blocks))
    t100 = poses * s_pose / 100
    gb = int(np.prod(g1.shape)) * (4 + 4 + 32) / 1e9
    return [
        f"Per-chunk cost: {len(per_pose)} chunks of the 5 cm grid drawn at random, 1 thread, CPU time: median "
        f"{1e6 * s_pose:.2f} us per solved pose (chunk medians {np.median(per_chunk) * 1e3:.0f} ms).",
        "",
        f"1 cm map x 64 orientations: {' x '.join(map(str, g1.shape))} = {int(np.prod(g1.shape)):,} voxels, "
        f"{n_cand:,} within the reach bound -> {poses:,} poses. On 100 workers (one core each) at the measured "
        f"cost: {poses * s_pose / 3600:.1f} core-hours, about {t100 / 60:.1f} min, in {tasks:,} tasks of 16^3 "
        f"voxels ({poses / tasks * s_pose:.2f} s each on average, scheduler overhead of ~1 ms per task "
        f"negligible); {gb:.1f} GB of float32 arrays before compression, written by the workers into the store.",
    ]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--loop-n", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=45)
    ap.add_argument("--map-resolution", type=float, default=0.1)
    ap.add_argument("--map-repeats", type=int, default=9)
    ap.add_argument("--sample", type=int, default=40, help="chunks timed for the 1 cm estimate")
    ap.add_argument("--skip-full", action="store_true")
    args = ap.parse_args(argv)
    robot = Robot.kr16()
    kr16kin.warmup(robot)
    lines = ["# bench_reach: batch kernels on 1 and 2 threads, capability maps in-process and on Dask", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared with other users: load averages below), "
             f"Python {platform.python_version()}, numpy {np.__version__}, pin {pin.__version__}, kr16kin "
             f"{kr16kin.__version__}. `python tools/bench_reach.py` reproduces this file.", "",
             "## Batch kernels", ""]
    k_rows, k = kernels_section(robot, args.n, args.repeats, args.loop_n)
    lines += k_rows + ["", "## Capability map: in-process vs LocalCluster", ""]
    m_rows, m = map_section(robot, args.map_resolution, args.map_repeats)
    lines += m_rows
    if not args.skip_full:
        f_rows, _ = full_section(robot)
        lines += ["", "## Full map", ""] + f_rows
    lines += ["", "## Per-chunk cost and a 1 cm map on 100 workers", ""] + estimate_section(robot, args.sample)
    lines += ["", "## Targets", "", "| target | measured | met |", "|---|---:|:---:|",
              f"| ik_batch <= 0.65 us/pose on 2 threads | {k['ik2_us']:.3f} | {'yes' if k['ik2_us'] <= 0.65 else 'no'} |",
              f"| ik_batch >= 1.7x from 1 to 2 threads | {k['sp_ik']:.3f}x | {'yes' if k['sp_ik'] >= 1.7 else 'no'} |",
              f"| the same with `out=` (a loop over batches) | {k['sp_iko']:.3f}x (machine reference "
              f"{k['sp_probe']:.2f}x) | {'yes' if k['sp_iko'] >= 1.7 else 'no'} |",
              f"| batched FK >= 5x the Pinocchio loop | {k['fk_vs_pin']:.1f}x | {'yes' if k['fk_vs_pin'] >= 5 else 'no'} |",
              f"| LocalCluster >= 80% of in-process throughput | {m['ratio']:.3f} | {'yes' if m['ratio'] >= 0.8 else 'no'} |",
              f"| parallel = serial bit for bit; cluster = in-process | {k['same'] and m['same']} | "
              f"{'yes' if k['same'] and m['same'] else 'no'} |", ""]
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
