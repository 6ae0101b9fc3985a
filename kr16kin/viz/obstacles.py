"""Drawing a :class:`kr16kin.cell.scene.Scene` in meshcat, and which links to colour for a collision.

The obstacles are drawn translucent grey at ``T_world_base @ inv(mount) @ pose`` (the robot's
base where :class:`kr16kin.viz.Viewer` puts it), each under ``<prefix>/<name>``. meshcat
cylinders lie along their own y axis, coal's (and the scene's) along z: a fixed rotation
maps one onto the other. Meshes are drawn from their file (STL, OBJ, DAE) scaled as in
the scene. Colliding links are drawn in :data:`COLLISION_RGB`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..cell.collision import Checker
from ..cell.scene import Box, Cylinder, Mesh, Scene, Sphere

__all__ = ["draw_scene", "colliding_links", "near_obstacles", "COLLISION_RGB", "OBSTACLE_HEX", "NEAR"]

#: Colour of the links in contact [0, 1].
COLLISION_RGB = (0.45, 0.0, 0.05)  # dark red, opaque: apart from the 8 bright, translucent branch hues
#: Colour of the obstacles.
OBSTACLE_HEX = 0x8a8f98
_Z_TO_Y = tf.rotation_matrix(np.pi / 2, [1, 0, 0])  # meshcat cylinder axis y -> scene cylinder axis z


def _mesh_geometry(o: Mesh) -> Any:
    suffix = Path(o.path).suffix.lower()
    reader = {".stl": mg.StlMeshGeometry, ".obj": mg.ObjMeshGeometry, ".dae": mg.DaeMeshGeometry}.get(suffix)
    if reader is None:
        return None
    return reader.from_file(str(o.path))


def draw_scene(vis: Any, scene: Scene, T_world_base: NDArray[np.float64], *, prefix: str = "scene",
               offset: ArrayLike = (0.0, 0.0, 0.0), opacity: float = 0.45) -> int:
    """Draw every obstacle of ``scene``; return how many were drawn (meshes of other formats are skipped)."""
    material = mg.MeshLambertMaterial(color=OBSTACLE_HEX, opacity=opacity, transparent=opacity < 1)
    shift = tf.translation_matrix(np.asarray(offset, dtype=float))
    drawn = 0
    for o, T in zip(scene, scene.poses_in_base()):
        node = vis[f"{prefix}/{o.name}"]
        M = shift @ T_world_base @ T
        if isinstance(o, Box):
            node.set_object(mg.Box(list(o.size)), material)
        elif isinstance(o, Sphere):
            node.set_object(mg.Sphere(o.radius), material)
        elif isinstance(o, Cylinder):
            node.set_object(mg.Cylinder(o.length, o.radius), material)
            M = M @ _Z_TO_Y
        else:
            g = _mesh_geometry(o)
            if g is None:
                continue
            node.set_object(g, material)
            M = M @ np.diag([*o.scale, 1.0])
        node.set_transform(M)
        drawn += 1
    return drawn


def colliding_links(pairs: Iterable[tuple[str, str] | None], robot_links: Iterable[str]) -> set[str]:
    """The robot links named in ``pairs`` (obstacle names dropped)."""
    links = set(robot_links)
    return {n for p in pairs if p for n in p if n in links}


#: In a grid of postures, each copy shows the obstacles nearer than this [m] (the whole cell would overlap its neighbours).
NEAR = 0.15


def near_obstacles(robot: Any, Q: ArrayLike, scene: Scene, within: float = NEAR) -> list[Scene]:
    """For each configuration of ``Q``, the sub-scene of obstacles closer than ``within`` [m] to the robot."""
    singles = [Checker(robot, Scene((o,), scene.mount, o.name)) for o in scene]
    out = []
    for q in np.atleast_2d(np.asarray(Q, dtype=float)):
        keep = [o for o, c in zip(scene, singles) if c.n_scene_pairs and _scene_distance(c, q) < within]
        out.append(Scene(tuple(keep), scene.mount, scene.name))
    return out


def _scene_distance(c: Any, q: NDArray[np.float64]) -> float:
    """Smallest distance over the robot-obstacle pairs only (the first ``n_scene_pairs``)."""
    return float(c.distance(q, scene_only=True).distance)
