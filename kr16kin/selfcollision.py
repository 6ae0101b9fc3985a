"""The robot's collision geometry and its self-collision matrix (which link pairs to skip).

Geometry: the URDF's ``<collision>`` elements (boxes, cylinders, spheres, capsules, meshes),
:meth:`kr16kin.Robot.collision_model`: meshes resolved and validated by :mod:`kr16kin.meshes`
and checked as their convex hulls (or their surfaces, ``collision_meshes="exact"``), reduced
like :attr:`kr16kin.Robot.model` when joints off the chain are locked; each geometry object
is named by its link (its parent frame). Objects attached to the universe (joint 0: the
fixed base and anything fixed to it) do not move, and are checked against the scene too
(:mod:`kr16kin.collision`).

Self-collision matrix, the way MoveIt's setup assistant builds its SRDF
(``compute_default_collisions``): for every pair of links,

* ``Adjacent``: on the same rigid body (same parent joint: fixed-joint neighbours) or on
  bodies joined by one joint (the parent joint of one is the parent of the other's);
* ``Never``: no contact in any of ``samples`` configurations drawn uniformly inside the
  joint limits (``numpy.random.default_rng(seed)``; 10 000 by default, MoveIt's default);
* ``Always``: in contact in at least ``always_fraction`` (0.95, MoveIt's default) of them.

These pairs are disabled; the others are checked. MoveIt's fourth reason, ``Default``
(in contact at the zero configuration), is not applied: a pair touching at one
configuration is not thereby harmless. The matrix is written and read as SRDF
``<disable_collisions link1= link2= reason=/>`` elements, the format
:func:`pinocchio.removeCollisionPairsFromXML` reads; a robot loaded from ``arm.urdf``
uses ``arm.srdf`` beside it when there is one (the bundled KR 16-2 ships
``urdf/kr16_2.srdf``, written by ``tools/make_kr16_urdf.py``), else it samples the matrix
on first use (seed 0, about a second).
"""

from __future__ import annotations

import logging
import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin

from .errors import CollisionGeometryError, InputError, URDFError

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["DisabledPair", "RobotGeometry", "robot_geometry", "use_srdf", "disabled_pairs", "srdf_text",
           "read_srdf", "DEFAULT_SAMPLES", "ALWAYS_FRACTION"]

log = logging.getLogger(__name__)

#: Configurations sampled for the self-collision matrix (MoveIt's default "sampling density").
DEFAULT_SAMPLES = 10_000
#: A pair in contact in at least this fraction of the samples is "Always" colliding (MoveIt's default).
ALWAYS_FRACTION = 0.95

Reason = Literal["Adjacent", "Never", "Always"]


@dataclass(frozen=True, order=True)
class DisabledPair:
    """A link pair not checked for self-collision, and why (MoveIt's SRDF reasons)."""

    link1: str
    link2: str
    reason: Reason


