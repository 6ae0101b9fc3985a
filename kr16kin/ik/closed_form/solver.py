"""The closed-form IK solver (``solver="analytic"``): every branch, every in-limit winding.

:class:`AnalyticSolver` works for any arm whose family :func:`kr16kin.ik.closed_form.detect.detect`
recognises (OPW: Brandstötter et al. 2014, the family of the KR 16-2 and of the paper's
Section 4; UR-type arms if ``kr16kin.ik.closed_form.ur`` is installed). Steps of :meth:`~AnalyticSolver.solve`:

1. TCP target -> tip-link pose (``T @ inv(robot.tool)``);
2. the 8 raw geometric branches of the family (NaN where one does not exist);
3. with ``limits=True`` (default) every in-limit representative ``q + 2 pi k`` of every
   branch: a joint whose range exceeds 2 pi (A1 at +-185 deg, A4 and A6 at +-350 deg on the
   KR 16-2) can give two; branches with no in-limit representative are dropped;
4. coincident branches (stretched or folded elbow, A5 = 0) are returned once;
5. the :class:`~kr16kin.ik.result.IKResult`: residuals measured by the robot's own forward
   kinematics (the chain of Pinocchio joint placements and axes, not the family's
   parameters), limit flags, and branch labels by the rule of
   :func:`kr16kin.ik.result.label_branches` (the same for every solver).

Steps 1-5 run in one compiled call (numba): :func:`kernels.opw_single <kr16kin.ik.closed_form.kernels.opw_single>`,
or for a family with its own inverse (UR) :func:`kernels.ur_single <kr16kin.ik.closed_form.kernels.ur_single>`; both end in the same
:func:`~kr16kin.ik.closed_form.kernels.post_single` (steps 3-5). Python builds the result object only.

Singularities: at A5 = 0 only A4 + A6 is determined, A4 keeps the seed's value (0 without a
seed); with the wrist centre on the A1 axis A1 is free, the seed's A1 (or 0) is used; both are
flagged ``singular``. An unreachable pose gives an empty result whose message says how far
out it is; a pose whose solutions all violate the limits says so.

:meth:`~AnalyticSolver.solve_batch` does steps 1-3 for ``(N, 4, 4)`` targets in one compiled
loop, keeping the fixed 8 slots (one in-limit representative per slot).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from operator import itemgetter
from struct import unpack as _unpack
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from numpy.typing import NDArray

from ...errors import InputError
from ...parallel import run_rows
from ..registry import RAW_BRANCHES
from ..result import BRANCH_TABLE, ORIENTATION_TOL, POSITION_TOL, IKResult, _geometry
from .detect import Family, detect

if TYPE_CHECKING:
    from ...robot import Robot

__all__ = ["AnalyticSolver", "BatchIKResult", "LIMIT_TOL", "DUPLICATE_TOL"]

#: A solution up to this far [rad] outside a limit counts as at the limit (and is clipped onto it).
LIMIT_TOL = 1e-10
#: Solutions closer than this [rad, max over joints] are the same solution.
DUPLICATE_TOL = 1e-7
_TWO_PI = 2 * np.pi


#: (branches, slots) by the bytes of the kernel's slots and label codes (the same few sequences recur).
_LABELS: dict[bytes, tuple[tuple, tuple]] = {}


@dataclass(frozen=True)
class BatchIKResult:
    """Closed-form IK of ``N`` targets, all 8 geometric branches in a fixed order.

    Attributes:
        solutions: ``(N, 8, 6)`` [rad]; NaN where a branch does not exist; each branch moved to
            an in-limit representative (``q + 2 pi k``) where one exists (with ``limits=True``).
        valid: ``(N, 8)`` the branch exists.
        within_limits: ``(N, 8)`` the branch (as stored) lies inside the joint limits.
        singular: ``(N, 8)`` within 1e-6 of a wrist, shoulder or elbow singularity.
    """

    solutions: NDArray[np.float64]
    valid: NDArray[np.bool_]
    within_limits: NDArray[np.bool_]
    singular: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.solutions)

    @property
    def counts(self) -> NDArray[np.int_]:
        """``(N,)`` number of in-limit branches per target."""
        return self.within_limits.sum(1)


class AnalyticSolver:
    """Closed-form IK for the arms :func:`kr16kin.ik.closed_form.detect.detect` accepts.

    Raises:
        KinematicsError: (at construction) the arm fits no closed-form family.
    """

    name: ClassVar[str] = "analytic"
    capabilities: ClassVar[frozenset[str]] = frozenset({RAW_BRANCHES})  # solve(T, limits=False)

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.family: Family = detect(robot)
        self._lower, self._upper = robot.lower, robot.upper
        self._tool_inv = np.linalg.inv(robot.tool)
        self._tool_identity = bool(np.array_equal(robot.tool, np.eye(4)))
        self._opw = self.family.kind == "opw"
        self._free_wrist = 3 if self._opw else 5
        self._jit = self._kernel_args()
        self._single, self._cf, self._ci = self._jit["single"], self._jit["cf"], self._jit["ci"]

    def _kernel_args(self) -> dict:
        """Constant arrays of the compiled kernels (:mod:`kr16kin.ik.closed_form.kernels`)."""
        from . import kernels

        fam, robot, g = self.family, self.robot, _geometry(self.robot)
        opw_family = fam.kind == "opw"
        prm = kernels.pack_params(fam.params) if opw_family else np.zeros(19)
        order = np.ascontiguousarray(fam.order, dtype=np.int64)  # slot i holds raw branch order[i]
        pre = np.linalg.inv(fam.T_base_family) if opw_family else np.eye(4)
        post = self._tool_inv @ np.linalg.inv(fam.T_family_tip) if opw_family else self._tool_inv
        lo, hi = np.ascontiguousarray(self._lower), np.ascontiguousarray(self._upper)
        maxrep = (1 + np.floor((hi - lo + 2 * LIMIT_TOL) / _TWO_PI)).astype(np.int64)
        cf, ci = kernels.pack_constants(prm, order, pre, post, lo, hi, maxrep, robot.joint_table.rodrigues,
                                        robot.T_base_world, robot.T_last_joint_tip @ robot.tool, g.forward, g.phi)
        if opw_family:
            single, batch = kernels.opw_single, kernels.opw_batch
        else:  # the family's own compiled inverse, then the same windings/residuals/labels
            from . import ur

            cf = np.concatenate([cf, ur.pack_single(fam.params, self._tool_inv)])
            single, batch = kernels.ur_single, kernels.post_batch
        # Load (or, the first time on a machine, compile) the kernels now, not inside the first solve.
        T0 = np.ascontiguousarray(robot.fk(np.zeros(robot.dof)))
        single(cf, ci, T0, 0.0, 0.0, True)
        if opw_family:
            batch(prm, order, pre, post, T0[None], lo, hi, True, np.empty((1, 8, 6)),
                  *(np.empty((1, 8), bool) for _ in range(3)))
        else:
            batch(np.zeros((1, 8, 6)), lo, hi, True, np.empty((1, 8), bool), np.empty((1, 8), bool))
        return {"prm": prm, "order": order, "pre": pre, "post": post, "lo": lo, "hi": hi, "cf": cf, "ci": ci,
                "single": single, "batch": batch}

    # ------------------------------------------------------------------ single pose

    def solve(self, target: NDArray[np.float64], *, q_seed: NDArray[np.float64] | None = None,
              limits: bool = True) -> IKResult:
        """Every solution of one validated 4x4 TCP target.

        Args:
            target: the TCP pose in the base frame (validated by ``robot.ik``).
            q_seed: optional; supplies the joints that are free at a singularity (A1 with the
                wrist centre on the A1 axis; A4 at A5 = 0 on OPW arms, A6 on UR arms).
            limits: True: only in-limit solutions, every winding; False: the raw 8 branches.
        """
        t0 = time.perf_counter()
        if limits is not True and limits is not False and not isinstance(limits, np.bool_):
            raise InputError(f"limits must be True or False, got {limits!r}")
        if q_seed is None:
            f, b = self._single(self._cf, self._ci, target, 0.0, 0.0, limits)
        else:  # the free joints at singularities: A1, and A4 (OPW) or A6 (UR)
            f, b = self._single(self._cf, self._ci, target, float(q_seed[0]), float(q_seed[self._free_wrist]), limits)
        K = len(b) >> 1
        n_geo, success = f[:2].tolist()
        pos, ori = f[2 + 6 * K:2 + 7 * K], f[2 + 7 * K:2 + 8 * K]
        message = ""
        if n_geo == 0:
            T = target if self._tool_identity else target @ self._tool_inv
            message = self.family.reach_message(T)
        elif K == 0:
            message = (f"all {n_geo:.0f} geometric solutions lie outside the joint limits "
                       "(limits=False gives the raw branches)")
        elif not success:
            message = (f"best residual {pos.min():.3g} m / {ori.min():.3g} rad exceeds tolerance "
                       f"{POSITION_TOL:g} m / {ORIENTATION_TOL:g} rad")
        key = f[2 + 8 * K:].tobytes()
        labels = _LABELS.get(key)
        if labels is None:
            if len(_LABELS) > 4096:
                _LABELS.clear()
            codes = _unpack(f"{2 * K}q", key)  # slots, then 64 * status + turn (int64)
            branches = itemgetter(*codes[K:])(BRANCH_TABLE) if K > 1 else tuple(BRANCH_TABLE[c] for c in codes[K:])
            labels = _LABELS[key] = (branches, codes[:K])
        return IKResult._unchecked(f[2:2 + 6 * K].reshape(K, 6), labels[0], pos, ori, b[:K], b[K:], success == 1.0,
                                   message, self.name, time.perf_counter() - t0, target,
                                   {"geometric_branches": int(n_geo), "branch_slots": labels[1],
                                    "family": self.family.kind})

    # ------------------------------------------------------------------ batch

    def solve_batch(self, targets: NDArray[np.float64], *, limits: bool = True) -> BatchIKResult:
        """All 8 branches of ``(N, 4, 4)`` validated TCP targets, vectorised over poses and branches.

        Args:
            targets: TCP poses in the base frame (validated by ``robot.ik_batch``).
            limits: True: each branch moved to an in-limit representative where one exists;
                False: the raw branches wrapped to (-pi, pi].
        """
        if limits is not True and limits is not False and not isinstance(limits, np.bool_):
            raise InputError(f"limits must be True or False, got {limits!r}")
        k = self._jit
        N = len(targets)
        valid, inl = np.empty((N, 8), bool), np.empty((N, 8), bool)
        if self._opw:
            Q, sing = np.empty((N, 8, 6)), np.empty((N, 8), bool)
            run_rows(k["batch"], N, (k["prm"], k["order"], k["pre"], k["post"], np.ascontiguousarray(targets), k["lo"],
                                     k["hi"], limits, Q, valid, inl, sing), (4, 8, 9, 10, 11))
            return BatchIKResult(Q, valid, inl, sing)
        T = targets if self._tool_identity else targets @ self._tool_inv
        Q, sing = self.family.inverse(T)
        Q = np.ascontiguousarray(Q, dtype=float)
        run_rows(k["batch"], N, (Q, k["lo"], k["hi"], limits, valid, inl), (0, 4, 5))
        return BatchIKResult(Q, valid, inl, np.zeros((N, 8), bool) if sing is None else np.asarray(sing, bool))

