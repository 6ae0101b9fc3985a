"""Looking at results: the meshcat browser view (:class:`Viewer`) and matplotlib figures.

Browser view (meshcat, through Pinocchio's ``MeshcatVisualizer``)::

    from kr16kin import Robot
    from kr16kin.viz import Viewer
    robot = Robot.kr16()
    with Viewer(robot) as v:                 # offline; Viewer(robot, server=True) for a live page
        v.show_branches(robot.ik(T))          # every IK solution, one colour per branch
        v.save_html("branches.html")          # one self-contained file (file://, no network)

:func:`save_branches_html` and :func:`save_track_html` do the same in one call. The
browser names are loaded lazily, so ``kr16kin.viz.figures`` does not import meshcat.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from . import style

if TYPE_CHECKING:
    from ..robot import Robot
    from .viewer import Viewer

__all__ = ["Viewer", "save_branches_html", "save_track_html", "branch_hex", "branch_rgb"]


def _viewer() -> Any:
    """:class:`kr16kin.viz.viewer.Viewer`, imported on first use (it loads meshcat and Pinocchio's visualiser)."""
    from .viewer import Viewer

    return Viewer


def save_branches_html(robot: Robot, ik_result: Any, path: str | os.PathLike, scene: Any = None) -> Path:
    """Write the view of every solution of ``ik_result`` (:meth:`Viewer.show_branches`) to ``path``
    (``scene``: drawn, colliding links coloured)."""
    with _viewer()(robot, scene=scene) as v:
        v.show_branches(ik_result)
        return v.save_html(path)


def save_track_html(robot: Robot, trajectory: Any, path: str | os.PathLike, desired_path: ArrayLike | None = None,
                    points: ArrayLike | None = None, scene: Any = None, **options: Any) -> Path:
    """Write the animation of ``trajectory`` (:meth:`Viewer.play`; ``options`` go there) to ``path``
    (``scene``: drawn, the first colliding sample shown)."""
    with _viewer()(robot, scene=scene) as v:
        v.play(trajectory, desired_path=desired_path, points=points, **options)
        return v.save_html(path)


def __getattr__(name: str) -> Any:
    if name == "Viewer":
        return _viewer()
    if name in ("branch_hex", "branch_rgb"):
        return getattr(style, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
