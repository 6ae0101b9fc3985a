"""``kr16kin reach``: a capability map of the arm's workspace (:func:`kr16kin.reach.capability_map`).

    kr16kin reach --resolution 0.05 --orientations 64 [--down [--cone-deg 30]] [--scene cell.toml]
                  -o kr16_map.zarr [--workers N | --scheduler tcp://HOST:PORT] [--threads N]
                  [--html map.html] [--figure slices.png] [--json]

In-process on ``--threads`` threads (default: every core) unless ``--workers N`` (a local
Dask cluster of N worker processes) or ``--scheduler ADDRESS`` (an existing Dask cluster;
``-o`` must then be a path or URL every worker can write). A progress bar counts chunks
(tqdm when installed, else a line on stderr); the summary gives the map's size, the time,
the reachable volume (at least one orientation), the dexterous volume (every
orientation) and each branch's volume. Units: metres on the command line (resolution),
degrees for ``--cone-deg`` and the ``--tool`` angles (KUKA X Y Z mm, A B C deg).
"""

from __future__ import annotations

import argparse
import logging
import math
import re
import shutil
import sys
import tempfile
import time
import types
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, OutputError
from ..parallel import get_num_threads, set_num_threads
from . import interrupts
from .common import FORMAT_VERSION, add_output_args, add_robot_args, load_robot, print_json
from .exits import reading
from .interrupts import critical
from .limits import check_memory, count, human_bytes, memory_budget, memory_size, number
from .outputs import OutputPlan, swap_folder
from .scene_option import add_scene_arg, clearance_m, load_scene

#: Bounds of the count options (the estimate then bounds their product).
MAX_ORIENTATIONS = 2**20 - 1
MAX_CHUNK = 128
MAX_THREADS = 1024
MAX_WORKERS = 1024

#: Resident memory of the process before the map [bytes] (Pinocchio, numba, the kernels: 450 MB measured),
#: the map's bytes per voxel assembled in memory (the chunks' results, 44 B, then the dataset, 40 B)
#: or read back from a store for the summary (index and branch_index, 36 B), and per thread (one chunk's
#: arrays and the IK scratch of :data:`kr16kin.reach.chunk.POSES_PER_CALL` poses).
BASE_BYTES = 600 * 2**20
BYTES_PER_VOXEL_IN_MEMORY = 84
BYTES_PER_VOXEL_STORED = 40
BYTES_PER_VOXEL_HTML = 24
SCRATCH_BYTES_PER_THREAD = 12 * 2**20
BYTES_PER_CHUNK_VOXEL = 100

#: Seconds per solved pose and thread, end to end (grid, IK, reduction, assembly): 6.7-7.2 us per pose
#: on 2 threads measured with ``capability_map`` (0.1 m x 16 and 0.05 m x 4 orientations) on the shared
#: 2-core machine at load 8-9, 2026-12-24; an idle machine is faster, a ``--scene`` slower.
SECONDS_PER_POSE = 14e-6


