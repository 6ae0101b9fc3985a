"""Collision queries: the robot against itself and a :class:`kr16kin.scene.Scene`, through coal.

What is checked, for a robot (its :class:`kr16kin.selfcollision.RobotGeometry`) and a scene:

* self-collision: the link pairs the self-collision matrix keeps (adjacent, never and
  always colliding pairs skipped, :mod:`kr16kin.selfcollision`);
* the scene: every moving robot geometry against every obstacle. Geometry fixed to the
  base (``base_link`` on the KR 16-2) is not checked against the scene: it does not move,
  and it is where the robot is mounted (a pedestal or floor under it would always touch).

Frames: obstacles are given in the cell frame; the scene's ``mount`` places the robot's
base in it, and the queries place each obstacle at ``T_world_base @ inv(mount) @ pose``
in Pinocchio's world (the URDF root). Distances and witness points are reported in the
robot's base frame [m].

Pairs are named at link level, ``("link_4", "pillar")`` or ``("link_2", "link_4")``, the
robot link first. Scene pairs are checked before self pairs, so the first reported pair
names an obstacle whenever one is hit.

Speed: a compiled sphere prefilter (:mod:`kr16kin.broadphase`) first settles, exactly, the
configurations far from any contact or deep in one. A batch (``(N, 6)``) sends the rest
in C++ through Pinocchio's ``computeCollisionsInParallel`` on a ``BroadPhaseManagerPool``
(a dynamic AABB tree: pairs whose axis-aligned boxes do not overlap never reach the narrow
phase; each configuration stops at its first contact), one thread. A single configuration
goes through ``pinocchio.computeCollisions`` on the ordered pair list, also stopping at
the first contact (and always when its pair is asked for, unless the prefilter found it
free). All use coal's exact narrow phase (GJK/EPA or the analytic pair routines) from a
fresh initial guess (see ``_no_cached_guess`` in :mod:`kr16kin.selfcollision`), so a batch
answer equals the single answers.

``margin`` [m] (a clearance): a pair counts as colliding when closer than ``margin``
(coal's ``security_margin``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .broadphase import SpherePrefilter
from .errors import InputError, check_flag
from .joints import check_q
from .scene import Scene
from .selfcollision import RobotGeometry, _no_cached_guess, robot_geometry

if TYPE_CHECKING:
    from .ik.result import IKResult
    from .robot import Robot

__all__ = ["Checker", "Clearance", "checker", "in_collision", "collisions", "first_collision", "distance",
           "flag_ik", "collision_objective", "first_collision_along", "TrajectoryCollision", "pair_label",
           "COLLISION_PENALTY"]

Pair = tuple[str, str]
_CACHE_SIZE = 8
_PREFILTER_MIN = 16  # batches smaller than this skip the numpy prefilter (its fixed cost)


@dataclass(frozen=True)
class Clearance:
    """:func:`distance`'s answer: the smallest distance over the checked pairs.

    Attributes:
        distance: [m]; negative when the pair penetrates (its depth, for primitive pairs).
        pair: the pair's names, robot link first.
        points: ``(2, 3)`` the nearest points on each, in the robot's base frame [m].
    """

    distance: float
    pair: Pair
    points: NDArray[np.float64]


def pair_label(pair: Pair) -> str:
    """``("link_4", "pillar")`` -> ``"link_4 vs pillar"``."""
    return f"{pair[0]} vs {pair[1]}"


def _margin(margin: float) -> float:
    try:
        m = float(margin)
    except (TypeError, ValueError):
        raise InputError(f"margin must be a number >= 0 [m], got {margin!r}") from None
    if not (np.isfinite(m) and m >= 0):
        raise InputError(f"margin must be a number >= 0 [m], got {margin!r}")
    return m


class Checker:
    """A robot's collision geometry with a scene's obstacles and the checked pairs.

    Build through :func:`checker` (cached per robot, scene and margin).

    Attributes:
        geometry: the ``pinocchio.GeometryModel`` (robot objects, then obstacles) with its pairs.
        pairs: the name pair of each geometry pair (robot link first), scene pairs first.
        n_scene_pairs, n_self_pairs: how many of each.
    """

    def __init__(self, robot: Robot, scene: Scene | None = None, margin: float = 0.0) -> None:
        rg: RobotGeometry = robot_geometry(robot)
        self.robot = robot
        self.scene = scene if scene is not None else Scene()
        self.margin = _margin(margin)
        gm = rg.model.copy()
        n_robot = gm.ngeoms
        names = list(rg.links)
        T_world = robot.T_world_base @ np.linalg.inv(self.scene.mount)
        for o in self.scene.objects:
            gm.addGeometryObject(pin.GeometryObject(o.name, 0, 0, pin.SE3(T_world @ o.pose), o.geometry()))
            names.append(o.name)
        moving = [i for i in range(n_robot) if rg.joints[i] > 0]
        scene_pairs = [(i, n_robot + k) for i in moving for k in range(len(self.scene))]
        self_pairs = rg.self_pairs()
        for i, j in scene_pairs + self_pairs:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        self.geometry = gm
        self.pairs: list[Pair] = [(names[i], names[j]) for i, j in scene_pairs + self_pairs]
        self.n_scene_pairs, self.n_self_pairs = len(scene_pairs), len(self_pairs)
        self._model = robot.model
        self._data = robot.model.createData()
        self._gdata = self._new_data(gm)
        self._pool: Any = None
        self._prefilter: SpherePrefilter | None = None
        self._code = np.empty(1, dtype=np.int8)
        self._T_base_world = robot.T_base_world

    def _new_data(self, gm: pin.GeometryModel) -> pin.GeometryData:
        gd = gm.createData()
        _no_cached_guess(gd)
        for req in gd.collisionRequests:
            req.security_margin = self.margin
        return gd

    @property
    def pool(self) -> Any:
        """The one-thread ``BroadPhaseManagerPool`` of the batch queries (built on first use)."""
        if self._pool is None:
            pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(self._model, self.geometry, 1)
            for gd in pool.getGeometryDatas():
                _no_cached_guess(gd)
                for req in gd.collisionRequests:
                    req.security_margin = self.margin
            pool.update(pool.getGeometryDatas()[0])  # re-sync the managers with the edited requests
            self._pool = pool
        return self._pool

    # ------------------------------------------------------------------ queries

    def _settled(self, q: NDArray[np.float64]) -> int:
        """The prefilter's verdict on one configuration: 1 colliding, 0 free, 2 undecided."""
        self._code[0] = 2
        self.prefilter.classify_into(q[None], self._code)
        return int(self._code[0])

    def _coal_any(self, q: NDArray[np.float64]) -> bool:
        return bool(pin.computeCollisions(self._model, self._data, self.geometry, self._gdata, q, True))

    def any(self, q: NDArray[np.float64]) -> bool:
        """Whether ``q`` ``(6,)`` collides: the prefilter's verdict, else coal's (first contact stops it)."""
        if not self.pairs:
            return False
        code = self._settled(q)
        return code == 1 if code != 2 else self._coal_any(q)

    @property
    def prefilter(self) -> SpherePrefilter:
        """The numpy sphere prefilter of the batch queries (:mod:`kr16kin.broadphase`)."""
        if self._prefilter is None:
            self._prefilter = SpherePrefilter(self)
        return self._prefilter

    def batch(self, Q: NDArray[np.float64], *, prefilter: bool = True) -> NDArray[np.bool_]:
        """``(N,)`` bool for ``(N, 6)`` configurations.

        The sphere prefilter settles the configurations far from or deep in a contact; the
        rest go through the C++ broad phase (first contact per configuration).
        ``prefilter=False``: everything through the broad phase.
        """
        if len(Q) == 0 or not self.pairs:
            return np.zeros(len(Q), dtype=bool)
        if not prefilter or len(Q) < _PREFILTER_MIN:
            return self._pool_batch(Q)
        hit, free = self.prefilter.classify(Q)
        todo = np.flatnonzero(~(hit | free))
        if len(todo):
            hit[todo] = self._pool_batch(Q[todo])
        return hit

    def _pool_batch(self, Q: NDArray[np.float64]) -> NDArray[np.bool_]:
        return np.asarray(pin.computeCollisionsInParallel(1, self.pool, np.asfortranarray(Q.T), True), dtype=bool)

    def first(self, q: NDArray[np.float64]) -> Pair | None:
        """The first colliding pair of ``q`` in check order (scene pairs first), or None."""
        if not self.pairs or self._settled(q) == 0 or not self._coal_any(q):
            return None
        for k, r in enumerate(self._gdata.collisionResults):
            if r.isCollision():
                return self.pairs[k]
        raise AssertionError("pinocchio reported a collision but no pair holds one")  # pragma: no cover

    def all(self, q: NDArray[np.float64]) -> list[Pair]:
        """Every colliding link/obstacle pair of ``q`` (each once, in check order)."""
        if not self.pairs:
            return []
        pin.computeCollisions(self._model, self._data, self.geometry, self._gdata, q, False)
        hits = [self.pairs[k] for k, r in enumerate(self._gdata.collisionResults) if r.isCollision()]
        return list(dict.fromkeys(hits))

    def distance(self, q: NDArray[np.float64]) -> Clearance:
        """The smallest distance over the checked pairs at ``q``."""
        if not self.pairs:
            raise InputError("no pair to measure: the scene is empty and every self-collision pair is disabled")
        k = int(pin.computeDistances(self._model, self._data, self.geometry, self._gdata, q))
        r = self._gdata.distanceResults[k]
        P = np.array([r.getNearestPoint1(), r.getNearestPoint2()])
        P = P @ self._T_base_world[:3, :3].T + self._T_base_world[:3, 3]
        return Clearance(float(r.min_distance), self.pairs[k], P)


