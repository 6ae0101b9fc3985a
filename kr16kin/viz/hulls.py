"""The robot's collision geometry as the viewer draws it: each mesh replaced by its convex hull.

The collision checks see a mesh as its convex hull (:mod:`kr16kin.cell.collision`); the viewer draws the
same hulls (translucent green, :data:`HULL_RGBA`) under ``robots/<name>/collisions``.
"""

from __future__ import annotations

import coal
import pinocchio as pin

from ..errors import CollisionGeometryError, URDFError
from ..robot import Robot

__all__ = ["HULL_RGBA", "collision_hulls"]

HULL_RGBA = (0.1, 0.75, 0.3, 0.45)  # the collision geometry (convex hulls), when shown


def collision_hulls(robot: Robot, *, required: bool) -> pin.GeometryModel | None:
    """The robot's collision model for drawing, each mesh replaced by its convex hull (what the checks use).

    ``None`` when the robot has no collision geometry or it cannot be loaded, unless ``required``.

    Raises:
        URDFError: ``required`` and a collision mesh cannot be loaded.
        CollisionGeometryError: ``required`` and the URDF has no ``<collision>`` elements.
    """
    try:
        geom = robot.collision_model()
    except URDFError:
        if required:
            raise
        return None
    if geom.ngeoms == 0:
        if required:
            raise CollisionGeometryError(robot.name, "show_collision=True, but the URDF has no <collision> elements")
        return None
    for o in geom.geometryObjects:
        if isinstance(o.geometry, coal.BVHModelBase):
            o.geometry.buildConvexHull(True, "Qt")
            o.geometry = o.geometry.convex
            o.meshPath = ""  # drawn from the hull, not from the file
    return geom
