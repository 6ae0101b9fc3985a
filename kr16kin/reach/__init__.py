"""Capability maps of a 6R arm's workspace from its closed-form IK, in-process or on a Dask cluster.

Quick start::

    from kr16kin import Robot
    from kr16kin.reach import capability_map, cone, open_map
    robot = Robot.kr16()
    m = capability_map(robot, resolution=0.1, orientations=32)       # uniform on SO(3)
    down = capability_map(robot, resolution=0.1, orientations=cone(32))  # tool pointing down
    m.to_zarr("kr16_map.zarr"); m2 = open_map("kr16_map.zarr")         # chunked, reopened lazily

Modules: :mod:`~kr16kin.reach.capability` (the entry point), :mod:`~kr16kin.reach.grid`
(voxels, chunks, reach bound), :mod:`~kr16kin.reach.orientations` (samplers),
:mod:`~kr16kin.reach.chunk` (one chunk), :mod:`~kr16kin.reach.kernels` (compiled
reduction), :mod:`~kr16kin.reach.store` (xarray / zarr), :mod:`~kr16kin.reach.distributed`
(Dask), :mod:`~kr16kin.reach.warmup`. See docs/reach.md.
"""

from __future__ import annotations

from .capability import capability_map, summary
from .orientations import cone, uniform
from .store import open_map
from .warmup import warmup

__all__ = ["capability_map", "summary", "open_map", "uniform", "cone", "warmup"]
