"""Every solution of any 6R arm (``solver="general"``): Raghavan-Roth elimination, then Newton on the exact model.

The closed forms (:mod:`kr16kin.ik.closed_form.solver`) cover the OPW and UR families; arms with offset
wrists (UFactory xArm 6, Kinova Jaco 2, ABB GoFa, Yaskawa HC10, ...) fit neither. A general 6R
has at most 16 solutions (Lee and Liang 1988; Raghavan and Roth 1993). This solver returns all
of them, for any 6R chain :class:`kr16kin.Robot` loads.

Why this method. The candidates are the literature's routes to *every* root:

* the Raghavan-Roth elimination to a 12x12 quadratic matrix polynomial in the half-angle
  tangent of one joint, solved as a 24x24 eigenvalue problem (Manocha and Canny 1994): fixed
  work (one small eigenproblem and a few linear solves per pose), every root at once, exact
  for any geometry; its failure modes (a singular leading matrix, roots at ``q = pi``,
  rank-deficient eliminations on special geometries) are known and have remedies;
* IK-Geo (Elias and Wen 2022/2025) solves arms with intersecting or parallel axes by
  subproblems, and the fully general 6R only by a 2D search over two joints for zeros of an
  error function: no guarantee of finding every zero, and cost that grows with the grid;
* homotopy continuation (Wampler and Morgan 1991) tracks 16 (or 32/64) paths: complete, but
  two orders of magnitude slower per pose.

So: the elimination, built numerically from the robot's own joint table
(:mod:`kr16kin.ik.general.elimination`, which states the construction), with every candidate refined
by Newton steps on the exact model (:mod:`kr16kin.ik.general.kernels`, :func:`kr16kin.ik.refine.newton`).

Steps of :meth:`GeneralSolver.solve`:

0. a target beyond the arm's certified reach (:mod:`kr16kin.ik.shell`) is an empty result at once;
   on an arm with a continuum of solutions at every pose (Jacobian rank 5 everywhere, found at
   construction: :mod:`kr16kin.ik.continuum`) the documented sample replaces steps 1-5
   (:mod:`kr16kin.ik.general.sampled`);
1. candidates from the elimination of the formulation chosen for this arm (below), and from
   the next one when the first reports a degenerate pose (near-singular leading matrix after
   reparametrisation, or a rank-deficient elimination where the arm had none);
2. every candidate refined by Newton steps on the exact model to 1e-12 m and 1e-12 rad; those
   that do not converge to ``POSITION_TOL``/``ORIENTATION_TOL`` (1e-9) are dropped (spurious
   roots of the elimination);
3. solutions closer than ``DUPLICATE_TOL`` (1e-7 rad, joint angles mod 2 pi) merged;
4. limits and windings as the closed-form solver does (:mod:`kr16kin.ik.closed_form.solver`): with
   ``limits=True`` every in-limit ``q + 2 pi k`` (within ``LIMIT_TOL`` of a limit counts as at
   it, and is clipped onto it), with ``limits=False`` one representative in (-pi, pi];
5. labels: the closed-form families' rule (:func:`kr16kin.ik.result.label_branches`) on arms
   that have a family (shoulder/elbow/wrist exist there); otherwise a :class:`GeneralBranch`:
   an index (the raw solutions sorted by their angles in (-pi, pi], windings share it) and the
   KUKA-style Turn bits (bit i-1 set when joint i is negative).

Choosing the formulation. The elimination can be set up in 12 ways (which joint carries the
eigenvalue, which two are eliminated, loop direction). On a general arm all work; on special
geometry (parallel or intersecting axes: OPW and UR arms) some eliminations degenerate (the
eliminated 14x8 matrix loses rank, or equal roots of the eigen joint mix eigenvectors). At
construction the solver runs the first ``QUICK_FORMULATIONS`` (3) on ``SELF_TEST_POSES`` poses
generated from random configurations; when each of them finds every solution of the three together
and the generating configuration of every pose (any arm without special geometry), the order stays
and one formulation runs per pose. Otherwise (and on arms with a closed-form family) it runs all 12,
scores each by the solutions it misses against the union of all formulations and by whether it
recovers the generating configuration, and keeps them in that order. On each
pose the next formulation runs too when two candidates of one converged to the same solution
(distinct roots should give distinct solutions) and a root group they came from has fewer distinct
solutions than roots (:func:`.kernels.solutions`: a complete group holds no other solution), and on arms with a closed-form family (where
``robot.ik`` uses the closed form; this solver is then a cross-check) the best three always run
and are merged: a single one missed 2 of 128 solutions on 20 KR 16-2 poses.

Degenerate cases handled: a singular leading matrix (a root at ``q_e = pi``, or a near-singular
pencil) by a random offset of the eigen joint's angle (several tried per pose) and by the
generalised eigensolver (QZ) when none is well conditioned; roots at ``pi`` of the power-product
joints by fixed random offsets; clustered eigenvalues by separating the eigenspace with the
monomials' shift structure; extra equations (rank-deficient elimination) by a random
combination that keeps every root.
"""

