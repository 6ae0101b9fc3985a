"""The robot's cell: obstacles (boxes, spheres, cylinders, meshes) and the robot's mount.

A :class:`Scene` holds solid obstacles, each with a pose in the *cell* frame, and the pose
of the robot's base frame in that cell (``mount``, KUKA's ``$ROBROOT`` in ``$WORLD``).
Collision queries (:mod:`kr16kin.cell.collision`) map the obstacles into the robot's base frame,
``T_base_obstacle = inv(mount) @ pose``, where every kr16kin pose lives.

The obstacles (:class:`Box`, :class:`Sphere`, :class:`Cylinder`, :class:`Mesh`) are defined in
:mod:`kr16kin.cell.shapes` (their conventions and limits) and importable from here.

Units: SI (metres, radians) in Python. :meth:`Scene.load` reads a TOML cell file that
declares its own units (mm and deg, or m and rad): :mod:`kr16kin.cell.cellfile`.

Magnitudes: the mount is at most :data:`MAX_EXTENT` from the cell's origin on each axis, as
every obstacle (:mod:`kr16kin.cell.shapes`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, SceneError, short_repr
from . import cellfile
from .shapes import MAX_EXTENT, Box, Cylinder, Mesh, Obstacle, Sphere, _pose_or_identity, _Shape

__all__ = ["Box", "Sphere", "Cylinder", "Mesh", "Obstacle", "Scene", "MAX_EXTENT"]


@dataclass(frozen=True, eq=False)
class Scene:
    """Obstacles in a cell and the robot's mount pose in it.

    Attributes:
        objects: the obstacles (names unique; an unnamed one is called ``box_1``, ``sphere_2``...,
            its kind and place, or ``box_1_2`` when an obstacle named ``box_1`` is already there).
        mount: 4x4 pose of the robot's base frame in the cell frame (default identity).
        name: a label for summaries.

    Raises:
        InputError: an object that is not an obstacle, a repeated name, a bad mount pose (or one
            farther than :data:`MAX_EXTENT`).
    """

    objects: tuple[Obstacle, ...] = ()
    mount: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = "cell"

    def __post_init__(self) -> None:
        if not isinstance(self.objects, (list, tuple)):
            raise InputError(f"a scene's objects must be a tuple or list of obstacles, got {short_repr(self.objects)}")
        if not isinstance(self.name, str):
            raise InputError(f"a scene's name must be a string, got {short_repr(self.name)}")
        objs = list(self.objects)
        for i, o in enumerate(objs):
            if not isinstance(o, _Shape):
                raise InputError(f"scene object {i} must be a Box, Sphere, Cylinder or Mesh, got {type(o).__name__}")
        counts: dict[str, int] = {}
        for o in objs:
            if o.name:
                counts[o.name] = counts.get(o.name, 0) + 1
        dup = sorted(n for n, c in counts.items() if c > 1)
        if dup:
            raise InputError(f"obstacle names must be unique in a scene; repeated: {', '.join(map(repr, dup))}")
        taken = set(counts)
        for i, o in enumerate(objs):
            if not o.name:  # box_3; box_3_2 if a named obstacle is already called box_3
                auto, k = f"{o.kind}_{i + 1}", 1
                while auto in taken:
                    k += 1
                    auto = f"{o.kind}_{i + 1}_{k}"
                taken.add(auto)
                objs[i] = replace(o, name=auto)
        object.__setattr__(self, "objects", tuple(objs))
        object.__setattr__(self, "mount", _pose_or_identity(self.mount, "mount"))

    def __len__(self) -> int:
        return len(self.objects)

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.objects)

    def __getitem__(self, name: str) -> Obstacle:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no obstacle {name!r} in the scene (obstacles: {', '.join(self.names) or 'none'})")

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Scene) and self.name == other.name and np.array_equal(self.mount, other.mount)
                and self.objects == other.objects)

    __hash__ = None  # type: ignore[assignment]

    @property
    def names(self) -> list[str]:
        return [o.name for o in self.objects]

    def poses_in_base(self) -> NDArray[np.float64]:
        """``(M, 4, 4)``: each obstacle's pose in the robot's base frame, ``inv(mount) @ pose``."""
        inv = np.linalg.inv(self.mount)
        return np.array([inv @ o.pose for o in self.objects]).reshape(-1, 4, 4)

    def with_objects(self, *objects: Obstacle) -> Scene:
        """This scene with more obstacles."""
        return replace(self, objects=self.objects + tuple(objects))

    # ------------------------------------------------------------------ TOML (kr16kin.cell.cellfile)

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Read a TOML cell file (format: :mod:`kr16kin.cell.cellfile`, the module docstring).

        Raises:
            SceneError: the file cannot be read or parsed, lacks the unit declaration, or
                holds an unknown obstacle type, a missing or bad field (named in the message).
        """
        return cls._of(cellfile.load(path), str(path))

    @classmethod
    def loads(cls, text: str, *, base_dir: str | Path = ".", source: str = "<string>") -> Scene:
        """Parse TOML text; mesh paths are relative to ``base_dir``. See :meth:`load`."""
        return cls._of(cellfile.loads(text, base_dir=base_dir, source=source), source)

    @classmethod
    def _of(cls, cell: cellfile.Cell, source: str) -> Scene:
        """The scene of a cell file's parts; what the scene refuses (a mount too far, ...) as a :class:`SceneError`."""
        try:
            return cls(*cell)
        except InputError as exc:
            raise SceneError(source, str(exc)) from None

    def to_toml(self, *, length: str = "mm", angle: str = "deg") -> str:
        """The scene as a TOML cell file in the given units (meshes keep their paths, made absolute)."""
        return cellfile.dumps(self.objects, self.mount, self.name, length=length, angle=angle)

    def save(self, path: str | Path, **units: str) -> Path:
        """Write :meth:`to_toml` to ``path``; return it."""
        p = Path(path)
        p.write_text(self.to_toml(**units))
        return p