def _maps() -> Any:
    """:mod:`kr16kin.reach` (with its modules) and :mod:`kr16kin.viz.reach` as ``views``, imported when the
    command runs: every command module is imported to build the parser, and these load xarray, zarr,
    the map's kernels and the viewer."""
    from ..reach import capability, capability_map, cone, distributed, grid, store, summary, warmup
    from ..viz import reach as views

    return types.SimpleNamespace(capability_map=capability_map, summary=summary, warmup=warmup, cone=cone,
                                 capability=capability, distributed=distributed, grid=grid, store=store, views=views)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reach", help="capability map: where the TCP reaches, with how many orientations, per branch")
    p.add_argument("--resolution", type=number(0.0, 10.0, lo_open=True), default=0.05, metavar="M",
                   help="voxel edge [m] (default 0.05; the voxel count is then bounded by --max-memory)")
    p.add_argument("--orientations", type=count(1, MAX_ORIENTATIONS), default=64, metavar="N",
                   help="tool orientations per voxel (default 64, at most 2^20 - 1; uniform on SO(3), or in the "
                        "cone with --down)")
    p.add_argument("--down", action="store_true", help="tool pointing down: approach axis within --cone-deg of -z")
    p.add_argument("--cone-deg", type=number(0.0, 180.0), default=30.0, metavar="DEG",
                   help="half angle of the --down cone [deg] (default 30; 0: exactly down, spins only)")
    p.add_argument("-o", "--output", metavar="STORE",
                   help="zarr store to write the map into (path or URL); an existing folder is replaced only if "
                        "it is a map kr16kin wrote (its .kr16kin-map marker), otherwise refused")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=count(1, MAX_WORKERS), metavar="N",
                       help="run on a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (tcp://HOST:PORT)")
    p.add_argument("--threads", type=count(1, MAX_THREADS), metavar="N", help="in-process threads (default: every core)")
    p.add_argument("--chunk", type=count(1, MAX_CHUNK), default=None, metavar="N",
                   help=f"voxels per chunk edge: one task each (default 16, at most {MAX_CHUNK})")
    p.add_argument("--max-memory", type=memory_size, default=None, metavar="SIZE",
                   help="refuse a map whose estimated memory is larger (4G, 512M; default half the machine's "
                        "physical memory, at most half of ulimit -v)")
    p.add_argument("--html", metavar="FILE", help="write the browser view (point cloud coloured by index)")
    p.add_argument("--figure", metavar="FILE", help="write horizontal and vertical slices (PNG)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_scene_arg(p)
    add_robot_args(p)
    add_output_args(p)
    p.set_defaults(func=reach)


class _Progress:
    """A tqdm bar over chunks, or a plain line on stderr every 5 %."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.last = enabled, -1
        self.bar: Any = None  # a tqdm bar, False without tqdm

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="chunk", desc="capability map", file=sys.stderr)
            except ImportError:
                self.bar = False
        if self.bar:
            self.bar.update(done - self.bar.n)
            if done == total:
                self.bar.close()
        elif done * 20 // total != self.last:
            self.last = done * 20 // total
            print(f"capability map: {done}/{total} chunks", file=sys.stderr, flush=True)


_ADDRESS = re.compile(r"(?:(?:tcp|tls|ucx|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]+:[0-9]{1,5}")


def _client(args: argparse.Namespace) -> Any:
    if args.workers is None and args.scheduler is None:
        return None
    try:
        import distributed
    except ImportError:
        raise OSError('--workers/--scheduler need dask.distributed: pip install "kr16kin[dask]"') from None
    if args.scheduler:
        try:
            return distributed.Client(args.scheduler, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise OSError(f"--scheduler {args.scheduler}: no Dask scheduler answers there ({first})") from None
    return _maps().distributed.local_client(args.workers)


#: Seconds to wait for a ``--scheduler`` to answer.
SCHEDULER_TIMEOUT_S = 10


def _check_address(address: str) -> None:
    if not _ADDRESS.fullmatch(address):
        raise InputError(f"--scheduler needs a Dask scheduler address such as tcp://HOST:8786, got {address!r}")


def _check_url(url: str) -> None:
    """A store URL whose protocol fsspec knows and can load (``s3://`` needs s3fs, say).

    Raises:
        OutputError: an unknown protocol or a missing implementation.
    """
    proto = url.split("://", 1)[0]
    if not re.fullmatch(r"[a-z][a-z0-9+.\-]*", proto) or not url.split("://", 1)[1]:
        raise OutputError(url, "is not a store URL (PROTOCOL://PATH) nor a folder name")
    try:
        import fsspec

        fsspec.get_filesystem_class(proto)
    except ImportError as exc:
        first = (str(exc).strip().splitlines() or ["not installed"])[0]
        raise OutputError(url, f"the {proto}:// store needs a package that is not installed ({first})") from None
    except ValueError:
        raise OutputError(url, f"unknown store protocol {proto!r}") from None


class _Store:
    """The ``-o`` zarr store: written into a hidden sibling folder, swapped into place when complete.

    A URL (``s3://...``) is written in place (object stores have no rename). A local folder
    that exists is replaced only if it is empty or a map kr16kin wrote
    (:func:`kr16kin.reach.store.is_map_store`: its ``.kr16kin-map`` marker); the working
    folder, a folder holding an input, or a folder of other files is refused before any
    work. The swap (:func:`kr16kin.cli.outputs.swap_folder`) is one atomic exchange where
    the file system has it, so that at every moment ``-o`` holds the old map or the new one,
    whole; an interrupted run leaves neither a partial store nor its temporary folder.
    """

    def __init__(self, target: str | None, plan: OutputPlan, no_clobber: bool) -> None:
        is_map_store = _maps().store.is_map_store
        self.target, self.path, self.tmp = target, None, None
        if target is None:
            return
        if "://" in target:
            _check_url(target)
            return
        path = plan.claim(target, "-o")
        if path.exists() and not path.is_dir():
            raise OutputError(target, "exists and is not a folder (a zarr store is a folder)")
        if path == Path.cwd().resolve() or path in Path.cwd().resolve().parents:
            raise OutputError(target, "is the working folder (or holds it); -o needs a folder of its own")
        for inp, given in plan.inputs.items():
            if path in inp.parents:
                raise OutputError(target, f"holds an input ({given}); refusing to replace it")
        if path.is_dir() and any(path.iterdir()):
            if no_clobber:
                raise OutputError(target, "exists (--no-clobber); nothing written")
            if not is_map_store(path):
                raise OutputError(target, "exists and is not a map kr16kin wrote (its .kr16kin-map marker and "
                                          "zarr arrays, nothing else); refusing to replace it: choose a new folder")
        if not path.parent.is_dir():
            raise OutputError(target, f"folder {path.parent} does not exist")
        try:
            self.tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.kr16kin-"))
        except OSError as exc:
            raise OutputError(target, f"cannot write in {path.parent} ({exc.strerror or exc})") from None
        self.path = path

    @property
    def where(self) -> str | None:
        """Where the map is written during the run."""
        return str(self.tmp / "map.zarr") if self.tmp is not None else self.target

    def commit(self) -> str | None:
        """Put the new map in place (the old one, if any, removed after the swap).

        Raises:
            OutputError: the folder changed meanwhile (files that are not a map), or a rename failed.
        """
        is_map_store = _maps().store.is_map_store
        if self.tmp is None or self.path is None:
            return None
        with critical():
            new = self.tmp / "map.zarr"
            existed = self.path.exists()
            if existed and any(self.path.iterdir()) and not is_map_store(self.path):
                raise OutputError(self.target or "", "was changed during the run (it holds files that are not a "
                                                     "kr16kin map); the new map is not written")
            try:
                swap_folder(new, self.path)
            except OSError as exc:
                raise OutputError(self.target or "", f"cannot be written ({exc.strerror or exc})") from None
            shutil.rmtree(self.tmp, ignore_errors=True)  # the old map, moved here by the swap
            self.tmp = None
        return f"{'replaced' if existed else 'wrote'} {self.target}"

    def abort(self) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None


def _n_voxels(robot: Any, resolution: float) -> int:
    """The grid's voxel count (:func:`kr16kin.reach.grid.make_grid`) without building it."""
    lo, hi = _maps().grid.reach_bound(robot).box()
    return math.prod(math.ceil(b / resolution) - math.floor(a / resolution) + 1 for a, b in zip(lo, hi))


def estimate(robot: Any, args: argparse.Namespace, n_orientations: int) -> dict[str, float]:
    """Voxels, poses to solve, memory [bytes] and time [s] of the map asked for (before any allocation).

    Poses: the voxels within the reach bound (:mod:`kr16kin.reach.grid`), estimated by the
    volume of the torus around joint 2's circle (Pappus, plus the end caps: an upper bound),
    times the orientations.
    """
    m = _maps()
    DEFAULT_CHUNK, reach_bound = m.capability.DEFAULT_CHUNK, m.grid.reach_bound
    r = float(args.resolution)
    voxels = _n_voxels(robot, r)
    if voxels > 2**31:
        raise InputError(f"--resolution {r:g} m gives about 10^{len(str(voxels)) - 1} voxels (more than 2^31): choose a coarser one")
    b = reach_bound(robot)
    rho = b.length + 2 * r
    torus = 2 * math.pi**2 * b.radius * rho**2 + 4 / 3 * math.pi * rho**3
    candidates = min(voxels, torus / r**3) if r**3 > 0 else voxels
    poses = candidates * n_orientations
    threads = args.workers or args.threads or get_num_threads()
    chunk = args.chunk or DEFAULT_CHUNK
    per_voxel = BYTES_PER_VOXEL_STORED if args.output else BYTES_PER_VOXEL_IN_MEMORY
    memory = (BASE_BYTES + voxels * (per_voxel + (BYTES_PER_VOXEL_HTML if args.html else 0))
              + min(threads, MAX_THREADS) * (SCRATCH_BYTES_PER_THREAD + chunk**3 * BYTES_PER_CHUNK_VOXEL))
    return {"voxels": voxels, "poses": poses, "memory_bytes": memory,
            "seconds": poses * SECONDS_PER_POSE / max(1, threads)}


def _duration(seconds: float) -> str:
    if seconds < 1:
        return "under 1 s"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.3g} days"


def reach(args: argparse.Namespace) -> int:
    cone = _maps().cone
    if args.scheduler:
        _check_address(args.scheduler)
        if not args.output:
            raise InputError("--scheduler needs -o STORE (a path or URL every worker can write): workers write the map")
    robot = load_robot(args)  # with the --tool frame
    est = estimate(robot, args, args.orientations)
    budget = args.max_memory or memory_budget()
    check_memory(f"the map at --resolution {args.resolution:g} m ({est['voxels']:,} voxels)", est["memory_bytes"],
                 budget, "choose a coarser --resolution" + ("" if args.output else " or write it to -o STORE"))
    scene = None
    if args.scene:
        with reading(args.scene, "cell file"):
            scene = load_scene(args)
    if args.threads is not None:
        set_num_threads(args.threads)
    orientations: Any = args.orientations
    if args.down:
        orientations = cone(args.orientations, half_angle=float(np.radians(args.cone_deg)))
    with OutputPlan([args.urdf, args.scene], no_clobber=args.no_clobber) as plan:
        store = _Store(args.output, plan, args.no_clobber)
        try:
            html = plan.file(args.html, "--html") if args.html else None
            figure = plan.file(args.figure, "--figure") if args.figure else None
        except BaseException:
            store.abort()
            raise
        note = (f"kr16kin reach: {est['voxels']:,} voxels, about {est['poses']:.3g} poses: about "
                f"{human_bytes(est['memory_bytes'])} of memory (limit {human_bytes(budget)}) and "
                f"{_duration(est['seconds'])} (estimates; a busy 2-core machine's pace)")
        try:
            s, ds, elapsed = _run(robot, scene, orientations, args, store.where, note)
            if html is not None:
                _maps().views.save_map_html(robot, ds, html)
            if figure is not None:
                _maps().views.fig_map_slices(ds, figure)
            lines = [line for line in [store.commit()] if line] + plan.commit()
        finally:
            store.abort()
    s.update(store=args.output, html=args.html, figure=args.figure)
    if args.json:
        print_json({"format": "kr16kin.reach", "format_version": FORMAT_VERSION, **s})
        return 0
    nx, ny, nz = (len(ds[c]) for c in "xyz")
    print(f"capability map of {robot.name}: {nx} x {ny} x {nz} voxels at {args.resolution:g} m, "
          f"{s['n_orientations']} orientations ({s['orientation_sampling']})")
    rate = s["poses_solved"] / elapsed if elapsed > 0 else float("nan")
    print(f"{s['poses_solved']:,} poses solved in {elapsed:.1f} s ({rate / 1e6:.3f} M poses/s) {s['where']}"
          f" (after {s['warmup_s']:.1f} s loading the kernels)")
    print(f"reachable volume  {s['reachable_volume_m3']:8.3f} m^3  (at least one orientation)")
    print(f"dexterous volume  {s['dexterous_volume_m3']:8.3f} m^3  (every orientation)")
    for name, v in s.get("branch_volume_m3", {}).items():
        print(f"  {name:<18} {v:8.3f} m^3")
    for line in lines:
        print(line)
    return 0


def _run(robot: Any, scene: Any, orientations: Any, args: argparse.Namespace, store: str | None, note: str
         ) -> tuple[dict[str, Any], Any, float]:
    """The map, its summary and the time it took (the kernels loaded first, outside the timing);
    ``note`` (the estimate) is printed once the cluster, if any, answers."""
    m = _maps()
    capability_map, summary, warmup = m.capability_map, m.summary, m.warmup
    client = _client(args)
    print(note, file=sys.stderr)
    where = (f"in-process on {get_num_threads()} threads" if client is None
             else f"on {len(client.scheduler_info()['workers'])} Dask workers")
    progress = _Progress(not args.no_progress and not args.json)
    t0 = time.perf_counter()
    warmup(robot)  # compile or load the kernels outside the timing
    if scene is not None:
        robot.in_collision(np.zeros((1, robot.dof)), scene)
    warmup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        ds = capability_map(robot, resolution=args.resolution, orientations=orientations, scene=scene,
                            clearance=clearance_m(args), client=client, store=store, progress=progress,
                            **({} if args.chunk is None else {"chunk": args.chunk}))
    finally:
        if client is not None:
            if interrupts.requested():  # tasks cut short: the cluster's shutdown logs are not news
                logging.disable(logging.ERROR)
            client.close()
    elapsed = time.perf_counter() - t0
    s = summary(ds)
    s.update(seconds=elapsed, warmup_s=warmup_s, where=where, poses_solved=int(ds.attrs["poses_solved"]),
             orientation_sampling=ds.attrs["orientation_sampling"])
    return s, ds, elapsed
