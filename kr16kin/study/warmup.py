"""Compile the numba kernels before they are used or timed, and say so when that takes a while.

The kernels (FK, the closed forms, the Bees Algorithm) are compiled on first use and cached
on disk by numba (``cache=True``): about two minutes for all of them once per installation
(one for FK and the OPW closed form) on an idle 2-core machine, then a fraction of a second
to load. :func:`warm_up` runs :data:`STEPS` (each a small call of the public API
that compiles one group of kernels) before a command's timed work, so that no reported
timing includes compilation, and prints :data:`NOTICE` once on stderr when a step's kernels
are not in the disk cache yet (:func:`cold_steps`). ``kr16kin warmup`` runs every step (for
a container image build, say).

A new group of kernels is one entry in :data:`STEPS`: a name, the dispatchers it compiles
(``"module:function"``, checked against numba's cache index), the seconds it takes cold
(for the notice), and the call that compiles it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from .. import jit
from ..errors import KinematicsError
from ..ik.closed_form.detect import detect
from ..jit import Step
from ..poses import as_pose, as_poses
from ..robot import Robot

__all__ = ["LATER", "NOTICE", "STEPS", "Step", "cold_steps", "ready", "steps_for", "warm_up"]  # Step: kr16kin.jit.Step


def _kr16():
    return Robot.kr16()


def _fk() -> None:
    robot = _kr16()
    as_pose(robot.fk(np.zeros(6)))
    as_poses(robot.fk_batch(np.zeros((2, 6))))  # a small batch: one compiled check
    big = np.tile(np.eye(4), (8192, 1, 1))  # a large one: checked over threads, and not copied when clean
    as_poses(big)
    as_poses(big, copy=False)


def _opw() -> None:
    robot = _kr16()
    robot.ik(robot.fk(np.radians([10, -80, 95, 30, 40, -60])))


def _opw_batch() -> None:
    robot = _kr16()
    robot.ik_batch(robot.fk(np.radians([10, -80, 95, 30, 40, -60]))[None])


#: A UR5 by its published DH table (d1, a2, a3, d4, d5, d6), only to compile the UR kernels.
_UR5 = """<robot name="ur5_dh"><link name="base"/>{links}
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.089159"/>{lim}</joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
 <origin rpy="1.5707963267948966 0 0"/>{lim}</joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="-0.425 0 0"/>{lim}</joint>
<joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><origin xyz="-0.39225 0 0.10915"/>{lim}</joint>
<joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/>
 <origin xyz="0 -0.09465 0" rpy="1.5707963267948966 0 0"/>{lim}</joint>
<joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/>
 <origin xyz="0 0.0823 0" rpy="-1.5707963267948966 0 0"/>{lim}</joint>