from __future__ import annotations

import math
import time
from functools import partial
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError, check_flag
from ...jit import entry_point
from ...tolerances import TOL
from ..closed_form.detect import KIND_CACHE, detect, kind_key
from ..result import BatchIKResult, Branch, Deferred, IKResult, batch_arrays, label_branches, make_result, with_found, wrap_angle
from ..continuum import continuum_for
from ..shell import Shell, shell
from .branches import GeneralBranch, windings
from .coupled import CoupledChain, CoupledFormulation
from .coupled import solutions as coupled_solutions
from .elimination import FORMULATIONS, Formulation, Loop, candidates
from .sampled import solve_continuum, solve_continuum_batch
from .selftest import SELF_TEST_POSES, coupled_self_test, rank_formulations

if TYPE_CHECKING:
    from ...chain.model import Arm as Robot

__all__ = ["GeneralSolver", "GeneralBranch", "MAX_SOLUTIONS", "REFINE_TOL", "SELF_TEST_POSES", "CROSS_CHECKS"]

#: A 6R arm has at most 16 solutions (mod 2 pi); ``solve_batch`` keeps this many slots.
MAX_SOLUTIONS = 16
#: Slots of ``solve_batch`` on a chain with a mimic coupling: its quartic pencil has 48 eigenvalues
#: (a random coupled arm had 16 solutions at some poses, tools/results/bench_mimic.md).
MAX_COUPLED_SOLUTIONS = 48
#: Newton stops at or under this residual [m and rad].
REFINE_TOL = TOL.refine
#: Further formulations run on a pose where two candidates of one converged to the same solution.
CROSS_CHECKS = 2
#: Formulations always run (and merged) on arms that have a closed-form family (OPW, UR), whose
#: parallel and intersecting axes make single eliminations degenerate at some poses.
FAMILY_FORMULATIONS = 3
_SINGULAR_TOL = TOL.singular
POSITION_TOL, ORIENTATION_TOL, DUPLICATE_TOL, LIMIT_TOL = TOL.position, TOL.orientation, TOL.duplicate, TOL.limit
_TURN_BITS = 1 << np.arange(6)
#: Copies of :mod:`.kernels`' header constants (this module imports without numba), checked on each construction.
_SH, _DONE, _BEYOND = 8, 0, 1  # kernels.SINGLE_HEAD, kernels.DONE, kernels.BEYOND
_TWO_PI = 2.0 * np.pi
#: The self-test's ranking by robot kind (:func:`kr16kin.ik.closed_form.detect.kind_key`): formulations,
#: their statistics, how many to run.
_RANKED: dict[bytes, tuple[list, list, int]] = {}
#: Shared GeneralBranch labels by (index, turn).
_GENERAL_BRANCHES: dict[tuple[int, int], GeneralBranch] = {}
#: The labels of a packed solve (:func:`.kernels.single`) by the bytes of its ``src`` and ``turn`` (int64).
_PACKED_LABELS: dict[bytes, tuple] = {}
#: :func:`.kernels.single`'s compiled entry by the layout of its array arguments (:func:`_layout`): numba's
#: types of them, the same for every robot kind, so the entry is typed once per process, not per kind.
_SINGLE_ENTRIES: dict[tuple, object] = {}
_clock = time.perf_counter
_ndarray, _F64, _BOOL, _SHAPE, _STRIDES = np.ndarray, np.dtype(np.float64), np.dtype(np.bool_), (4, 4), (32, 8)


