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
import sys
import time
from typing import Any

from .common import add_robot_args, load_robot, print_json
from .scene_option import add_scene_arg, load_scene


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reach", help="capability map: where the TCP reaches, with how many orientations, per branch")
    p.add_argument("--resolution", type=float, default=0.05, metavar="M", help="voxel edge [m] (default 0.05)")
    p.add_argument("--orientations", type=int, default=64, metavar="N",
                   help="tool orientations per voxel (default 64; uniform on SO(3), or in the cone with --down)")
    p.add_argument("--down", action="store_true", help="tool pointing down: approach axis within --cone-deg of -z")
    p.add_argument("--cone-deg", type=float, default=30.0, metavar="DEG",
                   help="half angle of the --down cone [deg] (default 30; 0: exactly down, spins only)")
    p.add_argument("--tool", nargs=6, type=float, metavar="V",
                   help="tool (tip link -> TCP) X Y Z mm A B C deg, like KUKA $TOOL (default: the robot's own)")
    p.add_argument("-o", "--output", metavar="STORE", help="zarr store to write the map into (path or URL)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="run on a local Dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (tcp://HOST:PORT)")
    p.add_argument("--threads", type=int, metavar="N", help="in-process threads (default: every core)")
    p.add_argument("--chunk", type=int, default=8, metavar="N", help="voxels per chunk edge (default 8)")
    p.add_argument("--html", metavar="FILE", help="write the browser view (point cloud coloured by index)")
    p.add_argument("--figure", metavar="FILE", help="write horizontal and vertical slices (PNG)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_scene_arg(p)
    add_robot_args(p)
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
        raise SystemExit('kr16kin reach: --workers/--scheduler need dask.distributed: pip install "kr16kin[dask]"')
    if args.scheduler:
        return distributed.Client(args.scheduler)
    from ..reach.distributed import local_client

    return local_client(args.workers)


def reach(args: argparse.Namespace) -> int:
    import numpy as np

    from ..errors import InputError
    from ..parallel import get_num_threads, set_num_threads
    from ..poses import from_kuka
    from ..reach import capability_map, cone, summary, warmup

    if args.orientations < 1:
        raise InputError(f"--orientations must be a positive integer, got {args.orientations}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be a positive integer, got {args.workers}")
    if args.scheduler and not args.output:
        raise InputError("--scheduler needs -o STORE (a path or URL every worker can write): workers write the map")
    robot = load_robot(args)
    scene = load_scene(args)
    if args.threads is not None:
        set_num_threads(args.threads)
    orientations: Any = args.orientations
    if args.down:
        orientations = cone(args.orientations, half_angle=float(np.radians(args.cone_deg)))
    tool = from_kuka(*args.tool) if args.tool else None
    client = _client(args)
    where = (f"in-process on {get_num_threads()} threads" if client is None
             else f"on {len(client.scheduler_info()['workers'])} Dask workers")
    progress = _Progress(not args.no_progress and not args.json)
    t0 = time.perf_counter()
    warmup(robot if tool is None else robot.with_tool(tool))  # compile or load the kernels outside the timing
    if scene is not None:
        robot.in_collision(np.zeros((1, robot.dof)), scene)
    warmup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        ds = capability_map(robot, resolution=args.resolution, orientations=orientations, tool=tool, scene=scene,
                            client=client, store=args.output, chunk=args.chunk, progress=progress)
    finally:
        if client is not None:
            client.close()
    elapsed = time.perf_counter() - t0
    s = summary(ds)
    s.update(seconds=elapsed, warmup_s=warmup_s, where=where, store=args.output, poses_solved=int(ds.attrs["poses_solved"]),
             orientation_sampling=ds.attrs["orientation_sampling"])
    if args.html:
        from ..viz.reach import save_map_html

        s["html"] = str(save_map_html(robot if tool is None else robot.with_tool(tool), ds, args.html))
    if args.figure:
        from ..viz.reach import fig_map_slices

        s["figure"] = str(fig_map_slices(ds, args.figure))
    if args.json:
        print_json(s)
        return 0
    nx, ny, nz = (len(ds[c]) for c in "xyz")
    print(f"capability map of {robot.name}: {nx} x {ny} x {nz} voxels at {args.resolution:g} m, "
          f"{s['n_orientations']} orientations ({s['orientation_sampling']})")
    rate = s["poses_solved"] / elapsed if elapsed > 0 else float("nan")
    print(f"{s['poses_solved']:,} poses solved in {elapsed:.1f} s ({rate / 1e6:.3f} M poses/s) {where}"
          f" (after {warmup_s:.1f} s loading the kernels)")
    print(f"reachable volume  {s['reachable_volume_m3']:8.3f} m^3  (at least one orientation)")
    print(f"dexterous volume  {s['dexterous_volume_m3']:8.3f} m^3  (every orientation)")
    for name, v in s.get("branch_volume_m3", {}).items():
        print(f"  {name:<18} {v:8.3f} m^3")
    for key in ("store", "html", "figure"):
        if s.get(key):
            print(f"written: {s[key]}")
    return 0