</robot>"""


def _ur5() -> Robot:
    link = ('<link name="l{i}"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    lim = '<axis xyz="0 0 1"/><limit lower="-6.283" upper="6.283" effort="100" velocity="3"/>'
    return Robot(_UR5.format(links="".join(link.format(i=i) for i in range(1, 7)), lim=lim))


def _ur() -> None:
    robot = _ur5()
    robot.ik(robot.fk(np.array([0.3, -1.2, 1.1, -0.4, 0.9, 0.2])))


def _ur_batch() -> None:
    robot = _ur5()
    robot.ik_batch(robot.fk(np.array([0.3, -1.2, 1.1, -0.4, 0.9, 0.2]))[None])


#: Three arms of the subproblem families, only to compile their kernels: joint axes ``H`` and joint origins ``P``
#: (from the previous joint; the tool's last), every link frame aligned with the base at q = 0 (IK-Geo's form):
#: a spherical wrist on a non-OPW arm (axis 2 tilted), three parallel axes with a tilted axis 5 (not a UR arm),
#: axes 1-3 parallel with axes 5 and 6 meeting off axis 4.
_HP_ARMS = {
    "spherical": (((0, 0, 1), (0, .6, .8), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0)),
                  ((0, 0, .4), (.1, .02, 0), (.03, .05, .5), (.4, .1, .02), (0, 0, 0), (0, 0, 0), (.1, 0, 0))),
    "parallel3": (((0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (.6, 0, .8), (0, 0, 1)),
                  ((0, 0, .4), (.1, 0, 0), (0, 0, .5), (.4, 0, .05), (.1, .1, 0), (.1, 0, .1), (.1, 0, 0))),
    "parallel123": (((0, 0, 1), (0, 0, 1), (0, 0, 1), (1, 0, 0), (0, 1, 0), (1, 0, 0)),
                    ((0, 0, .4), (.3, 0, 0), (.3, .05, 0), (.1, 0, .2), (0, 0, .1), (0, 0, 0), (.1, 0, 0))),
}


def _hp_robot(kind: str) -> Robot:
    H, P = _HP_ARMS[kind]
    xyz = lambda v: " ".join(map(str, v))  # noqa: E731
    link = ('<link name="l{}"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    joints = "".join(f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
                     f'<origin xyz="{xyz(P[i])}"/><axis xyz="{xyz(H[i])}"/>'
                     '<limit lower="-3.1416" upper="3.1416" effort="100" velocity="3"/></joint>' for i in range(6))
    return Robot(f'<robot name="kr16kin_warmup_{kind}">{"".join(link.format(i) for i in range(7))}<link name="tool0"/>'
                 f'{joints}<joint name="flange" type="fixed"><parent link="l6"/><child link="tool0"/>'
                 f'<origin xyz="{xyz(P[6])}"/></joint></robot>')


def _family(kind: str, batch: bool) -> None:
    robot = _hp_robot(kind)
    T = robot.fk(np.array([0.3, -0.5, 0.7, 0.2, 0.9, -0.4]))
    robot.ik_batch(T[None]) if batch else robot.ik(T)


def _spherical() -> None:
    _family("spherical", False)


def _spherical_batch() -> None:
    _family("spherical", True)


def _parallel3() -> None:
    _family("parallel3", False)


def _parallel3_batch() -> None:
    _family("parallel3", True)


def _parallel123() -> None:
    _family("parallel123", False)


def _parallel123_batch() -> None:
    _family("parallel123", True)


def _collisions() -> None:
    from .cell import demo_cell  # here, not at the top: `kr16kin ik` imports this module, and needs no cell

    # a batch large enough to go through the prefilter (smaller ones skip it, and its kernel); one
    # configuration's pairs (what a verdict's names and the cell report use)
    robot, cell = _kr16(), demo_cell()
    robot.in_collision(np.zeros((64, 6)), cell)
    robot.collisions(np.zeros(6), cell)


def _general() -> None:
    p2 = np.pi / 2  # an offset wrist (UFactory xArm 6, standard DH): no closed-form family
    arm = Robot.from_dh(a=[0, 0.28948866, 0.0775, 0, 0.076, 0], alpha=[-p2, 0, -p2, p2, -p2, 0],
                        d=[0.267, 0, 0, 0.3425, 0, 0.097], theta=[0, -1.3849179, 1.3849179, 0, 0, 0],
                        name="kr16kin_warmup_xarm6")
    T = arm.fk(np.array([0.3, 0.2, -1.0, 0.7, 1.0, -0.4]))
    arm.ik(T, solver="general")
    arm.ik_batch(T[None])


def _bees() -> None:
    # the optimiser alone (its kernels take the same types whatever the objective) and the branch labels: no
    # closed form compiled with it, so a helper process can compile it while this one does the closed form
    from ..ik.result import label_branches
    from ..optim.bees import minimize

    minimize(lambda X: (X * X).sum(1), -np.ones(6), np.ones(6), parameters="niching", seed=0, max_iterations=30)
    label_branches(_kr16(), np.zeros((1, 6)))  # the BA's labels (the closed form's are compiled into its kernel)


def _planner() -> None:
    # an edge checker builds its certified edges, which compile (or load) the march before any time limit
    from ..plan.validity import EdgeChecker
    from .cell import demo_cell

    EdgeChecker(_kr16(), demo_cell(), 0.0)


def _reach() -> None:
    from ..reach.warmup import reach_kernels

    reach_kernels(_kr16())


#: Every group of kernels, in the order :func:`warm_up` runs them (``cold_s``: the CPU seconds of each
#: step in one process on an empty cache, ``tools/compile_profile.py -- demo -q`` on 2026-12-25 at load 5,
#: a busy 2-core machine (FK, the general solver and the capability map: earlier estimates); the demo
#: compiles the last three in a helper process while it goes on (:func:`kr16kin.study.demo.run_demo`)).
STEPS: tuple[Step, ...] = (
    Step("forward kinematics", ("kr16kin.chain.kernel:fk_batch", "kr16kin.poses:_pose_ok", "kr16kin.poses:_all_ok",
                                "kr16kin.poses:_poses_ok", "kr16kin.poses:_poses_clean"),
         2.0, _fk),
    Step("closed-form IK (OPW family)", ("kr16kin.ik.closed_form.opw_kernel:single",), 16.0, _opw),
    Step("closed-form IK batches (OPW family)", ("kr16kin.ik.closed_form.opw_kernel:batch",), 8.0, _opw_batch,
         "closed-form IK (OPW family)"),  # a robot's closed form loads its single-pose kernel
    Step("closed-form IK (UR family)", ("kr16kin.ik.closed_form.ur_kernel:single",), 10.0, _ur),
    Step("closed-form IK batches (UR family)", ("kr16kin.ik.closed_form.ur_kernel:batch",), 6.0, _ur_batch,
         "closed-form IK (UR family)"),
    # CPU s on an empty cache, load 8, in this order: 36.5, 8.4, 4.5 s (batches 4.8, 4.0, 3.1): the first of them
    # compiles the post-processing the three share (about 25 s), counted in each one's estimate here
    *(step for kind, label, cold in (("spherical", "spherical-wrist families", 35.0), ("parallel3", "three parallel axes", 30.0),
                                     ("parallel123", "axes 1-3 parallel", 28.0))
      for step in (Step(f"closed-form IK ({label})", (f"kr16kin.ik.closed_form.{kind}_kernel:raw",
                                                      f"kr16kin.ik.closed_form.{kind}_kernel:single"), cold,
                        globals()[f"_{kind}"]),
                   Step(f"closed-form IK batches ({label})", (f"kr16kin.ik.closed_form.{kind}_kernel:batch",), 5.0,
                        globals()[f"_{kind}_batch"], f"closed-form IK ({label})"))),
    Step("general 6R IK", ("kr16kin.ik.general.kernels:single", "kr16kin.ik.general.kernels:solutions",
                           "kr16kin.ik.general.kernels:refine"), 38.0, _general),
    Step("Bees Algorithm", ("kr16kin.optim.bees:_swarm", "kr16kin.optim.bees:_update",
                            "kr16kin.ik.chain_kernels:labels"), 5.0, _bees),
    Step("collision prefilter", ("kr16kin.cell.broadphase_kernel:classify", "kr16kin.cell.broadphase_kernel:pair_codes"),
         7.0, _collisions),
    Step("motion planner", ("kr16kin.plan.certify_kernel:march",), 5.5, _planner),
    Step("capability map", ("kr16kin.reach.kernels:reduce_chunk", "kr16kin.reach.kernels:det_jacobian"), 3.0,
         _reach),
)

#: The closed-form family's kind (a reversed one's without ``_reversed``: the same kernels) -> its steps' label.
_FAMILY_STEP = {"opw": "OPW family", "ur": "UR family", "spherical": "spherical-wrist families",
                "parallel3": "three parallel axes", "parallel123": "axes 1-3 parallel"}

#: The steps a command needs only after its IK (the demo compiles them in a helper process meanwhile).
LATER = frozenset({"Bees Algorithm", "collision prefilter", "motion planner"})

#: Printed once on stderr before kernels are compiled (``{s}``: the expected seconds).
NOTICE = jit.NOTICE


def cold_steps(steps: Iterable[Step] | None = None) -> list[Step]:
    """The steps (default :data:`STEPS`) whose kernels are neither compiled in this process nor in the disk cache."""
    return jit.cold_steps(STEPS if steps is None else steps)


def _select(names: Sequence[str] | None) -> list[Step]:
    if names is None:
        return list(STEPS)
    by_name = {s.name: s for s in STEPS}
    return [by_name[n] for n in names]


def warm_up(names: Sequence[str] | None = None, *,
            notify: Callable[[str], None] | None = None, workers: int = 1,
            later: Iterable[str] = ()) -> dict[str, float]:
    """Run the steps ``names`` (default every one) not yet run in this process (:func:`kr16kin.jit.warm_up`);
    ``{name: seconds}``. ``notify`` (default: a line on stderr) gets :data:`NOTICE` once if any is cold;
    ``workers`` > 1 compiles the cold ones in that many processes at once; ``later`` (e.g. :data:`LATER`):
    steps left compiling in a helper in the background (:func:`ready` waits for one).
    """
    return jit.warm_up(_select(names), notify=notify, workers=workers, later=frozenset(later))


def ready(name: str) -> float:
    """Wait for the step ``name`` if a warm-up left it compiling in the background, then load it;
    the seconds that took (0.0 when it was not left so)."""
    if not jit.pending(name):
        return 0.0
    t = time.perf_counter()
    warm_up([name])
    return time.perf_counter() - t


def steps_for(robot=None, solvers: Iterable[str | None] = (None,), scene=None, plan: bool = False,
              batch: bool = False) -> list[str]:
    """The steps a command on ``robot`` with ``solvers`` (and a collision ``scene``) needs: FK, the arm's
    closed form (its batched kernel too with ``batch``: a command of single poses compiles none) or the general
    solver, the BA, the collision prefilter, the planner's edge march (``plan``, with a scene). ``None`` in
    ``solvers`` is the robot's default (:meth:`kr16kin.robot.Robot.default_solver`)."""
    names = ["forward kinematics"]
    solvers = set(solvers)
    if None in solvers:
        solvers.discard(None)
        solvers.add(robot.default_solver() if robot is not None else "analytic")
    if solvers & {"analytic", "bees", "general"}:  # the BA's labels and polish use the closed form too
        kind = "opw"
        if robot is not None:
            try:
                kind = detect(robot).kind
            except KinematicsError:
                kind = None
        if kind is not None and solvers & {"analytic", "bees"}:
            step = _FAMILY_STEP[kind.removesuffix("_reversed")]
            names.append(f"closed-form IK ({step})")
            if batch:
                names.append(f"closed-form IK batches ({step})")
        if "general" in solvers or (kind is None and "bees" in solvers):
            names.append("general 6R IK")
    if "bees" in solvers:
        names.append("Bees Algorithm")
    if scene is not None:
        names.append("collision prefilter")
        if plan:
            names.append("motion planner")
    return names
