"""The robot's collision geometry and its self-collision matrix (which link pairs to skip).

Geometry: the URDF's ``<collision>`` elements (boxes, cylinders, spheres, capsules, meshes),
:meth:`kr16kin.Robot.collision_model`: meshes resolved and validated by :mod:`kr16kin.chain.meshes`
and checked as their convex hulls (or their surfaces, ``collision_meshes="exact"``), reduced
like :attr:`kr16kin.Robot.model` when joints off the chain are locked; each geometry object
is named by its link (its parent frame). Objects attached to the universe (joint 0: the
fixed base and anything fixed to it) do not move, and are checked against the scene too
(:mod:`kr16kin.cell.collision`).

Self-collision pairs skipped (:mod:`kr16kin.cell.selfpairs` derives them): a pair of links is exempt
only if it is ``Adjacent`` (on one rigid body, or on two bodies joined by one joint) or
``Never`` closer than the margin (:data:`kr16kin.cell.selfpairs.MARGIN`, 10 mm) anywhere in the joint
box: its minimum distance, found by sampling the joints that move the pair (corners and limits
included) and a local minimisation from the closest samples, stays above the margin. Every other
pair is checked. Meshes count as their convex hulls (never farther than the mesh). The pairs are
written and read as SRDF ``<disable_collisions link1= link2= reason=/>`` elements, the format
:func:`pinocchio.removeCollisionPairsFromXML` reads. A robot loaded from ``arm.urdf`` uses
``arm.srdf`` beside it when there is one (the bundled KR 16-2 ships ``urdf/kr16_2.srdf``,
written by ``tools/make_kr16_srdf.py`` with 1e6 samples per pair); else the pairs are derived
on first use with :data:`DEFAULT_SAMPLES` per pair (seed 0; seconds), the same way.
"""

from __future__ import annotations

import logging
import warnings
import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin

from ..errors import CollisionGeometryError, InputError, URDFError
from .selfpairs import MARGIN, link_shapes, pair_clearances

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["DisabledPair", "RobotGeometry", "robot_geometry", "use_srdf", "disabled_pairs", "srdf_text",
           "read_srdf", "DEFAULT_SAMPLES", "MARGIN"]

log = logging.getLogger(__name__)

#: Configurations sampled per link pair when a robot without an SRDF derives its pairs at load time
#: (then minimised from the closest; the bundled SRDF used 1e6).
DEFAULT_SAMPLES = 20_000

Reason = Literal["Adjacent", "Never"]


@dataclass(frozen=True, order=True)
class DisabledPair:
    """A link pair not checked for self-collision, and why (MoveIt's SRDF reasons).

    ``min_distance`` [m]: the smallest distance the derivation found (NaN when adjacent or read from a file).
    """

    link1: str
    link2: str
    reason: Reason
    min_distance: float = field(default=float("nan"), compare=False)


def _no_cached_guess(gdata: pin.GeometryData) -> None:
    """Start every GJK from coal's default guess.

    Pinocchio's GeometryData warm-starts each pair's GJK from the previous query's result
    (``enable_cached_gjk_guess``). With coal 3.0 that misses real contacts: over 5000 random
    configurations of an earlier KR 16-2 geometry a loop reusing one GeometryData reported 9
    colliding ones (cylinder against cylinder, up to 11 mm deep) as free, depending on the
    configurations queried before (``tools/repro_gjk_cached_guess.py``). A fresh guess is exact.
    """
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

    def __init__(self, robot: Arm, disabled: list[DisabledPair] | None = None, source: str = "") -> None:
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
_GEOMETRIES: weakref.WeakKeyDictionary[Arm, RobotGeometry] = weakref.WeakKeyDictionary()


def robot_geometry(robot: Arm) -> RobotGeometry:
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
    log.info("%s: deriving the self-collision pairs to skip (%d configurations per pair)", robot.name, DEFAULT_SAMPLES)
    g.disabled = tuple(sorted(disabled_pairs(robot, geometry=g)))
    g.source = f"derived ({DEFAULT_SAMPLES} configurations per pair + minimisation, seed 0, margin {MARGIN * 1e3:g} mm)"
    return _install(robot, g)


def use_srdf(robot: Arm, srdf: str | Path) -> RobotGeometry:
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


def _install(robot: Arm, g: RobotGeometry) -> RobotGeometry:
    _GEOMETRIES[robot] = g
    robot.collision_checkers.clear()  # built on the previous matrix
    return g


def disabled_pairs(robot: Arm, *, samples: int = DEFAULT_SAMPLES, seed: int = 0, margin: float = MARGIN,
                   geometry: RobotGeometry | None = None) -> list[DisabledPair]:
    """The self-collision pairs to skip: adjacent, or never closer than ``margin`` [m] (module docstring).

    The search (:func:`kr16kin.cell.selfpairs.pair_clearances`) runs on the URDF's collision geometry,
    meshes as their convex hulls; ``samples`` configurations per pair. Deterministic for a given
    robot, ``samples`` and ``seed``.

    Raises:
        InputError: ``samples`` not a positive integer, ``margin`` negative, or a joint with more than one dof.
        CollisionGeometryError: the URDF has no usable collision geometry.
    """
    g = geometry or RobotGeometry(robot)
    found = pair_clearances(robot.model, link_shapes(robot.model, g.model), robot.lower, robot.upper,
                            samples=samples, seed=seed, margin=margin)
    return sorted(DisabledPair(p.link1, p.link2, "Adjacent" if p.adjacent else "Never", p.min_distance)
                  for p in found if p.exempt)


def srdf_text(robot: Arm | str, pairs: list[DisabledPair], comment: str = "") -> str:
    """An SRDF document holding ``pairs`` as ``<disable_collisions>`` elements.

    ``comment`` (lines) goes in an XML comment at the top; a pair with a known ``min_distance``
    gets it as a comment on its line.
    """
    name = robot if isinstance(robot, str) else robot.name
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    if comment:
        body = "\n       ".join(comment.replace("--", "-").splitlines())
        lines.append(f"  <!-- {body} -->")
    for p in sorted(pairs):
        note = "" if np.isnan(p.min_distance) else f"  <!-- min distance found {p.min_distance * 1e3:.1f} mm -->"
        lines.append(f'  <disable_collisions link1="{p.link1}" link2="{p.link2}" reason="{p.reason}"/>{note}')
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
