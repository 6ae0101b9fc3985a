"""Colours, cameras, layout and overlay text of the browser views (no meshcat here).

Branch colours: one hue per :attr:`kr16kin.ik.Branch.index` (0..7), fully saturated and
45 degrees apart, ordered so that the two wrist variants of one arm posture (indices
``2k`` and ``2k + 1``, which share every link up to the wrist) get hues 180 degrees apart.
The robot's own colours (``kuka_orange``, ``kuka_grey``, ``flange_steel``) come from the
URDF materials and are used for single robots and animations.
"""

from __future__ import annotations

import colorsys
import html

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..joints import wrap

__all__ = ["BRANCH_HUES_DEG", "branch_rgb", "branch_hex", "camera_for", "fit_camera", "grid_offsets", "legend_html", "posture_groups",
           "BACKGROUND_TOP", "BACKGROUND_BOTTOM", "VFOV_DEG", "GRID_VIEW", "TRACK_VIEW", "TARGET_VIEW"]

#: Hue [deg] of branch index 0..7.
BRANCH_HUES_DEG = (0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0)

#: The page background (a light vertical gradient), RGB in [0, 1].
BACKGROUND_TOP = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM = (0.86, 0.87, 0.89)

VFOV_DEG = 75.0  # meshcat's default camera: vertical field of view [deg]
GRID_VIEW = (0.12, -1.0, 0.62)  # camera direction of the side-by-side branch view (seen from -y)
TRACK_VIEW = (0.4, -1.0, 0.45)  # camera direction of the trajectory view (the demo paths lie in x-z)
TARGET_VIEW = (0.45, -1.0, 0.9)  # camera direction of the target frame alone (its 3 axes apart on screen)


def branch_rgb(index: int) -> tuple[float, float, float]:
    """RGB in [0, 1] of branch ``index`` (0..7; taken modulo 8)."""
    h = BRANCH_HUES_DEG[int(index) % 8] / 360.0
    return colorsys.hsv_to_rgb(h, 1.0, 0.9)


def branch_hex(index: int) -> str:
    r, g, b = branch_rgb(index)
    return f"#{int(r * 255):02x}{int(g * 255):02x}{int(b * 255):02x}"


def camera_for(size_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A default ``(look_at, camera_position)`` [m, world frame] for an arm of reach ``size_m``.

    Seen from the front right, slightly above, so that upper arm, forearm and wrist stand
    apart at the usual postures (and both shoulder sides are in view).
    """
    s = max(float(size_m), 0.3)
    look_at = np.array([0.25 * s, 0.0, 0.45 * s])
    direction = np.array([1.0, -1.25, 0.55])
    return look_at, look_at + 1.35 * s * direction / np.linalg.norm(direction)


def legend_html(title: str, rows: list[tuple[str, str]], message: str = "") -> str:
    """The overlay: a title, one row per (colour or "", text), and an optional message."""
    out = [f"<b>{html.escape(title)}</b><br>"]
    if message:
        out.append(f'<span class="msg">{html.escape(message)}</span><br>')
    for colour, text in rows:
        sw = f'<span class="sw" style="background:{colour}"></span>' if colour else ""
        out.append(f"{sw}{html.escape(text)}<br>")
    return "".join(out)


def grid_offsets(n: int, size: float) -> NDArray[np.float64]:
    """Base offsets [m] of ``n`` robots side by side, 4 per row, first row at the back."""
    ncols = min(4, n)
    nrows = -(-n // ncols)
    dx, dy = 1.45 * size, 1.25 * size
    k = np.arange(n)
    offsets = np.stack([(k % ncols - (ncols - 1) / 2) * dx, ((nrows - 1) / 2 - k // ncols) * dy, 0 * k], 1)
    return offsets.astype(float)


def fit_camera(points: ArrayLike, direction: ArrayLike, *, vfov_deg: float = VFOV_DEG, aspect: float = 4 / 3,
               fill: tuple[float, float] = (0.9, 0.72), lift: float = 0.22
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(look_at, camera)`` [m] seeing every one of ``points`` from ``direction`` (z up).

    The camera looks along ``-direction`` at the points' bounding-box centre, as close as
    possible while every point projects inside ``fill`` of the half-width and half-height
    of a ``vfov_deg`` x ``aspect`` view (meshcat's camera: 75 deg vertical). Then both are
    moved down by ``lift`` of the half-height, so that the scene sits in the upper part of
    the page, above the legend.
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    centre = 0.5 * (P.min(0) + P.max(0))
    f = -d
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    ty = np.tan(np.radians(vfov_deg) / 2)
    tx = ty * aspect

    def fits(D: float) -> bool:
        rel = P - (centre + D * d)
        z = rel @ f
        if (z <= 0.05).any():
            return False
        return bool((np.abs(rel @ r / z) <= fill[0] * tx).all() and (np.abs(rel @ u / z) <= fill[1] * ty).all())

    lo, hi = 0.0, 1.0
    while not fits(hi):
        lo, hi = hi, 2 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    shift = -lift * hi * ty * u
    return centre + shift, centre + hi * d + shift


def posture_groups(Q: NDArray[np.float64], ok: ArrayLike) -> list[list[int]]:
    """Indices of ``Q`` grouped by configuration modulo 2 pi (the same posture, other A4/A6 windings).

    Groups keep the order of their first member; within a group the members with ``ok``
    (within limits) come first, then the smallest ``|q|``.
    """
    keys = np.round(wrap(Q), 7)
    groups: dict[bytes, list[int]] = {}
    for i, k in enumerate(keys):
        groups.setdefault(np.where(np.abs(k - np.pi) < 1e-7, -np.pi, k).tobytes(), []).append(i)
    ok = np.asarray(ok, dtype=bool)
    return [sorted(g, key=lambda i: (not ok[i], float(np.abs(Q[i]).sum()), i)) for g in groups.values()]
