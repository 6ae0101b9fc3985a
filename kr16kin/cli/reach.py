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
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from ..errors import OutputError
from .common import FORMAT_VERSION, add_output_args, add_robot_args, load_robot, print_json
from .exits import reading
from .outputs import OutputPlan
from .scene_option import add_scene_arg, clearance_m, load_scene


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reach", help="capability map: where the TCP reaches, with how many orientations, per branch")
    p.add_argument("--resolution", type=float, default=0.05, metavar="M", help="voxel edge [m] (default 0.05)")
    p.add_argument("--orientations", type=int, default=64, metavar="N",
                   help="tool orientations per voxel (default 64; uniform on SO(3), or in the cone with --down)")
    p.add_argument("--down", action="store_true", help="tool pointing down: approach axis within --cone-deg of -z")
    p.add_argument("--cone-deg", type=float, default=30.0, metavar="DEG",
                   help="half angle of the --down cone [deg] (default 30; 0: exactly down, spins only)")
    p.add_argument("-o", "--output", metavar="STORE", help="zarr store to write the map into (path or URL)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="run on a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (tcp://HOST:PORT)")
    p.add_argument("--threads", type=int, metavar="N", help="in-process threads (default: every core)")
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="voxels per chunk edge: one task each (default 16)")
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


def _client(args: argparse.Namespace) -> Any:
    if args.workers is None and args.scheduler is None:
        return None
    try:
        import distributed
    except ImportError:
        raise OSError('--workers/--scheduler need dask.distributed: pip install "kr16kin[dask]"') from None
    if args.scheduler:
        return distributed.Client(args.scheduler)
    from ..reach.distributed import local_client

    return local_client(args.workers)


class _Store:
    """The ``-o`` zarr store: written into a sibling folder, renamed into place when the map is complete.

    A URL (``s3://...``) is written in place (object stores have no rename). A local store that
    exists is replaced (and said so) unless ``--no-clobber``; an interrupted run leaves no store.
    """

    def __init__(self, target: str | None, plan: OutputPlan, no_clobber: bool) -> None:
        self.target, self.path, self.tmp = target, None, None
        if target is None or "://" in target:
            return
        path = Path(target).expanduser().resolve()
        plan.claim(target, "-o")
        if path.exists() and not path.is_dir():
            raise OutputError(target, "exists and is not a folder (a zarr store is a folder)")
        if path.exists() and no_clobber:
            raise OutputError(target, "exists (--no-clobber); nothing written")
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
        if self.tmp is None or self.path is None:
            return None
        existed = self.path.exists()
        if existed:
            shutil.rmtree(self.path)
        os.replace(self.tmp / "map.zarr", self.path)
        self.tmp.rmdir()
        self.tmp = None
        return f"{'replaced' if existed else 'wrote'} {self.target}"

    def abort(self) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)


def reach(args: argparse.Namespace) -> int:
    import numpy as np

    from ..errors import InputError
    from ..parallel import set_num_threads
    from ..reach import cone

    if args.orientations < 1:
        raise InputError(f"--orientations must be a positive integer, got {args.orientations}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be a positive integer, got {args.workers}")
    if args.scheduler and not args.output:
        raise InputError("--scheduler needs -o STORE (a path or URL every worker can write): workers write the map")
    robot = load_robot(args)  # with the --tool frame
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
        html = plan.file(args.html, "--html") if args.html else None
        figure = plan.file(args.figure, "--figure") if args.figure else None
        try:
            s, ds, elapsed = _run(robot, scene, orientations, args, store.where)
            if html is not None:
                from ..viz.reach import save_map_html

                save_map_html(robot, ds, html)
            if figure is not None:
                from ..viz.reach import fig_map_slices

                fig_map_slices(ds, figure)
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


def _run(robot: Any, scene: Any, orientations: Any, args: argparse.Namespace, store: str | None
         ) -> tuple[dict[str, Any], Any, float]:
    """The map, its summary and the time it took (the kernels loaded first, outside the timing)."""
    import numpy as np

    from ..parallel import get_num_threads
    from ..reach import capability_map, summary, warmup

    client = _client(args)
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
            client.close()
    elapsed = time.perf_counter() - t0
    s = summary(ds)
    s.update(seconds=elapsed, warmup_s=warmup_s, where=where, poses_solved=int(ds.attrs["poses_solved"]),
             orientation_sampling=ds.attrs["orientation_sampling"])
    return s, ds, elapsed
