"""``--scene cell.toml``: the cell of ``kr16kin ik``, ``kr16kin view`` and ``kr16kin demo`` (:mod:`kr16kin.scene`)."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_scene_arg", "load_scene", "collision_text"]


def add_scene_arg(p: argparse.ArgumentParser, *, demo: bool = False) -> None:
    """``--scene FILE`` (a TOML cell, units declared in it); the demo also gets ``--no-scene``."""
    if demo:
        p.add_argument("--scene", metavar="FILE",
                       help="TOML cell to check collisions against (default: the demo cell, kr16kin/study/cell.toml)")
        p.add_argument("--no-scene", action="store_true", help="no collision checks")
    else:
        p.add_argument("--scene", metavar="FILE",
                       help="TOML cell (obstacles, robot mount; see docs/collisions.md): check every solution "
                            "against it and against self-collision")


def load_scene(args: argparse.Namespace) -> Any:
    """The :class:`kr16kin.scene.Scene` of ``--scene`` (None without; the demo: ``"demo"`` for its default cell).

    Raises:
        SceneError: the file cannot be read or is not a valid cell.
    """
    from ..scene import Scene

    if getattr(args, "no_scene", False):
        return None
    if args.scene:
        from .limits import input_file

        return Scene.load(input_file(args.scene, kind="cell", what="cell file"))
    return "demo" if hasattr(args, "no_scene") else None


def collision_text(pair: tuple[str, str] | None) -> str:
    """``("link_2", "table")`` -> ``"link_2 vs table"``; None -> ``"free"``."""
    return "free" if pair is None else f"{pair[0]} vs {pair[1]}"
