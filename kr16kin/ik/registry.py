"""The table of IK solvers, discovered through the entry-point group ``kr16kin.ik_solvers``.

A solver is a class following :class:`kr16kin.ik.result.IKSolver`. kr16kin's own solvers
are declared in its ``pyproject.toml`` exactly as a third party declares one::

    [project.entry-points."kr16kin.ik_solvers"]
    mysolver = "mypackage.module:MySolver"

after which ``robot.ik(T, solver="mysolver")`` finds it.

A solver class may declare what it can do beyond the protocol in a class attribute
``capabilities`` (a frozenset of names; none if absent), so that callers need not inspect its
signature. Known names: :data:`RAW_BRANCHES` (``solve(T, limits=False)`` returns the geometric
branches without applying the joint limits, flagged ``within_limits`` instead of dropped),
:data:`SCENE` (``solve(T, scene=...)`` uses the scene of a collision query in its search) and
:data:`VALIDATES_TARGET` (``solve_target(target, limits)`` validates the caller's target itself, as
:func:`kr16kin.poses.as_pose`: :func:`solve_pose` hands it over unchecked).

:func:`solve` is the one dispatch path of IK (:meth:`kr16kin.Robot.ik` and every module that
solves hand over to it): validate the target and seed, find the robot's instance of the solver
(built once per robot and kept with it, in ``robot.solver_instances``), check the options
against the solver's signature, solve, and flag the result's collisions when asked
(:func:`with_collisions`, which asks the cell's checker and wraps the result). :func:`solve_batch`
is the same for :meth:`kr16kin.Robot.ik_batch` (fixed slots); :func:`default_solver` and
:func:`family` answer :meth:`kr16kin.Robot.default_solver` and :attr:`kr16kin.Robot.family`.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections import Counter
from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..cell.collision import checker, pair_label
from ..errors import InputError, KinematicsError, UnknownSolverError, check_flag
from ..joints import check_q
from ..poses import as_pose, as_poses
from .result import RAW_BRANCHES, SCENE, VALIDATES_TARGET

if TYPE_CHECKING:
    from ..cell.scene import Scene
    from ..chain.model import Arm
    from .closed_form.family import Family
    from .closed_form.solver import BatchIKResult
    from .result import IKResult, IKSolver

__all__ = ["GROUP", "RAW_BRANCHES", "SCENE", "VALIDATES_TARGET", "available", "capabilities", "check_options", "default_solver", "family",
           "get", "solver_for", "solve", "solve_batch", "solve_pose", "with_collisions"]

GROUP = "kr16kin.ik_solvers"



def capabilities(solver: Any) -> frozenset[str]:
    """The capabilities a solver (class or instance) declares; empty when it declares none."""
    caps: Any = getattr(solver, "capabilities", frozenset())
    return caps if isinstance(caps, frozenset) else frozenset(caps)


@lru_cache(maxsize=1)
def _entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def available() -> list[str]:
    """Names of the registered IK solvers, sorted."""
    return sorted(_entry_points())


def get(name: str) -> type[IKSolver]:
    """The solver class registered as ``name``.

    Raises:
        UnknownSolverError: no solver of that name (the message lists the available ones).
    """
    eps = _entry_points()
    if name not in eps:
        raise UnknownSolverError(name, available())
    return eps[name].load()


def solver_for(robot: Arm, name: str) -> IKSolver:
    """The instance of solver ``name`` for ``robot``, built on first use and kept for the robot's life.

    Instances live in ``robot.solver_instances`` (a solver holds its robot, so only the robot
    may hold it: a table here would keep every robot alive).

    Raises:
        UnknownSolverError: no solver of that name.
    """
    cache = robot.solver_instances
    try:
        return cache[name]
    except KeyError:
        pass
    except TypeError:  # an unhashable name
        raise UnknownSolverError(name, available()) from None
    if not isinstance(name, str):
        raise UnknownSolverError(name, available())
    solver = cache[name] = get(name)(robot)
    return solver


def default_solver(robot: Arm) -> str:
    """The solver :func:`solve` uses without a name: ``"analytic"`` (the arm's closed-form family)
    when one fits, else ``"general"`` (every solution of any 6R arm); found once per robot and kept
    in ``robot.default_solver_name``."""
    name = robot.default_solver_name
    if name is None:
        try:
            solver_for(robot, "analytic")
            name = "analytic"
        except KinematicsError:
            name = "general"
        robot.default_solver_name = name
    return name


def family(robot: Arm) -> Family:
    """The closed-form IK family of ``robot`` (:class:`kr16kin.ik.closed_form.family.Family`).

    Raises:
        KinematicsError: no closed-form family fits (the message says why each was refused).
    """
    return solver_for(robot, "analytic").family  # type: ignore[attr-defined]


def solve(robot: Arm, target: Any, solver: str | None = None, *, q_seed: ArrayLike | None = None,
          base_frame: Any = None, **options: Any) -> IKResult:
    """Inverse kinematics of the TCP pose ``target`` (base frame) with the registered ``solver``.

    Args:
        robot: the arm.
        target: 4x4 pose or :class:`pinocchio.SE3`.
        solver: a name from :func:`available`; None: :func:`default_solver`.
        q_seed: if given, ``(6,)``; solutions are sorted by joint-space distance to it.
        base_frame: if given, ``target`` is in this workpiece frame (its pose in the base frame):
            the solved pose is ``base_frame @ target``.
        **options: passed to the solver (checked against its ``solve`` signature), except
            ``scene``, ``collision_free`` and ``clearance`` [m]: the result is flagged by
            :func:`with_collisions` (closer than ``clearance`` counts as colliding).

    Raises:
        UnknownSolverError: ``solver`` is not registered.
        InputError: a malformed target, frame or seed, or an option the solver does not take.
    """
    if q_seed is None and base_frame is None and not options:
        return solve_pose(robot, target, solver)
    T = as_pose(target, "target")
    if base_frame is not None:
        T = as_pose(base_frame, "base_frame") @ T
    if solver is None:
        solver = robot.default_solver_name or default_solver(robot)
    s = solver_for(robot, solver)
    seed = None if q_seed is None else check_q(q_seed, robot.dof, "q_seed")
    if seed is not None and seed.ndim != 1:
        raise InputError(f"q_seed must have shape ({robot.dof},), got {seed.shape}")
    scene, collision_free = options.pop("scene", None), options.pop("collision_free", False)
    clearance = options.pop("clearance", 0.0)
    if SCENE in capabilities(s):
        if scene is not None:
            options["scene"] = scene  # a solver that searches collision-free (the Bees Algorithm) sees it too
        if "clearance" in inspect.signature(s.solve).parameters:
            options["clearance"] = clearance  # and searches with the same clearance
    if options:
        check_options(solver, s, options)
    result = s.solve(T, q_seed=seed, **options)
    result = result.sorted_by(seed) if seed is not None else result
    if scene is not None or collision_free is not False:
        result = with_collisions(robot, result, scene, collision_free, clearance=clearance)
    return result


def solve_pose(robot: Arm, target: Any, solver: str | None = None, options: dict[str, Any] | None = None) -> IKResult:
    """:func:`solve` without seed or frame (the common call, without the keyword plumbing: a tenth of a
    closed-form single-pose solve). ``options`` (a dict: :meth:`kr16kin.Robot.ik` hands over its own)
    go to :func:`solve`, except ``limits`` alone to a solver that takes it (:data:`RAW_BRANCHES`).

    Raises:
        UnknownSolverError: ``solver`` is not registered.
        InputError: a malformed target or option.
    """
    name = solver if solver is not None else robot.default_solver_name
    s: Any = robot.solver_instances.get(name) if type(name) is str else None
    if s is None:  # the first call (or a bad name): a malformed target is refused before a solver is found or built
        as_pose(target, "target")
        s = solver_for(robot, solver if solver is not None else default_solver(robot))  # UnknownSolverError: a bad name
    caps = getattr(s, "capabilities", ())
    if not options:
        return s.solve_target(target) if VALIDATES_TARGET in caps else s.solve(as_pose(target, "target"))
    if len(options) == 1 and "limits" in options and RAW_BRANCHES in caps:
        if VALIDATES_TARGET in caps:
            return s.solve_target(target, options["limits"])
        return s.solve(as_pose(target, "target"), limits=options["limits"])
    return solve(robot, as_pose(target, "target"), solver, **options)


def with_collisions(robot: Arm, result: IKResult, scene: Scene | None = None, collision_free: bool = False, *,
                    clearance: float = 0.0) -> IKResult:
    """A new ``result`` with :attr:`IKResult.collisions` filled in (the first colliding pair per solution,
    from the cell's :func:`kr16kin.cell.collision.checker`); ``result`` itself is not changed.

    The one place where every solver's answer is checked (:func:`solve` calls it when given
    ``scene=`` or ``collision_free=``). With ``collision_free=True`` the colliding solutions are
    dropped and ``message`` says how many and on which pairs; ``success`` then also needs a
    solution left.

    Raises:
        InputError: ``collision_free`` not a bool, a bad scene or clearance.
    """
    check_flag(collision_free, "collision_free")
    c = checker(robot, scene, clearance)
    cols = tuple(c.first(q) for q in result.solutions)
    out = dataclasses.replace(result, collisions=cols)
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
    return dataclasses.replace(kept, success=bool(kept.success and keep),
                               message=f"{note}; {result.message}" if result.message else note)


def solve_batch(robot: Arm, targets: Any, **options: Any) -> BatchIKResult:
    """IK of ``(N, 4, 4)`` targets in fixed slots by :func:`default_solver`: ``(N, 8, 6)``
    closed-form branches, ``(N, 16, 6)`` from the general solver, or ``(N, 144, 6)`` holding the
    documented sample of an arm with a continuum of solutions (:mod:`kr16kin.ik.continuum`);
    ``found`` / ``truncated`` of the result say when a target had more solutions than slots.

    See :meth:`kr16kin.ik.closed_form.solver.AnalyticSolver.solve_batch`.

    Raises:
        InputError: malformed targets or an unknown option.
        KinematicsError: the arm fits no closed-form family.
    """
    name = default_solver(robot)
    s: Any = solver_for(robot, name)  # AnalyticSolver or GeneralSolver: both have solve_batch
    if options:
        check_options(name, s, options, "solve_batch")
    return s.solve_batch(as_poses(targets, "targets", copy=False), **options)  # the solvers only read them


_OPTIONS: dict[tuple[type, str], frozenset[str] | None] = {}


def check_options(name: str, solver: Any, options: dict[str, Any], method: str = "solve") -> None:
    """Refuse options the solver's ``method`` does not take, naming the ones it does.

    Raises:
        InputError: an option ``method`` has no parameter for (solvers taking ``**options``
            accept everything).
    """
    key = (type(solver), method)
    if key not in _OPTIONS:
        params = inspect.signature(getattr(type(solver), method)).parameters.values()
        _OPTIONS[key] = (None if any(p.kind is p.VAR_KEYWORD for p in params)
                         else frozenset(p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
                                        and p.name not in ("self", "target", "targets", "q_seed")))
    accepted = _OPTIONS[key]
    if accepted is not None and not accepted.issuperset(options):
        bad = sorted(set(options) - accepted)
        raise InputError(f"solver {name!r} has no option {', '.join(map(repr, bad))}; "
                         f"it takes {', '.join(sorted(accepted)) or 'no options'}")