def _layout(arrays: tuple) -> tuple:
    """What numba's type of each array of ``arrays`` depends on: dtype, dimensions, layout, flags."""
    return tuple((a.dtype.str, a.ndim, a.flags.c_contiguous, a.flags.f_contiguous, a.flags.writeable,
                  a.flags.aligned) for a in arrays)


def _loop(robot: Robot) -> Loop:
    t = robot.joint_table
    return Loop(tuple(t.placements[i].copy() for i in range(6)),
                tuple(robot.joint_axes[i].copy() for i in range(6)), robot.T_last_joint_tip @ robot.tool,
                robot.T_world_base.copy())


class GeneralSolver:
    """Every solution of any 6R chain (see the module docstring).

    A chain with one mimic coupling (multiplier +-1, the follower right after its leader: the ABB
    IRB 5400's wrist) is solved by the coupled elimination of :mod:`kr16kin.ik.general.coupled`.

    Raises:
        KinematicsError: (at construction) the chain is not 6R, or has mimic joints other than
            one such coupling.
    """

    name: ClassVar[str] = "general"

    def __init__(self, robot: Robot) -> None:
        if robot.dof != 6:
            raise KinematicsError(f"{robot.name}: the general 6R solver needs 6 joints, the chain has {robot.dof}")
        from . import kernels as gk

        if (_SH, _DONE, _BEYOND) != (gk.SINGLE_HEAD, gk.DONE, gk.BEYOND):  # this module's copies (no numba at import)
            raise RuntimeError(f"general solver: header constants {(_SH, _DONE, _BEYOND)} differ from the kernel's "
                               f"{(gk.SINGLE_HEAD, gk.DONE, gk.BEYOND)}")
        self.robot = robot
        self._gk = gk
        self._coupled: list[CoupledFormulation] | None = None
        self._entry = None  # :func:`.kernels.single`'s compiled entry where it applies (below)
        if robot.mimic_joints:  # one coupled joint: its own elimination (kr16kin.ik.general.coupled)
            chain = CoupledChain(robot)
            self._coupled = [CoupledFormulation(chain, d) for d in (1, -1)]
            self.formulations, self._n_forms, self._family = list(self._coupled), 2, False
            self._lower, self._upper = robot.lower, robot.upper
            self._lo_flag, self._hi_flag = self._lower - TOL.limit_flag, self._upper + TOL.limit_flag
            # no reach bound (ik.shell sums the independent joints' placements only) and no continuum
            # detection (the Jacobian of 6 columns over 7 joints): both are for uncoupled chains
            self.shell = Shell(np.zeros(3), math.inf, np.zeros(3), math.inf)
            self.continuum, self._aux, self.continuum_note = None, None, ""
            self.self_test = coupled_self_test(self._solutions, robot, self.formulations)
            return
        self._loop = _loop(robot)
        self._c = gk.general_constants(robot)
        self._lower, self._upper = robot.lower, robot.upper
        self._lo_flag, self._hi_flag = self._lower - TOL.limit_flag, self._upper + TOL.limit_flag  # within_limits
        #: The certified reach bound checked before any work (:mod:`kr16kin.ik.shell`).
        self.shell = shell(robot)
        #: Not None on an arm with a continuum of solutions at every pose (:mod:`kr16kin.ik.continuum`).
        #: Why a rank-5 arm has no continuum sample (the eliminations then run as on any arm), else "".
        self.continuum_note = ""
        try:
            self.continuum, self._aux = continuum_for(robot)
        except KinematicsError as exc:
            self.continuum, self._aux, self.continuum_note = None, None, str(exc)
        if self.continuum is not None:  # the eliminations degenerate everywhere: the sample replaces them
            self._family, self.formulations, self.self_test, self._n_forms = False, [], [], 0
            return
        self._family = self._has_family(robot)
        key = kind_key(robot)
        hit = _RANKED.get(key)
        if hit is None:  # the self-test once per robot kind (its formulations are the kind's too)
            if len(_RANKED) >= KIND_CACHE:
                _RANKED.clear()
            forms = [Formulation(self._loop, d, e) for d, e in FORMULATIONS]
            hit = _RANKED[key] = rank_formulations(self._solutions, robot, forms, self._family)
        self.formulations, self.self_test, self._n_forms = hit
        if self._family:  # special geometry throughout (OPW, UR): the union of the best three
            self._n_forms = max(self._n_forms, FAMILY_FORMULATIONS)
        # the single-pose solve of one formulation in one compiled call, its entry without numba's dispatch
        F = self.formulations[0]
        self._args, self._first_form = F.compiled_args(), (F.direction, F.e)
        self._bounds = gk.single_bounds(self.shell, self._lower, self._upper, self._lo_flag, self._hi_flag)
        key = _layout((self._c, *self._args, self._bounds))
        self._entry = _SINGLE_ENTRIES.get(key)
        if self._entry is None:  # typed (and loaded, or compiled) once per process, not inside the first solve
            T0 = np.ascontiguousarray(robot.fk(np.zeros(6)), dtype=np.float64)
            self._entry = _SINGLE_ENTRIES[key] = entry_point(gk.single, (self._c, self._args, self._bounds, T0, True))

    @staticmethod
    def _has_family(robot: Robot) -> bool:
        try:
            detect(robot)
        except KinematicsError:
            return False
        return True

    # ------------------------------------------------------------------ core

    def _refine(self, T: NDArray, Q: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        n = len(Q)
        out, res, smin = np.empty((n, 6)), np.empty((n, 2)), np.empty(n)
        if n:
            self._gk.refine(self._c, np.ascontiguousarray(T), np.ascontiguousarray(Q, dtype=float), out, res, smin)
        return out, res, smin

    def _formulation(self, F: Formulation, T: NDArray, info: dict) -> tuple[NDArray, NDArray, NDArray, int, bool]:
        """The distinct converged solutions of one formulation, sorted (:meth:`_solutions`), how many
        converged before duplicates were merged, and whether those duplicates are explained (none, or
        every root group they came from complete: :func:`.kernels.solutions`)."""
        gk = self._gk
        n = gk.MAX_CANDIDATES  # scratch and outputs per call (a solver may be shared by threads)
        Q, res, smin = np.empty((n, 6)), np.empty((n, 2)), np.empty(n)
        n_c, status, n_conv, k, explained = gk.solutions(self._c, F.compiled_args(), T, Q, res, smin)
        info["formulations"].append((F.direction, F.e))
        if status == gk.OK:
            info["candidates"] += n_c
            return Q[:k], res[:k], smin[:k], n_conv, explained
        info.setdefault("fallback", []).append(int(status))  # degenerate elimination: eigenvectors, QZ
        try:
            with np.errstate(all="ignore"):  # degenerate eliminations: non-finite candidates are refused below
                C = candidates(F, T)[0]
        except np.linalg.LinAlgError:
            C = np.zeros((0, 6))
        info["candidates"] += len(C)
        Q, res, smin = self._refine(T, C)
        ok = (res[:, 0] <= POSITION_TOL) & (res[:, 1] <= ORIENTATION_TOL)
        Q, res, smin = wrap_angle(Q[ok]), res[ok], smin[ok]
        Q, res, smin = self._merge(Q, res, smin)
        return Q, res, smin, int(ok.sum()), len(Q) == int(ok.sum())

    def _distinct(self, Q: NDArray, res: NDArray) -> NDArray:
        """Indices of the distinct rows of ``Q`` (DUPLICATE_TOL, mod 2 pi), the most accurate of each group."""
        order = np.argsort(res.sum(1), kind="stable")
        keep = np.empty(len(Q), np.int64)
        return keep[: self._gk.distinct(np.ascontiguousarray(Q), order, DUPLICATE_TOL, keep)]

    def _merge(self, Q: NDArray, res: NDArray, smin: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Distinct rows (DUPLICATE_TOL, mod 2 pi), the most accurate of each group kept, sorted by angles."""
        if len(Q) > 1:
            k = self._distinct(Q, res)
            Q, res, smin = Q[k], res[k], smin[k]
            order = np.lexsort(Q.T[::-1])
            Q, res, smin = Q[order], res[order], smin[order]
        return Q, res, smin

    def _solutions(self, T: NDArray, forms: list[Formulation], adaptive: bool = True, first: tuple | None = None,
                   ) -> tuple[NDArray, NDArray, NDArray, dict]:
        """Distinct converged solutions (K, 6) in (-pi, pi] sorted by their angles, their residuals
        (K, 2) [m, rad], the Jacobian's smallest singular value (K,), and facts for ``info``.

        Runs every formulation of ``forms``; with ``adaptive`` and a single one, the next ones of
        :attr:`formulations` run too (up to ``CROSS_CHECKS`` more) while two candidates of the last
        converged to the same solution and a root group they came from has fewer distinct solutions
        than roots (:func:`.kernels.solutions`): distinct roots should give distinct solutions, so a
        formulation that degenerates at this pose shows itself that way. ``first``: the first
        formulation's ``(Q, res, smin, n_converged, explained, n_candidates)`` when already computed.
        """
        if self._coupled is not None:
            return coupled_solutions(self.robot, forms, np.ascontiguousarray(T))  # type: ignore[arg-type]
        info: dict = {"candidates": 0, "formulations": []}
        T = np.ascontiguousarray(T)
        Qs, Rs, Ss = [], [], []
        use_adaptive = adaptive and len(forms) == 1
        chain = self.formulations[: 1 + CROSS_CHECKS] if use_adaptive else forms
        for i, F in enumerate(chain):
            if i == 0 and first is not None:
                Q, res, smin, n_conv, explained, n_c = first
                info["formulations"].append((F.direction, F.e))
                info["candidates"] += n_c
            else:
                Q, res, smin, n_conv, explained = self._formulation(F, T, info)
            Qs.append(Q)
            Rs.append(res)
            Ss.append(smin)
            if use_adaptive and (n_conv < 2 or explained):
                break
        if len(Qs) == 1:  # already distinct and sorted
            return Qs[0], Rs[0], Ss[0], info
        Q, res, smin = self._merge(np.concatenate(Qs), np.concatenate(Rs), np.concatenate(Ss))
        return Q, res, smin, info

    def _forms_for(self, n: int | None) -> list[Formulation]:
        return self.formulations[: (self._n_forms if n is None else max(1, int(n)))]

    # ------------------------------------------------------------------ windings and labels

    def _windings(self, Q: NDArray, limits: bool) -> tuple[NDArray, NDArray, bool]:
        """:func:`.branches.windings` of ``Q`` within this arm's limits."""
        return windings(Q, self._lower, self._upper, limits)

    def _labels(self, Q: NDArray, src: NDArray, turn: NDArray | None = None) -> tuple[Branch, ...]:
        """The branch labels of the rows ``Q`` (from the solutions ``src``; ``turn``: their Turn bits, else computed)."""
        if self._family:
            return tuple(label_branches(self.robot, Q))
        if turn is None:
            turn = (Q < 0) @ _TURN_BITS
        cache = _GENERAL_BRANCHES
        out = []
        for key in zip(src.tolist(), turn.tolist()):
            b = cache.get(key)
            if b is None:
                b = cache[key] = GeneralBranch(None, None, None, None, key[1], key[0])  # type: ignore[arg-type]
            out.append(b)
        return tuple(out)

    # ------------------------------------------------------------------ public

    def solve(self, target: NDArray[np.float64], *, q_seed: NDArray[np.float64] | None = None,
              limits: bool = True, formulations: int | None = None) -> IKResult:
        """Every solution of one validated 4x4 TCP target.

        Args:
            target: the TCP pose in the base frame (validated by ``robot.ik``).
            q_seed: accepted for the common interface (``robot.ik`` sorts by distance to it).
            limits: True: only in-limit solutions, every winding; False: one per solution in (-pi, pi].
            formulations: how many eliminations to run and merge (default: 1 when the
                self-test found one that misses nothing, else 3).
        """
        t0 = _clock()
        if limits is not True and limits is not False:
            limits = check_flag(limits, "limits")
        entry = self._entry
        if entry is not None and (self._n_forms if formulations is None else max(1, int(formulations))) == 1:
            if not (type(target) is _ndarray and target.shape == _SHAPE and target.strides == _STRIDES
                    and target.dtype is _F64):  # the entry takes exactly these types
                target = np.ascontiguousarray(target, dtype=np.float64)
            f = entry(self._c, self._args, self._bounds, target, limits)
            code, n_c, status, n_conv, n_geo, kw, clipped, explained = f[:_SH].tolist()
            if code == _BEYOND:
                return self.rejected(target, t0)
            n_c, n_geo, kw = int(n_c), int(n_geo), int(kw)
            if code == _DONE:
                return self._packed_result(target, f, n_c, int(n_conv), n_geo, kw, bool(clipped), t0)
            o = _SH
            first = None if status != self._gk.OK else (
                f[o:o + 6 * n_geo].reshape(n_geo, 6), f[o + 6 * n_geo:o + 8 * n_geo].reshape(n_geo, 2),
                f[o + 8 * n_geo:o + 9 * n_geo], int(n_conv), bool(explained), n_c)
            Q, res, smin, info = self._solutions(target, self.formulations[:1], first=first)
        else:
            if self.shell.beyond(target)[0]:
                return self.rejected(target, t0)
            if self.continuum is not None:
                return solve_continuum(self, target, q_seed, limits, t0)
            Q, res, smin, info = self._solutions(target, self._forms_for(formulations))
        return self._result(target, Q, res, smin, info, limits, t0)

    def _packed_result(self, target: NDArray, f: NDArray, n_c: int, n_conv: int, n_geo: int, kw: int, clipped: bool,
                       t0: float) -> IKResult:
        """The result of a pose :func:`~.kernels.single` solved to the end (code DONE): views of ``f``."""
        o = _SH + 9 * n_geo
        Qw = f[o:o + 6 * kw].reshape(kw, 6)
        pos, ori = f[o + 6 * kw:o + 7 * kw], f[o + 7 * kw:o + 8 * kw]
        key = f[o + 8 * kw:o + 10 * kw].tobytes()  # src, then turn (int64)
        branches = None if self._family else _PACKED_LABELS.get(key)
        if branches is None:
            if len(_PACKED_LABELS) > 4096:
                _PACKED_LABELS.clear()
            fi = f[o + 8 * kw:o + 10 * kw].view(np.int64)
            branches = self._labels(Qw, fi[:kw], fi[kw:])
            if not self._family:
                _PACKED_LABELS[key] = branches
        b = f.view(_BOOL)
        ob = 8 * (o + 10 * kw)
        inside, sing = b[ob:ob + kw], b[ob + kw:ob + 2 * kw]
        info = {"candidates": n_c, "converged": n_conv, "formulations": [self._first_form], "geometric_solutions": n_geo,
                "family": None}
        if self.continuum_note:
            info["continuum_note"] = self.continuum_note
        message = ""
        if n_geo == 0:
            message = "no solution: the pose is out of reach (no real root of the elimination converged)"
        elif kw == 0:
            message = f"all {n_geo} solutions lie outside the joint limits (limits=False gives them)"
        if clipped:  # values moved onto a limit (by up to LIMIT_TOL): residuals measured again by FK
            return make_result(self.robot, target, Qw, solver=self.name, t_start=t0, message=message,
                               singular=sing, info=info, branches=list(branches))
        return IKResult._unchecked(Qw, branches, pos, ori, inside, sing, kw > 0, message, self.name, _clock() - t0,
                                   target, info)

    def _result(self, target: NDArray, Q: NDArray, res: NDArray, smin: NDArray, info: dict, limits: bool,
                t0: float) -> IKResult:
        """The result of the distinct solutions ``Q`` (residuals ``res``, smallest singular values ``smin``):
        windings, flags, labels."""
        gk = self._gk
        n_geo = len(Q)
        if n_geo:
            Qw, src, pos, ori = np.empty((n_geo, 6)), np.empty(n_geo, np.int64), np.empty(n_geo), np.empty(n_geo)
            inside, sing, turn = np.empty(n_geo, np.bool_), np.empty(n_geo, np.bool_), np.empty(n_geo, np.int64)
            k, clipped = gk.windings(Q, res, smin, self._lower, self._upper, limits, LIMIT_TOL, self._lo_flag,
                                     self._hi_flag, _SINGULAR_TOL, Qw, src, pos, ori, inside, sing, turn)
        else:
            k, clipped = 0, False
            Qw, src, pos, ori = np.zeros((0, 6)), np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
            inside, sing, turn = np.zeros(0, np.bool_), np.zeros(0, np.bool_), np.zeros(0, np.int64)
        if k < 0:  # a joint with several in-limit windings: every combination
            Qw, src, clipped = self._windings(Q, limits)
            pos, ori, sing = res[src, 0], res[src, 1], smin[src] < _SINGULAR_TOL
            inside = ((Qw >= self._lo_flag) & (Qw <= self._hi_flag)).all(1)
            turn = (Qw < 0) @ _TURN_BITS
        elif k < len(Qw):
            Qw, src, pos, ori, inside, sing, turn = Qw[:k], src[:k], pos[:k], ori[:k], inside[:k], sing[:k], turn[:k]
        message = ""
        if n_geo == 0:
            message = "no solution: the pose is out of reach (no real root of the elimination converged)"
        elif len(Qw) == 0:
            message = f"all {n_geo} solutions lie outside the joint limits (limits=False gives them)"
        info["geometric_solutions"], info["family"] = n_geo, None
        if self.continuum_note:
            info["continuum_note"] = self.continuum_note
        branches = self._labels(Qw, src, turn)
        if clipped:  # values moved onto a limit (by up to LIMIT_TOL): residuals measured again by FK
            return make_result(self.robot, target, Qw, solver=self.name, t_start=t0, message=message,
                               singular=sing, info=info, branches=list(branches))
        return IKResult._unchecked(Qw, branches, pos, ori, inside, sing, n_geo > 0 and len(Qw) > 0, message, self.name,
                                   _clock() - t0, target, info)

    def rejected(self, target: NDArray[np.float64], t0: float) -> IKResult:
        """The empty result of a target beyond :attr:`shell`, its message saying by how much."""
        e = np.zeros(0)
        return IKResult._unchecked(np.zeros((0, 6)), (), e, e, e.astype(bool), e.astype(bool), False,
                                   Deferred(partial(self.shell.message, target.copy())), self.name, _clock() - t0, target,
                                   {"geometric_solutions": 0, "family": None, "shell": True})

    def solve_batch(self, targets: NDArray[np.float64], *, limits: bool = True,
                    out: BatchIKResult | None = None) -> BatchIKResult:
        """Every solution of ``(N, 4, 4)`` validated targets, ``MAX_SOLUTIONS`` slots per pose
        (``MAX_COUPLED_SOLUTIONS`` on a chain with a mimic coupling; NaN: none).

        With ``limits`` each solution is moved to its lowest in-limit representative where one
        exists (as :meth:`kr16kin.ik.closed_form.solver.AnalyticSolver.solve_batch` does per branch).
        ``out``: a previous result on as many targets, overwritten and returned.

        Raises:
            InputError: ``out`` does not fit (:func:`kr16kin.ik.closed_form.solver.batch_arrays`).
        """
        limits = check_flag(limits, "limits")
        if self.continuum is not None:
            return solve_continuum_batch(self, targets, limits, out)
        N = len(targets)
        slots = MAX_SOLUTIONS if self._coupled is None else MAX_COUPLED_SOLUTIONS
        Q, valid, inl, sing, pos, ori = arrays = batch_arrays(out, N, slots, targets)
        found = np.zeros(N, np.int64)
        for a in (Q, pos, ori):
            a.fill(np.nan)
        for a in (valid, inl, sing):
            a.fill(False)
        forms = self._forms_for(None)
        lo, hi = self._lower, self._upper
        for n in range(N):
            if self.shell.beyond(targets[n])[0]:
                continue
            S, res, smin, _ = self._solutions(targets[n], forms)
            found[n] = len(S)
            K = min(len(S), slots)
            S = S[:K]
            if limits:
                rep = lo + np.mod(S - lo + LIMIT_TOL, _TWO_PI) - LIMIT_TOL
                ok = np.all(rep <= hi + LIMIT_TOL, axis=1)
                S = np.where(ok[:, None], np.clip(rep, lo, hi), S)
            else:
                ok = np.all((S >= lo - LIMIT_TOL) & (S <= hi + LIMIT_TOL), axis=1)
            Q[n, :K] = S
            valid[n, :K] = True
            inl[n, :K] = ok
            sing[n, :K] = smin[:K] < _SINGULAR_TOL
            pos[n, :K], ori[n, :K] = res[:K, 0], res[:K, 1]
        return with_found(arrays, out, found)