def checker(robot: Robot, scene: Scene | None = None, margin: float = 0.0) -> Checker:
    """The :class:`Checker` of ``robot`` in ``scene`` (None: self-collision only), cached on the robot.

    Raises:
        CollisionGeometryError: the robot's URDF has no usable collision geometry.
        InputError: ``scene`` is not a :class:`Scene`, or a negative ``margin``.
    """
    if scene is not None and not isinstance(scene, Scene):
        raise InputError(f"scene must be a kr16kin.scene.Scene or None, got {type(scene).__name__}")
    m = _margin(margin)
    cache: dict[tuple[int, float], tuple[Any, Checker]] = robot.collision_checkers
    key = (id(scene), m)
    hit = cache.get(key)
    if hit is not None and hit[0] is scene:
        return hit[1]
    c = Checker(robot, scene, m)
    if len(cache) >= _CACHE_SIZE:
        cache.pop(next(iter(cache)))
    cache[key] = (scene, c)
    return c


def _q(robot: Robot, q: ArrayLike, single: bool = False) -> NDArray[np.float64]:
    a = check_q(q, robot.dof)
    if single and a.ndim != 1:
        raise InputError(f"q must have shape ({robot.dof},) here, got {a.shape}")
    return a


def in_collision(robot: Robot, q: ArrayLike, scene: Scene | None = None, *,
                 margin: float = 0.0) -> bool | NDArray[np.bool_]:
    """Whether ``q`` collides: ``(6,)`` -> bool, ``(N, 6)`` -> ``(N,)`` bool. Self-collision always counts.

    Raises:
        InputError: malformed ``q``, ``scene`` or ``margin``.
        CollisionGeometryError: the robot has no collision geometry.
    """
    a = _q(robot, q)
    c = checker(robot, scene, margin)
    return c.any(a) if a.ndim == 1 else c.batch(np.ascontiguousarray(a))


