"""The subproblem families (kr16kin.ik.closed_form.spherical, .parallel3): IK-Geo's published test cases
converted here from their own H and P, EAIK (IK-Geo in C++) as a peer on seeded random arms of
each mode, of the reversed chains and of three parallel axes, the detector on arms inside and outside the family, single against batched."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hp_arms import hp_robot, random_hp

from kr16kin import Robot
from kr16kin.errors import KinematicsError
from kr16kin.ik.closed_form.detect import detect

DATA = Path(__file__).parent / "data" / "ik_geo"
EXACT = 1e-9
#: random arm kind (tests/hp_arms.py) -> (family, mode) the detector must find.
KINDS = {"spherical": ("spherical", 0), "spherical_2_parallel": ("spherical", 1),
         "spherical_2_intersecting": ("spherical", 2), "reversed": ("spherical_reversed", 0),
         "reversed_2_parallel": ("spherical_reversed", 1), "reversed_2_intersecting": ("spherical_reversed", 2),
         "parallel3": ("parallel3", None), "parallel3_reversed": ("parallel3_reversed", None),
         "spherical_12_parallel": ("spherical", 3), "reversed_56_parallel": ("spherical_reversed", 3),
         "spherical_23_intersecting": ("spherical", 4), "reversed_45_intersecting": ("spherical_reversed", 4)}


def family_of(robot: Robot) -> tuple[str, int | None]:
    fam = detect(robot)
    return fam.kind, getattr(fam.params, "mode", None)


def wrapped(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``(len(A), len(B))`` largest joint difference mod 2 pi."""
    return np.abs(np.angle(np.exp(1j * (A[:, None, :] - B[None, :, :])))).max(-1)


