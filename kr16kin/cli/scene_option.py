"""``--scene cell.toml``: the cell of ``kr16kin ik``, ``kr16kin view`` and ``kr16kin demo`` (:mod:`kr16kin.cell.scene`)."""

from __future__ import annotations

import argparse
from typing import Any

from ..cell.scene import Scene
from .limits import input_file

__all__ = ["add_scene_arg", "load_scene", "collision_text", "clearance_m"]


def add_scene_arg(p: argparse.ArgumentParser, *, demo: bool = False) -> None:
    """``--scene FILE`` (a TOML cell, units declared in it); the demo also gets ``--no-scene``."""
    if demo:
        p.add_argument("--scene", metavar="FILE",
                       help="TOML cell to check collisions against (default: the demo cell, kr16kin/study/cell.toml)")
        p.add_argument("--no-scene", action="store_true", help="no collision checks")
        p.add_argument("--clearance", metavar="MM", type=millimetres, default=None,
                       help="closer than this [mm] to the cell or to itself counts as colliding "
                            f"(default {DEMO_CLEARANCE_MM:g}, kr16kin.study.cell.DEMO_CLEARANCE)")
    else:
        p.add_argument("--scene", metavar="FILE",
                       help="TOML cell (obstacles, robot mount; see docs/collisions.md): check every solution "
                            "against it and against self-collision")
        p.add_argument("--clearance", metavar="MM", type=millimetres, default=0.0,
                       help="with --scene (or --collision-free): closer than this [mm] to an obstacle or to "
                            "itself counts as colliding (default 0)")


def millimetres(text: str) -> float:
    """argparse type of a ``--clearance``-like option: a number of millimetres in [0, 10000]."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of millimetres >= 0, got {text!r}") from None
    if not (v >= 0 and v <= 10_000):
        raise argparse.ArgumentTypeError(f"expected a number of millimetres in [0, 10000], got {text!r}")
    return v


#: The demo's default ``--clearance`` [mm]; equal to :data:`kr16kin.study.cell.DEMO_CLEARANCE` (a test checks),
#: written here so that building the parser imports nothing heavy.
DEMO_CLEARANCE_MM = 20.0


def clearance_m(args: argparse.Namespace) -> float:
    """``--clearance`` in metres (0 without the option)."""
    return float(getattr(args, "clearance", 0.0) or 0.0) / 1000.0


def load_scene(args: argparse.Namespace) -> Any:
    """The :class:`kr16kin.cell.scene.Scene` of ``--scene`` (None without; the demo: ``"demo"`` for its default cell).

    Raises:
        SceneError: the file cannot be read or is not a valid cell.
    """
    if getattr(args, "no_scene", False):
        return None
    if args.scene:
        return Scene.load(input_file(args.scene, kind="cell", what="cell file"))
    return "demo" if hasattr(args, "no_scene") else None


def collision_text(pair: tuple[str, str] | None) -> str:
    """``("link_2", "table")`` -> ``"link_2 vs table"``; None -> ``"free"``."""
    return "free" if pair is None else f"{pair[0]} vs {pair[1]}"
