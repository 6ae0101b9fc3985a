"""Colours, camera and overlay text of the browser views (no meshcat here).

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
from numpy.typing import NDArray

__all__ = ["BRANCH_HUES_DEG", "branch_rgb", "branch_hex", "camera_for", "legend_html", "BACKGROUND_TOP",
           "BACKGROUND_BOTTOM"]

#: Hue [deg] of branch index 0..7.
BRANCH_HUES_DEG = (0.0, 180.0, 90.0, 270.0, 45.0, 225.0, 135.0, 315.0)

#: The page background (a light vertical gradient), RGB in [0, 1].
BACKGROUND_TOP = (1.0, 1.0, 1.0)
BACKGROUND_BOTTOM = (0.86, 0.87, 0.89)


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
