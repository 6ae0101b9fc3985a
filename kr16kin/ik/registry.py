"""The table of IK solvers, discovered through the entry-point group ``kr16kin.ik_solvers``.

A solver is a class following :class:`kr16kin.ik.result.IKSolver`. kr16kin's own solvers
are declared in its ``pyproject.toml`` exactly as a third party declares one::

    [project.entry-points."kr16kin.ik_solvers"]
    mysolver = "mypackage.module:MySolver"

after which ``robot.ik(T, solver="mysolver")`` finds it.

A solver class may declare what it can do beyond the protocol in a class attribute
``capabilities`` (a frozenset of names; none if absent), so that callers need not inspect its
signature. Known names: :data:`RAW_BRANCHES` (``solve(T, limits=False)`` returns the geometric
branches without applying the joint limits, flagged ``within_limits`` instead of dropped) and
:data:`SCENE` (``solve(T, scene=...)`` uses the scene of a collision query in its search).

:func:`solve` is what :meth:`kr16kin.Robot.ik` hands over to: validate the target and seed,
find the robot's instance of the solver (built once per robot and kept with it, in
``robot.solver_instances``), check the options against the solver's signature and
solve. :func:`solve_batch` is the same for :meth:`kr16kin.Robot.ik_batch` (closed form).
"""

from __future__ import annotations

import inspect
from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from ..errors import InputError, UnknownSolverError
from ..joints import check_q
from ..poses import as_pose, as_poses

if TYPE_CHECKING:
    from ..robot import Robot
    from .closed_form.solver import BatchIKResult
    from .result import IKResult, IKSolver

__all__ = ["GROUP", "RAW_BRANCHES", "SCENE", "available", "capabilities", "check_options", "get", "solver_for", "solve",
           "solve_batch"]

GROUP = "kr16kin.ik_solvers"

#: Capability: ``solve(T, limits=False)`` returns the raw geometric branches (see the module docstring).
RAW_BRANCHES = "raw_branches"
#: Capability: ``solve(T, scene=...)`` takes the scene of a collision query (:func:`solve` passes it on).
SCENE = "scene"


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


def solver_for(robot: Robot, name: str) -> IKSolver:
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


def solve(robot: Robot, target: Any, solver: str | None = None, *, q_seed: ArrayLike | None = None,
          **options: Any) -> IKResult:
    """Inverse kinematics of the TCP pose ``target`` (base frame) with the registered ``solver``.

    Args:
        robot: the arm.
        target: 4x4 pose or :class:`pinocchio.SE3`.
        solver: a name from :func:`available`; None: :meth:`kr16kin.Robot.default_solver`.
        q_seed: if given, ``(6,)``; solutions are sorted by joint-space distance to it.
        **options: passed to the solver (checked against its ``solve`` signature), except
            ``scene``, ``collision_free`` and ``clearance`` [m]: the result is flagged by
            :func:`kr16kin.cell.collision.flag_ik` (closer than ``clearance`` counts as colliding).

    Raises:
        UnknownSolverError: ``solver`` is not registered.
        InputError: a malformed target or seed, or an option the solver does not take.
    """
    T = as_pose(target, "target")
    if solver is None:
        solver = robot.default_solver()
    s = solver_for(robot, solver)
    if q_seed is None and not options:  # the common call, without the keyword plumbing
        return s.solve(T)
    seed = None if q_seed is None else check_q(q_seed, robot.dof, "q_seed")
    if seed is not None and seed.ndim != 1:
        raise InputError(f"q_seed must have shape ({robot.dof},), got {seed.shape}")
    scene, collision_free = options.pop("scene", None), options.pop("collision_free", False)
    clearance = options.pop("clearance", 0.0)
    if scene is not None and SCENE in capabilities(s):
        options["scene"] = scene  # a solver that searches collision-free (the Bees Algorithm) sees it too
    if SCENE in capabilities(s) and "clearance" in inspect.signature(s.solve).parameters:
        options["clearance"] = clearance  # and searches with the same clearance
    if options:
        check_options(solver, s, options)
    result = s.solve(T, q_seed=seed, **options)
    result = result.sorted_by(seed) if seed is not None else result
    if scene is not None or collision_free is not False:
        from ..cell.collision import flag_ik

        result = flag_ik(robot, result, scene, collision_free, clearance=clearance)
    return result


def solve_batch(robot: Robot, targets: Any, **options: Any) -> BatchIKResult:
    """IK of ``(N, 4, 4)`` targets in fixed slots by :meth:`kr16kin.Robot.default_solver`: ``(N, 8, 6)``
    closed-form branches, or ``(N, 16, 6)`` from the general solver.

    See :meth:`kr16kin.ik.closed_form.solver.AnalyticSolver.solve_batch`.

    Raises:
        InputError: malformed targets or an unknown option.
        KinematicsError: the arm fits no closed-form family.
    """
    name = robot.default_solver()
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
    if accepted is not None:
        bad = sorted(set(options) - accepted)
        if bad:
            raise InputError(f"solver {name!r} has no option {', '.join(map(repr, bad))}; "
                             f"it takes {', '.join(sorted(accepted)) or 'no options'}")
