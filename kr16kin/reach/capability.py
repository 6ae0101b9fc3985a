"""Capability maps: where the arm reaches its TCP, with how many tool orientations, on which branches.

:func:`capability_map` samples a voxel grid over the arm's reach (:mod:`kr16kin.reach.grid`)
and at every voxel centre ``M`` tool orientations (:mod:`kr16kin.reach.orientations`),
solves the closed-form IK of every (voxel, orientation) pose, and keeps per voxel the
fraction of orientations with at least one in-limit (and, with a scene, collision-free)
solution, the same per branch, and the best manipulability (:mod:`kr16kin.reach.chunk`).
This is the reachability / capability map of Zacharias, Borst and Hirzinger, "Capturing
robot workspace structure: representing robot capabilities", IROS 2007 (their index is
the reached fraction of sampled directions per voxel), computed here from the exact closed
form instead of sampled joint space, so every counted pose is an exact solution.

Execution: the grid is cut into chunks; each chunk is a pure function of (robot, options,
chunk index), so

* in-process, chunks run on :func:`kr16kin.get_num_threads` threads (the kernels release
  the GIL; inside a chunk they run serially);
* with ``client=`` (a ``dask.distributed.Client``) every chunk is a task on the cluster
  (:mod:`kr16kin.reach.distributed`);

and both give the same map, bit for bit. With ``store=`` every chunk is written into a zarr
store as soon as it is done (by the worker that computed it) and the result is the store
reopened lazily; without, the map is assembled in memory (``map.to_zarr(path)`` saves it,
chunked like the computation).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import __version__
from ..cell.collision import _clearance
from ..cell.scene import Scene
from ..errors import InputError, KinematicsError, check_flag, short_repr
from ..ik.registry import default_solver, solve_batch
from ..parallel import map_unordered
from ..poses import as_pose
from . import orientations as _orient
from .chunk import BlockResult, MapSpec, compute_block
from .distributed import run_blocks
from .grid import make_grid
from .store import create_store, open_map, to_dataset, update_attrs, write_block

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["capability_map", "summary", "DEFAULT_CHUNK"]

#: Voxels per chunk edge: 4096 voxels, 262 144 poses at 64 orientations (a few tenths of a second
#: of IK): large enough that a cluster's per-task cost is small against the work (a 2-worker
#: LocalCluster reached 0.67-0.79 of the in-process throughput with 8^3 chunks, 0.85-1.02 with
#: 16^3, tools/results/bench_reach.md), as fast in-process.
DEFAULT_CHUNK = 16

Progress = Callable[[int, int], None]


def _rotations(orientations: int | ArrayLike) -> tuple[NDArray[np.float64], str]:
    if isinstance(orientations, (int, np.integer)) and not isinstance(orientations, bool):
        return _orient.uniform(int(orientations)), f"uniform on SO(3), super-Fibonacci spiral, n={int(orientations)}"
    R = np.asarray(orientations, dtype=float)
    if R.ndim != 3 or R.shape[1:] != (3, 3) or len(R) == 0:
        raise InputError(f"orientations must be a positive integer or (M, 3, 3) rotations, got shape {R.shape}")
    T = np.zeros((len(R), 4, 4))
    T[:, :3, :3], T[:, 3, 3] = R, 1.0
    for k in range(len(R)):  # the one rotation check of kr16kin.poses
        as_pose(T[k], f"orientations[{k}]")
    return R, f"given, n={len(R)}"


def _scene_check(scene: Any) -> None:
    if scene is not None and not isinstance(scene, Scene):
        raise InputError(f"scene must be a kr16kin.cell.scene.Scene or None, got {type(scene).__name__}")


def _attrs(robot: Arm, spec: MapSpec, sampling: str) -> dict[str, Any]:
    b = spec.grid.bound
    return {
        "title": f"capability map of {robot.name}",
        "frame": "robot base frame; TCP = tip link @ tool",
        "robot": robot.name,
        "tool": np.asarray(robot.tool, dtype=float).tolist(),
        "resolution_m": spec.grid.resolution,
        "n_orientations": spec.n_orientations,
        "orientation_sampling": sampling,
        "counts": "in-limit closed-form solutions" + ("" if spec.scene is None else
                                                      "; free of self-collision and of collision with the scene"),
        "scene": "none" if spec.scene is None else str(spec.scene.name),
        "clearance_m": float(spec.clearance),
        "reach_bound": "TCP within reach_bound_length_m of the circle (centre, axis, radius) that joint 2's origin runs on",
        "reach_bound_centre_m": np.asarray(b.centre, dtype=float).tolist(),
        "reach_bound_axis": np.asarray(b.axis, dtype=float).tolist(),
        "reach_bound_radius_m": float(b.radius),
        "reach_bound_length_m": float(b.length),
        "chunk_voxels": spec.grid.chunk,
        "kr16kin_version": __version__,
        "method": "Zacharias et al. IROS 2007 reachability index, from the closed-form IK (kr16kin.reach)",
    }


def capability_map(robot: Arm, *, resolution: float = 0.05, orientations: int | ArrayLike = 64,
                   tool: ArrayLike | None = None, branches: bool = True, scene: Any = None, clearance: float = 0.0,
                   client: Any = None,
                   store: str | os.PathLike | None = None, chunk: int = DEFAULT_CHUNK,
                   progress: Progress | None = None) -> Any:
    """The capability map of ``robot`` as an ``xarray.Dataset`` (layout: :mod:`kr16kin.reach.store`).

    Args:
        robot: an arm with a closed-form solver (:meth:`Robot.ik_batch`).
        resolution: voxel edge [m].
        orientations: how many tool orientations to sample uniformly on SO(3)
            (:func:`kr16kin.reach.orientations.uniform`), or the rotations themselves ``(M, 3, 3)``
            (e.g. :func:`kr16kin.reach.orientations.cone` for "tool pointing down").
        tool: a 4x4 tool transform (tip link -> TCP) replacing the robot's own; ``None`` keeps it.
        branches: also store the per-branch fractions (``branch_index``).
        scene: count only solutions free of collision with this :class:`kr16kin.cell.scene.Scene` and
            of self-collision (:meth:`Robot.in_collision`); ``None``: no collision check.
        clearance: [m] with ``scene``: a solution closer than this to an obstacle or itself is not counted.
        client: a ``dask.distributed.Client``: one task per chunk on its cluster.
        store: a zarr store (path or URL reachable by every worker) to write the chunks into;
            the result is then the store reopened lazily. ``None``: assembled in memory.
        chunk: voxels per chunk edge (one task, one zarr chunk).
        progress: called as ``progress(done, total)`` [chunks] after each chunk.

    Raises:
        InputError: a bad resolution, orientation set, tool, chunk or scene.
        KinematicsError: the arm has no closed-form solver.
    """
    for name, value in (("resolution", resolution), ("chunk", chunk)):  # types only; make_grid checks ranges
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"{name} must be a number, got {short_repr(value)}")
    check_flag(branches, "branches")
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable as progress(done, total), got {short_repr(progress)}")
    if tool is not None:
        robot = robot.with_tool(as_pose(tool, "tool"))
    _scene_check(scene)
    R, sampling = _rotations(orientations)
    if len(R) >= 2**20:
        raise InputError(f"at most 2^20 orientations per map, got {len(R)}")
    if default_solver(robot) != "analytic":
        raise KinematicsError(f"capability maps need a closed-form IK family (OPW or UR); {robot.name} has none "
                              f"(robot.default_solver() is {default_solver(robot)!r})")
    solve_batch(robot, robot.fk(np.zeros(robot.dof))[None])  # compiled or loaded now, not in the first chunk
    spec = MapSpec(make_grid(robot, resolution, chunk), np.ascontiguousarray(R), True, scene,
                   _clearance(clearance) if scene is not None else 0.0)
    attrs = _attrs(robot, spec, sampling)
    blocks = spec.grid.blocks()
    if store is not None:
        create_store(store, spec, branches=branches, attrs=attrs)
    if client is not None:
        results = run_blocks(client, robot, spec, blocks, store=store, branches=branches, progress=progress)
    else:
        results = _run_in_process(robot, spec, blocks, store, branches, progress)
    attrs["poses_solved"] = int(sum(r.n_targets for r in results))
    if store is not None:
        update_attrs(store, {"poses_solved": attrs["poses_solved"]})
        return open_map(store)
    return to_dataset(spec, results, branches=branches, attrs=attrs)


def _run_in_process(robot: Arm, spec: MapSpec, blocks: list, store: str | os.PathLike | None, branches: bool,
                    progress: Progress | None) -> list[BlockResult]:
    # A chunk is written under ``lock``; when the caller stops early (Ctrl-C, an error) no chunk is
    # written after this returns, so that the caller can delete the store: the chunks still
    # computing on the pool's threads are dropped.
    lock, stopped = threading.Lock(), [False]

    def one(block: tuple[int, int, int]) -> BlockResult:
        r = compute_block(robot, spec, block)
        if store is not None:
            with lock:
                if not stopped[0]:
                    write_block(store, spec, r, branches=branches)
        return r

    out: list[BlockResult] = []
    try:
        for done, (_, r) in enumerate(map_unordered(one, blocks), 1):
            out.append(r if store is None else r.totals())
            if progress is not None:
                progress(done, len(blocks))
    except BaseException:
        with lock:
            stopped[0] = True
        raise
    return out


def summary(ds: Any) -> dict[str, Any]:
    """Reachable volumes [m^3] of a map: any orientation, every orientation, and per branch (any orientation)."""
    res = float(ds.attrs["resolution_m"])
    voxel = res**3
    index = np.asarray(ds["index"].values)
    out: dict[str, Any] = {
        "voxels": int(index.size),
        "resolution_m": res,
        "n_orientations": int(ds.attrs["n_orientations"]),
        "reachable_volume_m3": float((index > 0).sum() * voxel),
        "dexterous_volume_m3": float((index >= 1).sum() * voxel),
        "mean_index_reachable": float(index[index > 0].mean()) if (index > 0).any() else 0.0,
    }
    if "branch_index" in ds:
        b = np.asarray(ds["branch_index"].values)
        out["branch_volume_m3"] = {str(n): float((b[..., i] > 0).sum() * voxel)
                                   for i, n in enumerate(ds["branch"].values)}
    out["bounding_box_m"] = [[float(ds[c].values[0]), float(ds[c].values[-1])] for c in "xyz"]
    return out