def fk_error(robot: Robot, Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Largest entry of ``FK(q) - T`` by Pinocchio (through robot.fk_batch) for each row of ``Q``."""
    return np.abs(robot.fk_batch(Q) - T).max((1, 2)) if len(Q) else np.zeros(0)


@pytest.mark.parametrize("name, family", [("IK_spherical", ("spherical", 0)), ("IK_3_parallel", ("parallel3", None))])
def test_ik_geo_published_cases(name, family, tmp_path):
    # IK-Geo test_cases/<name>.csv: per row a random arm (H column-major 3x6, P 3x7), a pose
    # (R column-major, T) and the configuration it was made from.
    rows = np.genfromtxt(DATA / f"{name}.csv", delimiter=",", skip_header=1)
    assert rows.shape == (10, 57)
    for i, a in enumerate(rows):
        H, P = a[0:18].reshape(6, 3), a[18:39].reshape(7, 3)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = a[39:48].reshape(3, 3).T, a[48:51]
        q = a[51:57]
        robot = hp_robot(H, P, tmp_path, f"ikgeo{i}")
        assert np.abs(robot.fk(q) - T).max() < 1e-12  # the conversion is right
        assert family_of(robot) == family
        r = robot.ik(T, limits=False)
        assert r.success and wrapped(q[None], r.solutions).min() < 1e-9
        assert (fk_error(robot, r.solutions, T) < EXACT).all()


def _eaik_exact(H: np.ndarray, P: np.ndarray, robot: Robot, T: np.ndarray) -> np.ndarray:
    """EAIK's solutions of ``T`` that reproduce it to EXACT by Pinocchio (its LS flag is not used:
    on these arms it flags exact solutions too)."""
    from eaik.IK_HP import HPRobot

    sol = HPRobot(H, P).IK(T)
    Q = np.array(sol.Q, float).reshape(-1, 6)
    return Q[fk_error(robot, Q, T) < EXACT]


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_eaik_solution_found_and_vice_versa(kind, tmp_path):
    rng = np.random.default_rng(list(KINDS).index(kind) + 40)
    for k in range(3):
        H, P = random_hp(kind, rng)
        robot = hp_robot(H, P, tmp_path, f"{kind}{k}")
        assert family_of(robot) == KINDS[kind]
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, 6)
            T = robot.fk(q)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                r = robot.ik(T, limits=False)
            ref = _eaik_exact(H, P, robot, T)
            assert len(ref) >= 1 and r.success
            assert (fk_error(robot, r.solutions, T) < EXACT).all()
            assert wrapped(q[None], r.solutions).min() < 1e-8  # the generating configuration
            D = wrapped(ref, r.solutions)
            assert (D.min(1) < 1e-7).all(), "an EAIK solution is missing"
            if not kind.startswith("parallel3"):  # EAIK's subproblem 6 misses real roots at times
                assert (D.min(0) < 1e-7).all(), "a solution EAIK does not have"


@pytest.mark.parametrize("kind", ["spherical_23_intersecting", "reversed_45_intersecting"])
def test_axes_2_3_meeting_build_on_many_arms_and_match_eaik(kind, tmp_path):
    # axes 2, 3 (reversed: 4, 5) meeting: subproblem 5 degenerates there (the wrist centre's distance from
    # their point does not depend on q2, q3), and the load-time check 9 failed on most such arms (seeds
    # 1171, 1172, 1188, 1189 among them) before mode 4 (subproblems 3, 2). Every arm must now build its
    # closed form, and on each pose return the exact EAIK solutions and no other, all exact by Pinocchio FK
    from kr16kin.ik.registry import solver_for

    for s in [1171, 1172, 1188, 1189, *range(26)]:
        rng = np.random.default_rng(s)
        H, P = random_hp(kind, rng)
        robot = hp_robot(H, P, tmp_path, f"{kind}{s}")
        assert family_of(robot) == KINDS[kind]
        solver_for(robot, "analytic")  # raises KinematicsError where a load-time check fails
        assert robot.default_solver() == "analytic"
        for _ in range(3):
            q = rng.uniform(-np.pi, np.pi, 6)
            T = robot.fk(q)
            r = robot.ik(T, limits=False)
            ref = _eaik_exact(H, P, robot, T)
            assert len(ref) >= 1 and r.success
            assert (fk_error(robot, r.solutions, T) < EXACT).all()
            assert wrapped(q[None], r.solutions).min() < 1e-8
            D = wrapped(ref, r.solutions)
            assert (D.min(1) < 1e-7).all(), f"seed {s}: an EAIK solution is missing"
            assert (D.min(0) < 1e-7).all(), f"seed {s}: a solution EAIK does not have"


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_batch_equals_single(kind, tmp_path):
    rng = np.random.default_rng(7)
    H, P = random_hp(kind, rng)
    robot = hp_robot(H, P, tmp_path, kind)
    T = robot.fk_batch(rng.uniform(-np.pi, np.pi, (20, 6)))
    b = robot.ik_batch(T, limits=False)
    for n in range(len(T)):
        single = robot.ik(T[n], limits=False).solutions
        got = b.solutions[n][b.valid[n]]
        assert len(got) == len(single)
        assert (wrapped(got, single).min(1) < 1e-9).all()


@pytest.mark.parametrize("kind", ["spherical_2_parallel", "parallel3_reversed", "parallel123"])
def test_batch_split_over_threads_is_exact_and_equals_one_thread(kind, tmp_path, monkeypatch):
    # a subproblem family splits a batch of a few hundred poses over threads (64 poses a thread at least)
    # while splits pay: every valid slot reproduces its pose by Pinocchio, and the split batch is the
    # one-thread batch bit for bit; after a split that did not pay (a busy machine) the batch stays on one thread
    import threading

    from kr16kin import parallel

    rng = np.random.default_rng(5)
    robot = hp_robot(*random_hp(kind, rng), tmp_path, kind)
    T = robot.fk_batch(rng.uniform(-np.pi, np.pi, (300, 6)))
    names: set[str] = set()
    # on two threads each waits until the other has taken a range, however busy the machine: else the
    # helper can take every range before the calling thread starts (or the other way round)
    took = {"caller": threading.Event(), "helper": threading.Event()}
    def spy(run):  # run_rows (a call a range) or run_claims (a call a thread, the spherical family's)
        def split(kernel, *a, **k):
            caller = threading.current_thread()

            def call(*args):
                me = threading.current_thread()
                names.add(me.name)
                if wait:
                    mine, other = ("caller", "helper") if me is caller else ("helper", "caller")
                    took[mine].set()
                    assert took[other].wait(60)
                return kernel(*args)
            run(call, *a, **k)
        return split

    monkeypatch.setattr("kr16kin.ik.closed_form.solver.run_rows", spy(parallel.run_rows))
    monkeypatch.setattr("kr16kin.ik.closed_form.solver.run_claims", spy(parallel.run_claims))
    got = {}
    for n, backoff in ((1, 0), (2, 0), (3, 1)):
        monkeypatch.setattr(parallel, "_serial_left", backoff)
        names.clear()
        wait = n == 2
        parallel.set_num_threads(n)
        try:
            got[n] = robot.ik_batch(T, limits=False)
        finally:
            parallel.set_num_threads(None)
        assert len(names) == (2 if n == 2 else 1), (n, names)
    b = got[2]
    k, i = np.nonzero(b.valid)
    assert len(k) >= len(T) and (fk_error(robot, b.solutions[k, i], T[k]) < EXACT).all()
    for f in ("solutions", "valid", "singular", "position_residuals", "orientation_residuals"):
        for m in (1, 3):
            assert np.array_equal(getattr(b, f), getattr(got[m], f), equal_nan=b.solutions.dtype == getattr(b, f).dtype)


@pytest.mark.parametrize("kind", ["spherical", "reversed", "parallel3", "parallel3_reversed"])
def test_batch_residuals_are_those_of_the_returned_joints(kind, tmp_path):
    # the quartic families' batch reuses the refinement check's chain residuals: each valid slot's
    # residuals must be those of the joint values it returns (Pinocchio FK), also with limits
    # that move branches to other windings or clip them onto a limit
    rng = np.random.default_rng(11)
    H, P = random_hp(kind, rng)
    robot = hp_robot(H, P, tmp_path, kind, limit=2.5)
    T = robot.fk_batch(rng.uniform(-2.5, 2.5, (30, 6)))
    for limits in (False, True):
        b = robot.ik_batch(T, limits=limits)
        assert b.valid.sum() >= len(T)
        n, i = np.nonzero(b.valid)
        F = robot.fk_batch(b.solutions[n, i])
        pos = np.linalg.norm(F[:, :3, 3] - T[n, :3, 3], axis=1)
        R = np.einsum("kji,kjl->kil", F[:, :3, :3], T[n, :3, :3])
        ori = np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1) / 2, -1, 1))
        assert (pos < EXACT).all() and (np.abs(b.position_residuals[n, i] - pos) < 1e-12).all()
        assert (np.abs(b.orientation_residuals[n, i] - ori) < 1e-7).all()  # arccos near 0: 1e-8 for a 1e-16 trace
        inside = b.within_limits if limits else b.valid
        for k in range(len(T)):  # the single call returns every in-limit winding: at least the batch's slots
            assert len(robot.ik(T[k], limits=limits).solutions) >= inside[k].sum()


def test_detector_keeps_other_families_and_refuses_general_arms(kr16, tmp_path):
    assert detect(kr16).kind == "opw"  # an OPW arm is a spherical-wrist arm too: OPW comes first
    rng = np.random.default_rng(5)
    for k in range(3):
        H, P = random_hp("general", rng)
        robot = hp_robot(H, P, tmp_path, f"general{k}")
        with pytest.raises(KinematicsError, match="not a spherical-wrist arm: axes 4, 5, 6 do not meet"):
            detect(robot)
    H, P = random_hp("spherical", rng)
    H[1] = H[0]  # axes 1, 2 parallel, 2, 3 not: mode 3
    assert family_of(hp_robot(H, P, tmp_path, "parallel12")) == ("spherical", 3)
    P[1] = 0.3 * H[0]  # and on one line: q1, q2 not separately fixed
    with pytest.raises(KinematicsError, match="axes 1 and 2 are parallel and one line"):
        detect(hp_robot(H, P, tmp_path, "coincident12"))


def test_wrist_singularity_keeps_the_seed_and_is_flagged(tmp_path):
    rng = np.random.default_rng(9)
    H, P = random_hp("spherical_2_parallel", rng)
    t = 0.7
    c, s = np.cos(-t), np.sin(-t)
    h4, h5 = H[3], H[4]
    H[5] = h4 * c + np.cross(h5, h4) * s + h5 * (h5 @ h4) * (1 - c)  # axis 6 along axis 4 at q5 = t
    robot = hp_robot(H, P, tmp_path, "wrist_singular")
    q = np.array([0.3, -0.4, 0.9, 1.1, t, -0.6])
    T = robot.fk(q)
    r = robot.ik(T, limits=False, q_seed=q)
    assert wrapped(q[None], r.solutions).min() < 1e-9
    assert (fk_error(robot, r.solutions, T) < EXACT).all()
    assert r.singular[wrapped(q[None], r.solutions)[0] < 1e-9].all()


def _centre_on_axis_1_arm(kind: str = "spherical_12_parallel", seed: int = 17) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(H, P, q)``: a random arm of ``kind`` (IK-Geo's H, P: joint i at P[i] past joint i - 1, joints 4-6
    meeting at P[3] past joint 3), its joint-2 offset ``P[1]`` chosen so that at ``q`` its wrist centre lies on
    axis 1 (checked here by scipy's rotations); the offset leaves the kind's parallel or meeting axes as they are."""
    from scipy.spatial.transform import Rotation

    def rot(k: np.ndarray, t: float) -> np.ndarray:
        return Rotation.from_rotvec(k * t).as_matrix()

    rng = np.random.default_rng(seed)
    H, P = random_hp(kind, rng)
    q = rng.uniform(-np.pi, np.pi, 6)
    P[1] = -rot(H[1], q[1]) @ (P[2] + rot(H[2], q[2]) @ P[3]) + 0.2 * H[0]
    W = P[0] + rot(H[0], q[0]) @ (P[1] + rot(H[1], q[1]) @ (P[2] + rot(H[2], q[2]) @ P[3]))
    assert np.linalg.norm(np.cross(H[0], W - P[0])) < 1e-15  # the wrist centre on axis 1
    return H, P, q


