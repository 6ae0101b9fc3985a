"""The robot a user holds: the arm model with one-line hand-offs to IK, the cell and the planner.

:class:`Robot` is :class:`kr16kin.chain.model.Arm` (the URDF's chain as a Pinocchio model: FK,
Jacobians, limits, tool, geometry; constructors :meth:`~Arm.kr16`, :meth:`~Arm.from_urdf`,
:meth:`~Arm.from_dh`, :meth:`~Arm.from_opw`, :meth:`~Arm.with_tool`) plus the methods that hand
over to the layers built on it: :meth:`ik`, :meth:`ik_batch`, :meth:`default_solver`,
:attr:`family` (:mod:`kr16kin.ik.registry`), :meth:`ik_kuka` (:mod:`kr16kin.ik.kuka`),
:meth:`in_collision`, :meth:`collisions`, :meth:`distance` (:mod:`kr16kin.cell.collision`) and
:meth:`plan` (:mod:`kr16kin.plan`). It computes nothing itself; everything below it takes an
:class:`~kr16kin.chain.model.Arm`, and whatever builds a new arm from one keeps its class, so a
user's copies are :class:`Robot` too.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cell import collision
from .cell.collision import Clearance
from .cell.scene import Scene
from .chain.model import Arm, bundled_urdf, register_user_class
from .chain.table import ChainJoint
from .ik import kuka, registry
from .ik.result import RAW_BRANCHES, VALIDATES_TARGET
from .joints import check_q
from .plan import plan

if TYPE_CHECKING:
    from .ik.closed_form.family import Family
    from .ik.closed_form.solver import BatchIKResult
    from .ik.result import IKResult
    from .plan import PlanResult

__all__ = ["Robot", "ChainJoint", "check_q", "bundled_urdf"]


class _SolverDefault:
    """:meth:`Robot.ik`'s ``limits`` when not given: the solver's own default (not passed on)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "<the solver's default>"


_SOLVER_DEFAULT: Any = _SolverDefault()