def _no_cached_guess(gdata: pin.GeometryData) -> None:
    """Start every GJK from coal's default guess.

    Pinocchio's GeometryData warm-starts each pair's GJK from the previous query's result
    (``enable_cached_gjk_guess``). With coal 3.0 that misses real contacts: over 5000 random
    configurations of an earlier KR 16-2 geometry a loop reusing one GeometryData reported 9
    colliding ones (cylinder against cylinder, up to 11 mm deep) as free, depending on the
    configurations queried before (``tools/repro_gjk_cached_guess.py``). A fresh guess is exact.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for req in gdata.collisionRequests:
            req.enable_cached_gjk_guess = False


class RobotGeometry:
    """The collision objects of a robot's model and the link pairs checked for self-collision.

    Attributes:
        model: the robot's ``GeometryModel`` (collision objects only, no pairs).
        links: link name of each object; ``joints``: its parent joint (0 = does not move).
        disabled: the self-collision pairs skipped, sorted.
        source: where ``disabled`` came from (an SRDF path or ``"sampled (N, seed S)"``).
    """

    def __init__(self, robot: Robot, disabled: list[DisabledPair] | None = None, source: str = "") -> None:
        self.robot_name = robot.name
        where = str(robot.urdf_path) if robot.urdf_path else "<string>"
        try:
            geom = robot.collision_model()
        except URDFError:  # a mesh missing or invalid: already one line naming the file
            raise
        except Exception as exc:  # noqa: BLE001 - pinocchio raises plain RuntimeError/ValueError
            raise CollisionGeometryError(robot.name, f"the collision geometry of {where} cannot be loaded ({exc})") \
                from None
        if geom.ngeoms == 0:
            raise CollisionGeometryError(
                robot.name, f"{where} has no <collision> elements: collision queries need collision geometry "
                            "(add <collision> boxes, cylinders, spheres or meshes to the links)")
        geom.removeAllCollisionPairs()
        m = robot.model
        self.model = geom
        self.links = [m.frames[o.parentFrame].name for o in geom.geometryObjects]
        self.joints = np.array([o.parentJoint for o in geom.geometryObjects], dtype=int)
        self._parents = list(m.parents)
        self.disabled = tuple(sorted(disabled)) if disabled is not None else ()
        self.source = source

    @property
    def link_names(self) -> list[str]:
        """Links that carry collision geometry, in model order."""
        return list(dict.fromkeys(self.links))

    def _joint_of(self, link: str) -> int:
        return int(self.joints[self.links.index(link)])

    def adjacent(self, a: str, b: str) -> bool:
        ja, jb = self._joint_of(a), self._joint_of(b)
        return ja == jb or self._parents[ja] == jb or self._parents[jb] == ja

    def link_pairs(self) -> list[tuple[str, str]]:
        """Every unordered pair of links with geometry (in model order)."""
        return list(combinations(self.link_names, 2))

    def enabled_link_pairs(self) -> list[tuple[str, str]]:
        off = {frozenset((p.link1, p.link2)) for p in self.disabled}
        return [p for p in self.link_pairs() if frozenset(p) not in off and not self.adjacent(*p)]

    def self_pairs(self) -> list[tuple[int, int]]:
        """Geometry index pairs checked for self-collision."""
        on = {frozenset(p) for p in self.enabled_link_pairs()}
        n = self.model.ngeoms
        return [(i, j) for i in range(n) for j in range(i + 1, n)
                if self.links[i] != self.links[j] and frozenset((self.links[i], self.links[j])) in on]


#: robot -> its RobotGeometry (which does not hold the robot); weak on the robot.
_GEOMETRIES: weakref.WeakKeyDictionary[Robot, RobotGeometry] = weakref.WeakKeyDictionary()


def robot_geometry(robot: Robot) -> RobotGeometry:
    """The robot's :class:`RobotGeometry`, built once (SRDF beside the URDF, else sampled).

    Raises:
        CollisionGeometryError: the URDF has no usable collision geometry.
    """
    g = _GEOMETRIES.get(robot)
    if g is not None:
        return g
    srdf = robot.urdf_path.with_suffix(".srdf") if robot.urdf_path is not None else None
    if srdf is not None and srdf.is_file():
        return use_srdf(robot, srdf)
    g = RobotGeometry(robot)
    log.info("%s: sampling the self-collision matrix (%d configurations)", robot.name, DEFAULT_SAMPLES)
    g.disabled = tuple(sorted(disabled_pairs(robot, geometry=g)))
    g.source = f"sampled ({DEFAULT_SAMPLES} configurations, seed 0)"
    return _install(robot, g)


def use_srdf(robot: Robot, srdf: str | Path) -> RobotGeometry:
    """Use the ``<disable_collisions>`` pairs of ``srdf`` (file path or XML text) for ``robot`` from now on.

    Raises:
        InputError: the SRDF does not parse or names a link without collision geometry.
        CollisionGeometryError: the URDF has no usable collision geometry.
    """
    g = RobotGeometry(robot)
    pairs = read_srdf(srdf)
    known = set(g.links)
    bad = sorted({n for p in pairs for n in (p.link1, p.link2) if n not in known})
    if bad:
        raise InputError(f"SRDF names link(s) {bad} that carry no collision geometry in {robot.name} "
                         f"(links with geometry: {', '.join(g.link_names)})")
    g.disabled = tuple(sorted(pairs))
    g.source = str(srdf) if isinstance(srdf, Path) or not str(srdf).lstrip().startswith("<") else "<SRDF text>"
    return _install(robot, g)


def _install(robot: Robot, g: RobotGeometry) -> RobotGeometry:
    _GEOMETRIES[robot] = g
    robot.collision_checkers.clear()  # built on the previous matrix
    return g


def disabled_pairs(robot: Robot, *, samples: int = DEFAULT_SAMPLES, seed: int = 0,
                   always_fraction: float = ALWAYS_FRACTION,
                   geometry: RobotGeometry | None = None) -> list[DisabledPair]:
    """The self-collision pairs to skip: adjacent, never and always colliding (see the module docstring).

    Deterministic for a given robot, ``samples`` and ``seed``.

    Raises:
        InputError: ``samples`` not a positive integer or ``always_fraction`` outside (0, 1].
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InputError(f"samples must be a positive integer, got {samples!r}")
    if not 0 < always_fraction <= 1:
        raise InputError(f"always_fraction must be in (0, 1], got {always_fraction!r}")
    g = geometry or RobotGeometry(robot)
    out = [DisabledPair(*sorted(p), "Adjacent") for p in g.link_pairs() if g.adjacent(*p)]
    candidates = [p for p in g.link_pairs() if not g.adjacent(*p)]
    gm = g.model.copy()
    wanted = set(map(frozenset, candidates))
    index: dict[frozenset[str], list[int]] = {}
    for i in range(gm.ngeoms):
        for j in range(i + 1, gm.ngeoms):
            key = frozenset((g.links[i], g.links[j]))
            if g.links[i] != g.links[j] and key in wanted:
                index.setdefault(key, []).append(len(gm.collisionPairs))
                gm.addCollisionPair(pin.CollisionPair(i, j))
    m = robot.model
    data, gdata = m.createData(), gm.createData()
    _no_cached_guess(gdata)
    rng = np.random.default_rng(seed)
    Q = rng.uniform(robot.lower, robot.upper, (int(samples), robot.dof))
    rows = [index.get(frozenset(p), []) for p in candidates]
    hits = np.zeros(len(candidates), dtype=np.int64)
    results = gdata.collisionResults
    for q in Q:
        pin.computeCollisions(m, data, gm, gdata, q, False)
        flags = [r.isCollision() for r in results]
        for c, ks in enumerate(rows):
            if any(flags[k] for k in ks):
                hits[c] += 1
    for p, h in zip(candidates, hits):
        if h == 0:
            out.append(DisabledPair(*sorted(p), "Never"))
        elif h >= always_fraction * samples:
            out.append(DisabledPair(*sorted(p), "Always"))
    return sorted(out)


