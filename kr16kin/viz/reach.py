"""Looking at a capability map (:mod:`kr16kin.reach`): a browser point cloud and matplotlib slices.

* :func:`save_map_html`: the robot (at ``q``, default zero) and the map's reached voxels as a
  meshcat point cloud coloured by the index (viridis: dark = few orientations, yellow =
  all), one self-contained page (:meth:`kr16kin.viz.Viewer.save_html`). Large maps are
  thinned to ``max_points`` voxels (every k-th, deterministic), and the overlay says so.
* :func:`fig_map_slices`: a horizontal slice (the x-y plane at height ``z``, default the
  height of the A2 axis) and a vertical one (the x-z plane at ``y``, default 0) of the
  index, with the reach bound's outline in the vertical slice; PNG.

Frames: voxel centres are in the robot's base frame; the browser view maps them through
the base placement like every other drawn point.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..robot import check_q
from .figures import _plt
from .style import legend_html

if TYPE_CHECKING:
    from ..robot import Robot

__all__ = ["save_map_html", "fig_map_slices", "map_points"]

MAX_POINTS = 200_000


def map_points(ds: Any, *, variable: str = "index", min_value: float = 0.0,
               max_points: int = MAX_POINTS) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """Voxel centres ``(K, 3)`` [m] whose ``variable`` exceeds ``min_value``, their values, and how many there were."""
    v = np.asarray(ds[variable].values, dtype=float)
    keep = np.argwhere(np.nan_to_num(v, nan=-np.inf) > min_value)
    n = len(keep)
    if n > max_points:
        keep = keep[:: -(-n // max_points)]
    P = np.stack([ds.x.values[keep[:, 0]], ds.y.values[keep[:, 1]], ds.z.values[keep[:, 2]]], -1)
    return P, v[tuple(keep.T)], n


def save_map_html(robot: Robot, ds: Any, path: str | os.PathLike, *, q: ArrayLike | None = None,
                  min_index: float = 0.0, max_points: int = MAX_POINTS, cut: bool = True) -> Path:
    """Write the browser view of the map (module doc) to ``path``.

    Args:
        robot: the arm (drawn at ``q`` [rad], default zero).
        ds: the map.
        min_index: draw voxels whose index exceeds this.
        max_points: thin the cloud to about this many voxels.
        cut: draw only the half ``y <= 0`` of the map (base frame), seen from ``+y``, so that
            the arm stands in front of it; ``False``: the whole cloud.
    """
    import meshcat.geometry as mg

    from .viewer import Viewer

    sub = ds.sel(y=ds.y[ds.y <= 1e-9]) if cut else ds
    P, val, n = map_points(sub, min_value=min_index, max_points=max_points)
    colours = _plt().matplotlib.colormaps["viridis"](val)[:, :3]
    res = float(ds.attrs.get("resolution_m", 0.05))
    qv = check_q(np.zeros(robot.dof) if q is None else q, robot.dof)
    with Viewer(robot) as v:
        world = v._world(P)
        v._clear_framing(np.vstack([world, v._arm_points(qv)]), (0.35, 1.0, 0.45), fill=(0.85, 0.8), lift=0.1)
        v._robot("robot").display(qv)
        cloud = mg.PointsGeometry(world.T.astype(np.float32), color=colours.T.astype(np.float32))
        v.vis["capability_map"].set_object(mg.Points(cloud, mg.PointsMaterial(size=0.45 * res)))
        shown = f"{len(P)} of {n}" if len(P) < n else f"{n}"
        rows = [("#440154", "index near 0: few tool orientations"), ("#21918c", "index 0.5"),
                ("#fde725", "index 1: every sampled orientation"),
                ("", f"{shown} reached voxels{' (half y <= 0)' if cut else ''}, {res * 100:g} cm, "
                     f"{ds.attrs.get('n_orientations', '?')} orientations")]
        v._overlay = legend_html(f"{robot.name}: capability map", rows)
        return v.save_html(path)


def fig_map_slices(ds: Any, path: str | os.PathLike, *, z: float | None = None, y: float = 0.0) -> Path:
    """Horizontal and vertical slices of the index (module doc) as a PNG at ``path``."""
    plt = _plt()
    if z is None:
        z = _a2_height(ds)
    zs, ys = float(ds.z.sel(z=z, method="nearest")), float(ds.y.sel(y=y, method="nearest"))
    horizontal = np.asarray(ds["index"].sel(z=zs).values, dtype=float)  # (x, y)
    vertical = np.asarray(ds["index"].sel(y=ys).values, dtype=float)  # (x, z)
    x, yy, zz = ds.x.values, ds.y.values, ds.z.values
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    kw = {"cmap": "viridis", "vmin": 0.0, "vmax": 1.0, "shading": "nearest"}
    axes[0].pcolormesh(x, yy, horizontal.T, **kw)
    axes[0].set(xlabel="x [m]", ylabel="y [m]", title=f"horizontal slice z = {zs:.3f} m", aspect="equal")
    im = axes[1].pcolormesh(x, zz, vertical.T, **kw)
    _bound_outline(axes[1], ds, ys)
    axes[1].set(xlabel="x [m]", ylabel="z [m]", title=f"vertical slice y = {ys:.3f} m (dashed: reach bound)",
                aspect="equal", xlim=(x[0], x[-1]), ylim=(zz[0], zz[-1]))
    fig.colorbar(im, ax=axes, label="reachability index (fraction of tool orientations)", shrink=0.9)
    fig.suptitle(f"{ds.attrs.get('title', 'capability map')}: {ds.attrs.get('orientation_sampling', '')}",
                 fontsize=10)
    out = Path(path)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def _a2_height(ds: Any) -> float:
    """Height [m] of the centre of the circle joint 2's origin runs on (the map's reach bound)."""
    return float(ds.attrs["reach_bound_centre_m"][2])


def _bound_outline(ax: Any, ds: Any, y: float) -> None:
    """The reach bound's section by the plane ``y`` (A1 axis along base z): dashed."""
    c, a = np.asarray(ds.attrs["reach_bound_centre_m"]), np.asarray(ds.attrs["reach_bound_axis"])
    if abs(abs(a[2]) - 1.0) > 1e-9:
        return
    rho, L = float(ds.attrs["reach_bound_radius_m"]), float(ds.attrs["reach_bound_length_m"])
    t = np.linspace(0, 2 * np.pi, 361)
    r = np.sqrt(max(rho**2 - (y - c[1]) ** 2, 0.0))  # the circle of joint 2's origin crosses the plane at +-r
    for side in (-1.0, 1.0):  # the outer half of each section: the boundary of their union
        keep = side * np.cos(t) >= 0
        ax.plot(c[0] + side * r + L * np.cos(t[keep]), c[2] + L * np.sin(t[keep]), "--", color="0.4", lw=0.8)