class Robot(Arm):
    """A 6R arm (:class:`~kr16kin.chain.model.Arm`: model, FK, Jacobians, limits) with IK, collision
    queries and planning. Build one with :meth:`kr16` (the bundled KUKA KR 16-2) or :meth:`from_urdf`."""

    #: The default solver's ``solve_target`` (bound), set by the first :meth:`ik` call that built a default
    #: solver taking the target as given and ``limits`` (:data:`~kr16kin.ik.result.VALIDATES_TARGET`,
    #: :data:`~kr16kin.ik.result.RAW_BRANCHES`): the common call's one look-up. None until then.
    _solve_target: Any = None
    #: The default solver's ``solve_targets`` (bound: ``solve_batch`` of targets as given, validated as
    #: :func:`kr16kin.ik.registry.solve_batch` does), set by the first :meth:`ik_batch` call (which built it).
    _solve_batch: Any = None

    def default_solver(self) -> str:
        """The solver :meth:`ik` uses without ``solver=``: ``"analytic"`` (the arm's closed-form family)
        when one fits, else ``"general"`` (every solution of any 6R arm); :func:`kr16kin.ik.registry.default_solver`."""
        return registry.default_solver(self)

    def ik(self, target: Any, solver: str | None = None, *, q_seed: ArrayLike | None = None, base_frame: Any = None,
           limits: bool = _SOLVER_DEFAULT, **options: Any) -> IKResult:
        """Inverse kinematics of the TCP pose ``target``: :func:`kr16kin.ik.registry.solve` on this robot.

        Args:
            target: 4x4 pose, :class:`pinocchio.SE3` (KUKA XYZABC: use :func:`kr16kin.poses.from_kuka`).
            solver: a name from :func:`kr16kin.ik.available`; default :meth:`default_solver`
                (the closed form when the arm has one, else the general 6R solver: every
                solution either way).
            q_seed: if given, solutions are sorted by joint-space distance to it.
            base_frame: if given, ``target`` is expressed in this workpiece frame (4x4, its pose in
                the robot's base frame, as KUKA's ``$BASE``): the solved pose is ``base_frame @ target``.
            limits: passed to the solver when given (the closed form and the general solver take it:
                True, their default, every in-limit solution; False the raw geometric branches, flagged
                ``within_limits``; anything else is refused); a solver without it refuses it like any
                other option.
            **options: passed to the solver, except ``scene`` (a :class:`kr16kin.cell.scene.Scene`:
                every solution is checked against it and against self-collision,
                :attr:`IKResult.collisions`), ``collision_free`` (keep only the free solutions;
                self-collision only without a scene) and ``clearance`` [m], see
                :func:`kr16kin.ik.registry.with_collisions`.

        Returns:
            An :class:`kr16kin.ik.IKResult`; an unreachable target gives an empty result with a message.

        Raises:
            UnknownSolverError: ``solver`` is not registered.
            InputError: a malformed target, seed or option.
        """
        if solver is None and q_seed is None and base_frame is None and not options:
            # the common calls: straight to the default solver's solve_target once it is built (it validates
            # the target as registry.solve_pose would: VALIDATES_TARGET; it takes limits: RAW_BRANCHES)
            fast = self._solve_target
            if fast is not None:
                return fast(target) if limits is _SOLVER_DEFAULT else fast(target, limits)
        if limits is not _SOLVER_DEFAULT:
            options["limits"] = limits
        if q_seed is None and base_frame is None:
            result = registry.solve_pose(self, target, solver, options)
            if solver is None and self._solve_target is None:
                s: Any = self.solver_instances.get(self.default_solver_name)  # type: ignore[arg-type]
                caps = getattr(s, "capabilities", ())
                if VALIDATES_TARGET in caps and RAW_BRANCHES in caps:
                    self._solve_target = s.solve_target  # a bound method: the solver and its robot live together
            return result
        return registry.solve(self, target, solver, q_seed=q_seed, base_frame=base_frame, **options)

    def ik_batch(self, targets: Any, limits: bool = _SOLVER_DEFAULT, **options: Any) -> BatchIKResult:
        """IK of ``(N, 4, 4)`` targets, every solution in fixed slots: ``(N, 8, 6)`` branches by the
        closed form when the arm has one, else ``(N, 16, 6)`` by the general solver (48 slots on a
        chain with a mimic coupling, 144 on an arm with a continuum of solutions; NaN: none;
        ``found`` and ``truncated`` say when a pose had more); :func:`kr16kin.ik.registry.solve_batch`
        on this robot."""
        fast = self._solve_batch
        if fast is not None and not options:  # the common calls: the default solver's solve_targets once it is built
            return fast(targets) if limits is _SOLVER_DEFAULT else fast(targets, limits)
        if limits is not _SOLVER_DEFAULT:
            options["limits"] = limits
        result = registry.solve_batch(self, targets, **options)
        if fast is None:  # the closed form's (it validates the targets as registry.solve_batch does); None: the general solver
            self._solve_batch = getattr(self.solver_instances[self.default_solver_name], "solve_targets", None)  # type: ignore[index]
        return result

    def ik_kuka(self, x: float, y: float, z: float, a: float, b: float, c: float, s: int | str, t: int | str, *,
                base_frame: Any = None) -> IKResult:
        """The one solution a KUKA controller takes for ``E6POS {X x, Y y, Z z, A a, B b, C c, S s, T t}``
        (mm, deg; S/T ints or ``'B010'`` strings), or an empty result saying why; :func:`kr16kin.ik.kuka.ik_kuka`."""
        return kuka.ik_kuka(self, x, y, z, a, b, c, s, t, base_frame=base_frame)

    @property
    def family(self) -> Family:
        """The closed-form IK family of this arm (:class:`kr16kin.ik.closed_form.family.Family`):
        its kind, parameters, and whether it is exact or was snapped (``refined``, ``snap``: how
        far the snapped model is from this one), proven by FK when the solver was built.

        Raises:
            KinematicsError: no closed-form family fits (the message says why each was refused).
        """
        return registry.family(self)

    def in_collision(self, q: ArrayLike, scene: Scene | None = None, *,
                     clearance: float = 0.0) -> bool | NDArray[np.bool_]:
        """Whether ``q`` collides with itself or ``scene`` (closer than ``clearance`` [m] counts):
        ``(6,)`` -> bool, ``(N, 6)`` -> ``(N,)`` bool; :func:`kr16kin.cell.collision.in_collision`."""
        return collision.in_collision(self, q, scene, clearance=clearance)

    def collisions(self, q: ArrayLike, scene: Scene | None = None, *, clearance: float = 0.0) -> list[tuple[str, str]]:
        """Every pair closer than ``clearance`` [m] at ``q`` by name, e.g. ``[("link_3", "table")]``;
        :func:`kr16kin.cell.collision.collisions`."""
        return collision.collisions(self, q, scene, clearance=clearance)

    def distance(self, q: ArrayLike, scene: Scene | None = None) -> Clearance:
        """Smallest signed distance [m] at ``q`` (negative: penetration depth), its pair and nearest
        points; :func:`kr16kin.cell.collision.distance`."""
        return collision.distance(self, q, scene)

    def plan(self, start: ArrayLike, goal: Any, **options: Any) -> PlanResult:
        """A collision-free joint path from ``start`` to ``goal`` (joints, a pose: every IK branch, or a list),
        as a :class:`kr16kin.plan.PlanResult`; :func:`kr16kin.plan.plan` (options ``scene``, ``time_limit``,
        ``clearance``, ``seed``, ``planner``, ...)."""
        return plan(self, start, goal, **options)


register_user_class(Robot)