def srdf_text(robot: Robot, pairs: list[DisabledPair], comment: str = "") -> str:
    """An SRDF document holding ``pairs`` as ``<disable_collisions>`` elements."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{robot.name}">']
    if comment:
        lines.append(f"  <!-- {comment} -->")
    lines += [f'  <disable_collisions link1="{p.link1}" link2="{p.link2}" reason="{p.reason}"/>'
              for p in sorted(pairs)]
    lines += ["</robot>", ""]
    return "\n".join(lines)


def read_srdf(srdf: str | Path) -> list[DisabledPair]:
    """The ``<disable_collisions>`` pairs of an SRDF file (path) or XML text.

    Raises:
        InputError: the file cannot be read, is not XML, or an element lacks link1/link2.
    """
    text = str(srdf)
    if isinstance(srdf, Path) or not text.lstrip().startswith("<"):
        try:
            text = Path(srdf).read_text()
        except OSError as exc:
            raise InputError(f"cannot read SRDF {srdf} ({exc.strerror or exc})") from None
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InputError(f"SRDF {srdf if isinstance(srdf, Path) else '<text>'} is not valid XML ({exc})") from None
    out = []
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if not a or not b:
            raise InputError(f"<disable_collisions> needs link1 and link2, got {el.attrib}")
        out.append(DisabledPair(*sorted((a, b)), el.get("reason", "User")))  # type: ignore[arg-type]
    return sorted(out)
