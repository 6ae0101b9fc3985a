"""Every tolerance of the IK solvers, in one named place.

:data:`TOL` is the instance the solvers use; the compiled kernels receive its values in
their constants array (:meth:`Tolerances.fields`), never a copy typed into a kernel. Units:
[m] for distances, [rad] for angles, [-] for sines and cosines.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["Tolerances", "TOL", "POSITION_TOL", "ORIENTATION_TOL"]


@dataclass(frozen=True)
class Tolerances:
    """The tolerances of IK (defaults are what kr16kin uses).

    Attributes:
        position: [m] a solution reproduces its target when FK lands this close ...
        orientation: [rad] ... and turned by at most this angle.
        geometry: [rad, m] the family checks of an exact model (axes parallel, perpendicular,
            intersecting); URDFs that write pi/2 to 10 digits pass.
        geometry_loose: [rad, m] the family checks on a model that a snap must make exact
            (vendor files rounding pi/2 to 1.5708 and lengths to 4 decimals).
        family_fk: [m, -] the derived family model reproduces the model's FK (max entry of
            the 4x4 difference over a sample): at most this, the family is exact, its
            branches are used as they are; beyond it (a snapped model) every branch is
            refined by Newton steps on the exact model.
        snap_fk: [m, -] the most a snapped family model may differ from the model's FK.
        refine: [m, rad] Newton refinement stops when both residuals are under this.
        refine_iterations: Newton steps per branch at most (a branch not converged is dropped);
            the general solver too (it had 15: on 10 arms x 10 poses, the xArm 6, 8 random DH arms
            and the KR 16-2, 12 and 15 steps found the same 396 solutions and every generating
            configuration, 2026-12-24).
        exact: below this the free angle of a singularity is set from the caller's seed
            (wrist centre on A1 [m], sin A5 [-]), and an elbow cosine within it of +-1 [-] is
            the stretched or folded arm exactly.
        reach: [-] an elbow (or UR shoulder) cosine up to ``1 + reach`` is clipped onto 1
            (stretched arm), beyond it the pose is out of reach.
        reach_snapped: [-] the same on a snapped family model, which may miss a pose the exact
            model reaches by up to the snap distance (Newton refinement decides).
        snap_seed: [-] on a snapped family model, elbow and shoulder cosines are kept this far
            inside +-1, so that the two roots of a (near) double root are distinct starts for
            the refinement (from the double root itself, Newton steps cannot move off it).
        double_root: [-] below this sine of a double-root angle (the elbow at the stretched or
            folded arm, the UR shoulder) the two roots are one solution: rounding in a target
            splits a double root by up to ~sqrt(eps) ~ 1e-8 rad, farther apart (a pose made at
            A3 = phi + 1e-6) they are two.
        singular: [-] below this sine a branch is flagged ``singular``.
        limit: [rad] a solution this far outside a limit is at the limit (clipped onto it).
        limit_flag: [rad] ``within_limits`` is True up to this far outside.
        duplicate: [rad] solutions closer than this (max over joints) are one solution.
        label_tie: [rad, m] where a branch label is decided (A3 at the stretched-arm angle,
            A5 at 0, the wrist point on the A1 axis), values within this of the boundary are
            ties: ``up``, ``flip``, ``front`` (the double-root tolerance: closer, the two
            branches are one solution).
        ur_wrist_exact: [-] UR wrist sine under which A6 is free.
        ur_wrist_near: [-] UR wrist sine under which A6 may be nudged back into the elbow's reach.
        general_imag: [-] the general 6R elimination keeps a root whose angle's imaginary part is
            under this: near-double real roots of near-degenerate arms split into complex pairs of
            about sqrt(rounding) (1.5e-3 at 1e-6 off).
        general_rank: [-] singular values of an elimination matrix under this times the largest
            are zero (its rank).
        general_cluster: [rad] roots of the elimination closer than this share one null-space
            computation (two vectors, separated by the shift structure).
    """

    position: float = 1e-9
    orientation: float = 1e-9
    geometry: float = 1e-8
    geometry_loose: float = 1e-3
    family_fk: float = 1e-12
    snap_fk: float = 2e-2
    refine: float = 1e-12
    refine_iterations: int = 12
    exact: float = 1e-12
    reach: float = 1e-10
    reach_snapped: float = 1e-3
    snap_seed: float = 1e-6
    double_root: float = 1e-7
    singular: float = 1e-6
    limit: float = 1e-10
    limit_flag: float = 1e-12
    duplicate: float = 1e-7
    label_tie: float = 1e-7
    ur_wrist_exact: float = 1e-13
    ur_wrist_near: float = 1e-6
    general_imag: float = 0.02
    general_rank: float = 1e-9
    general_cluster: float = 2e-3

    def fields(self) -> dict[str, float]:
        """The values by name, prefixed ``tol_`` (the fields of a kernel's constants layout)."""
        return {f"tol_{k}": float(v) for k, v in asdict(self).items()}


#: The tolerances every solver uses.
TOL = Tolerances()
#: Residuals under which a solution counts as reproducing its target (closed-form level).
POSITION_TOL = TOL.position  # [m]
ORIENTATION_TOL = TOL.orientation  # [rad]