def collisions(robot: Robot, q: ArrayLike, scene: Scene | None = None, *, margin: float = 0.0) -> list[Pair]:
    """Every colliding pair at ``q`` ``(6,)``, by name (robot link first); ``[]`` when free."""
    return checker(robot, scene, margin).all(_q(robot, q, True))


def first_collision(robot: Robot, q: ArrayLike, scene: Scene | None = None, *, margin: float = 0.0) -> Pair | None:
    """The first colliding pair at ``q`` ``(6,)`` (an obstacle pair when there is one), or None."""
    return checker(robot, scene, margin).first(_q(robot, q, True))


def distance(robot: Robot, q: ArrayLike, scene: Scene | None = None) -> Clearance:
    """The smallest distance at ``q`` ``(6,)`` over the checked pairs, its pair and nearest points."""
    return checker(robot, scene).distance(_q(robot, q, True))


def flag_ik(robot: Robot, result: IKResult, scene: Scene | None = None, collision_free: bool = False, *,
            margin: float = 0.0) -> IKResult:
    """``result`` with :attr:`IKResult.collisions` filled in (the first colliding pair per solution).

    The one place where every solver's answer is checked (:meth:`kr16kin.Robot.ik` calls it
    when given ``scene=`` or ``collision_free=``). With ``collision_free=True`` the colliding
    solutions are dropped and ``message`` says how many and on which pairs; ``success`` then
    also needs a solution left.

    Raises:
        InputError: ``collision_free`` not a bool, a bad scene or margin.
    """
    check_flag(collision_free, "collision_free")
    c = checker(robot, scene, margin)
    cols = tuple(c.first(q) for q in result.solutions)
    out = replace(result, collisions=cols)
    if not collision_free:
        return out
    keep = [i for i, p in enumerate(cols) if p is None]
    dropped = len(cols) - len(keep)
    if not dropped:
        return out
    counts = Counter(pair_label(p) for p in cols if p is not None)
    why = ", ".join(f"{k}: {n}" for k, n in counts.most_common())
    note = (f"all {dropped} solutions collide ({why})" if not keep
            else f"{dropped} of {len(cols)} solutions dropped as colliding ({why})")
    kept = out.select(np.array(keep, dtype=int))
    return replace(kept, success=bool(kept.success and keep),
                   message=f"{note}; {result.message}" if result.message else note)