def test_axes_1_2_parallel_wrist_centre_on_axis_1_frees_q1(tmp_path):
    # mode 3 (axes 1, 2 parallel) with the wrist centre on axis 1: q1 turns the arm about a line through
    # it, so q1 is free: every branch keeps the seed's q1, is flagged singular and reproduces the pose by
    # Pinocchio. The arm is built (from IK-Geo's H, P: joint i at P[i] past joint i - 1, joints 4-6 meeting
    # at P[3] past joint 3) so that its wrist centre lies on axis 1 at the generating configuration (_centre_on_axis_1_arm).
    H, P, q = _centre_on_axis_1_arm()
    robot = hp_robot(H, P, tmp_path, "centre_on_axis_1")
    assert family_of(robot) == ("spherical", 3)
    T = robot.fk(q)
    for seed in (0.77, -1.0, -2.5):
        r = robot.ik(T, limits=False, q_seed=np.array([seed, 0.0, 0.0, 0.0, 0.0, 0.0]))
        assert r.success and len(r.solutions) >= 1
        assert (fk_error(robot, r.solutions, T) < EXACT).all() and r.singular.all()
        # q2, q3 fix the wrist centre's height along axis 1 and its distance from it: the generating ones are there
        assert (wrapped(q[None, 1:3], r.solutions[:, 1:3])[0] < 1e-9).any()
        if seed != -2.5:  # the wrist (axes not orthogonal) reaches the orientation from these q1, not from -2.5
            assert len(r.solutions) >= 2 and (np.abs(r.solutions[:, 0] - seed) < 1e-15).all()
        else:  # then the q1 nearest the seed from which it does: q5 at its end of range, one wrist branch
            assert len(np.unique(r.solutions[:, 0])) == 1
    b = robot.ik_batch(T[None], limits=False)
    got = b.solutions[0][b.valid[0]]
    assert len(got) >= 2 and (fk_error(robot, got, T) < EXACT).all()
    assert (got[:, 0] == 0.0).all() and b.singular[0][b.valid[0]].all()  # the batch's seed: 0