#: Added to an optimiser's fitness for a colliding configuration (:func:`collision_objective`); the
#: Bees Algorithm's fitness is in m^2 (1 m^2: worse than any free configuration within a metre).
COLLISION_PENALTY = 1.0


def collision_objective(robot: Robot, fitness: Any, scene: Scene | None = None, clearance: float = 0.0,
                        penalty: float = COLLISION_PENALTY) -> tuple[Any, Any]:
    """A vectorised fitness that also counts collision, and a free-configuration test.

    Returns ``(f, free)``: ``f(X) = fitness(X) + penalty * collides(X)`` for ``(P, 6)``
    swarms (one batched query per call), ``collides`` meaning closer than ``clearance`` [m]
    to an obstacle or to itself; ``free(q)`` is True for a ``(6,)`` configuration that is not.
    Used by the Bees Algorithm's ``avoid_collisions`` option (:mod:`kr16kin.ik.bees`).
    """
    c = checker(robot, scene, clearance)

    def f(X: NDArray[np.float64]) -> NDArray[np.float64]:
        return fitness(X) + penalty * c.batch(np.ascontiguousarray(X))

    def free(q: NDArray[np.float64]) -> bool:
        return not c.any(np.asarray(q, dtype=float))

    return f, free


@dataclass(frozen=True)
class TrajectoryCollision:
    """The first collision along sampled configurations: sample ``index`` at ``time`` [s], ``pair``; ``count`` colliding."""

    time: float
    index: int
    pair: Pair
    count: int

    def to_dict(self) -> dict[str, Any]:
        return {"time_s": self.time, "index": self.index, "pair": list(self.pair), "n_colliding_samples": self.count}

    def __str__(self) -> str:
        return f"collision at t = {self.time:.3f} s: {pair_label(self.pair)} ({self.count} colliding samples)"


def first_collision_along(robot: Robot, t: ArrayLike, Q: ArrayLike, scene: Scene | None = None) \
        -> TrajectoryCollision | None:
    """The first of the ``(M, 6)`` samples ``Q`` (at times ``t`` ``(M,)``) that collides, or None.

    One batched query over all samples, then the pair of the first colliding one.

    Raises:
        InputError: ``t`` and ``Q`` of different lengths, or malformed.
    """
    Qa = np.atleast_2d(_q(robot, Q))
    ta = np.asarray(t, dtype=float).ravel()
    if len(ta) != len(Qa):
        raise InputError(f"t has {len(ta)} times for {len(Qa)} configurations")
    c = checker(robot, scene)
    hit = c.batch(np.ascontiguousarray(Qa))
    if not hit.any():
        return None
    k = int(np.argmax(hit))
    pair = c.first(Qa[k])
    assert pair is not None, "batch and single queries disagree"
    return TrajectoryCollision(float(ta[k]), k, pair, int(hit.sum()))