def test_axes_5_6_parallel_base_centre_on_axis_6_frees_a6(tmp_path):
    # the reversed form of the test above: the same arm with its chain reversed (IK-Geo's form: H, P reversed,
    # P negated; its FK at -q reversed is the inverse pose), solved on the reversed chain, whose free joint is
    # the robot's A6: the seed's A6, not its A1, is kept
    H, P, q = _centre_on_axis_1_arm()
    robot = hp_robot(H[::-1].copy(), -P[::-1].copy(), tmp_path, "centre_on_axis_6")
    assert family_of(robot) == ("spherical_reversed", 3)
    qr = -q[::-1]
    T = robot.fk(qr)
    forward = hp_robot(H, P, tmp_path, "forward")
    assert np.abs(T - np.linalg.inv(forward.fk(q))).max() < 1e-12  # the reversal is right
    kept = 0
    for seed in (0.77, -1.0, -2.5, 1.9):
        r = robot.ik(T, limits=False, q_seed=np.array([3.0, 0.0, 0.0, 0.0, 0.0, seed]))
        assert r.success and (fk_error(robot, r.solutions, T) < EXACT).all() and r.singular.all()
        assert (wrapped(qr[None, 3:5], r.solutions[:, 3:5])[0] < 1e-9).any()
        kept += bool((np.abs(r.solutions[:, 5] - seed) < 1e-12).all())
        assert not (np.abs(r.solutions[:, 5] - 3.0) < 1e-9).any()  # never the seed's A1
    assert kept >= 2


def test_unreachable_pose_is_an_empty_result_with_a_reason(tmp_path):
    rng = np.random.default_rng(3)
    for kind in (*KINDS, "parallel123", "parallel123_reversed"):  # every subproblem family
        H, P = random_hp(kind, rng)
        robot = hp_robot(H, P, tmp_path, kind)
        T = np.eye(4)
        T[:3, 3] = (30.0, 0.0, 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            r = robot.ik(T)
            b = robot.ik_batch(T[None])
        assert not r.success and "out of reach" in r.message
        assert not b.valid.any()



@pytest.mark.parametrize("kind, mode, seed", [("spherical_2_parallel", 1, 23), ("spherical_23_intersecting", 4, 23),
                                              ("reversed_2_parallel", 1, 29)])
def test_wrist_centre_on_axis_1_frees_q1_in_modes_1_and_4(kind, mode, seed, tmp_path):
    # axes 2, 3 parallel (mode 1) or meeting (mode 4) with the wrist centre on axis 1 (the arm built so at the
    # generating configuration, as in the mode-3 test): turning about axis 1 changes neither the wrist centre's
    # height along axis 2 nor its distance from where axes 2, 3 meet, so q1 is free. Every branch keeps the
    # seed's q1 (where the wrist reaches the orientation from it), is flagged singular and reproduces the pose
    # by Pinocchio; seeded with the generating q1, the generating configuration is among them. A reversed kind
    # is the same arm on its reversed chain (IK-Geo's form), whose free joint is the robot's A6.
    forward = kind.replace("reversed_2_parallel", "spherical_2_parallel")
    H, P, q = _centre_on_axis_1_arm(forward, seed)
    free = 0
    if kind != forward:
        H, P, q, free = H[::-1].copy(), -P[::-1].copy(), -q[::-1], 5
    robot = hp_robot(H, P, tmp_path, "centre_on_axis_1")
    assert family_of(robot) == ("spherical_reversed" if free else "spherical", mode)
    T = robot.fk(q)
    kept = 0
    for s in (q[free], 0.77, -1.0, -2.5, 1.9):
        seed_q = np.zeros(6)
        seed_q[free] = s
        r = robot.ik(T, limits=False, q_seed=seed_q)
        assert r.success and (fk_error(robot, r.solutions, T) < EXACT).all() and r.singular.all()
        if s == q[free]:
            assert wrapped(q[None], r.solutions).min() < 1e-9
        kept += bool((np.abs(r.solutions[:, free] - s) < 1e-12).all())
    assert kept >= 2  # the generating q1's and others': from some q1 the wrist (axes not orthogonal) cannot reach it
    b = robot.ik_batch(T[None], limits=False)
    got = b.solutions[0][b.valid[0]]
    assert len(got) >= 1 and (fk_error(robot, got, T) < EXACT).all() and b.singular[0][b.valid[0]].all()


def test_axes_1_to_3_all_parallel_are_not_a_family(tmp_path):
    # axes 4-6 meet but axes 1, 2, 3 are parallel: q1 leaves the wrist centre's height along them
    # unchanged (subproblem 4 degenerates), no subproblem family takes the arm
    rng = np.random.default_rng(21)
    H, P = random_hp("spherical_2_parallel", rng)
    H[0] = H[1]
    robot = hp_robot(H, P, tmp_path, "parallel123")
    with pytest.raises(KinematicsError, match="axes 1, 2 and 3 are all parallel"):
        detect(robot)
    assert robot.default_solver() == "general"


@pytest.mark.parametrize("kind", ["spherical", "reversed_2_parallel", "parallel3_reversed"])
def test_cli_info_prints_the_family(kind, tmp_path, capsys):
    from hp_arms import hp_urdf

    from kr16kin.cli import main

    path = tmp_path / f"{kind}.urdf"
    path.write_text(hp_urdf(*random_hp(kind, np.random.default_rng(2))))
    assert main(["info", "--urdf", str(path)]) == 0
    assert f"IK family  {KINDS[kind][0]}, parameters derived from the model" in capsys.readouterr().out
