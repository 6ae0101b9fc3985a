"""KUKA E6POS/Status/Turn and KRL programs: q -> FK -> XYZABC S T -> ik_kuka round trips, programs
read back from their text, the controller's float32 precision, and hand-written KRL text."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_q

from kr16kin.errors import InputError
from kr16kin.export.krl import build_program, e6pos, read_positions, real, write_program
from kr16kin.ik.kuka import parse_status_turn
from kr16kin.ik.result import label_branches
from kr16kin.motion.tracking import track_path
from kr16kin.poses import from_kuka, orientation_distance, to_kuka
from kr16kin.study.demo import HOME, demo_paths

TOOL = from_kuka(12.5, -4.0, 180.0, 0.0, 30.0, 0.0)
BASE = from_kuka(900.0, -350.0, 420.0, 35.0, 0.0, 180.0)


@pytest.mark.slow
def test_ik_kuka_gives_back_every_configuration(kr16):
    """10^4 configurations uniform in the limits (A1 +-185, A4/A6 +-350 deg: every winding): the
    controller's solution for (X, Y, Z, A, B, C, S, T) is the configuration itself."""
    Q = random_q(kr16, 10_000, seed=11)
    assert (np.abs(Q[:, 0]) > np.pi).sum() > 50 and (np.abs(Q[:, 3]) > np.pi).sum() > 3000
    assert (np.abs(Q[:, 5]) > np.pi).sum() > 3000  # a direct count: the windings are in the sample
    T = kr16.fk(Q)
    worst = 0.0
    for q, Tk, b in zip(Q, T, label_branches(kr16, Q)):
        r = kr16.ik_kuka(*to_kuka(Tk), b.status, b.turn)
        assert len(r) == 1, (np.degrees(q), r.message)
        worst = max(worst, float(np.abs(r.solutions[0] - q).max()))
    assert worst < 1e-9


def test_status_turn_literals_and_reasons(kr16):
    q = np.radians([10, -80, 70, 170, 40, -170])
    x = to_kuka(kr16.fk(q))
    b = label_branches(kr16, q[None])[0]
    for s in (b.status, f"B{b.status:03b}", f"'B{b.status:03b}'", str(b.status), np.int64(b.status)):
        r = kr16.ik_kuka(*x, s, f"B{b.turn:06b}")
        assert len(r) == 1 and np.allclose(r.solutions[0], q, atol=1e-10) and r.info["status"] == b.status
    other = kr16.ik_kuka(*x, b.status, b.turn ^ 0b001000)  # the other A4 winding: A4 = 170 - 360 deg
    assert len(other) == 1 and np.isclose(other.solutions[0, 3], q[3] - 2 * np.pi)
    r = kr16.ik_kuka(*x, b.status, b.turn ^ 0b000010)  # A2 >= 0 asked; this posture has A2 = -80 deg
    assert len(r) == 0 and not r.success and "A2 >= 0" in r.message and "-80.00" in r.message
    r = kr16.ik_kuka(*x, b.status ^ 1, b.turn)  # overhead: the rear postures lie outside the A2/A3 limits here
    assert len(r) == 0 and ("outside its limits" in r.message or "does not exist" in r.message)
    r = kr16.ik_kuka(3000.0, 0, 600, 0, 0, 0, 2, 0)
    assert len(r) == 0 and "reach" in r.message
    for bad in (256, -1, "B100000000", "x", 2.0, True, "\u00b2", "'B012'", "\u0661"):
        with pytest.raises(InputError, match="S"):
            kr16.ik_kuka(*x, bad, 0)
    assert parse_status_turn("'b101010'", "T", 6) == 42 and parse_status_turn("'H2A'", "T", 8) == 42
    r = kr16.ik_kuka(*x, b.status | 16, b.turn | 128)  # bit 4 of S (a KRC4's S 18), bit 7 of T: kept, not used
    assert len(r) == 1 and np.allclose(r.solutions[0], q, atol=1e-10)
    assert (r.branches[0].status, r.branches[0].turn) == (b.status, b.turn)
    assert r.info["extra_s_bits"] == 16 and r.info["extra_t_bits"] == 128 and r.info["s"] == b.status | 16


def test_base_frame_on_fk_ik_and_ik_kuka(kr16):
    q = np.radians([-20, -70, 100, 60, -50, 120])
    T = kr16.fk(q)
    TB = kr16.fk(q, base_frame=BASE)
    np.testing.assert_allclose(BASE @ TB, T, atol=1e-12)
    np.testing.assert_allclose(kr16.fk(np.stack([q, q]), base_frame=BASE)[1], TB, atol=1e-12)
    r = kr16.ik(TB, base_frame=BASE)
    assert np.min(np.abs(r.solutions - q).max(axis=1)) < 1e-10
    b = label_branches(kr16, q[None])[0]
    one = kr16.ik_kuka(*to_kuka(TB), b.status, b.turn, base_frame=BASE)
    np.testing.assert_allclose(one.solutions[0], q, atol=1e-10)


def _numbers(text: str) -> list[str]:
    out = []
    for line in text.splitlines():
        if line.startswith("DECL"):
            body = line.split("{", 1)[1].rstrip("}")
            out += [v for k, v in (item.split() for item in body.split(",")) if k not in ("S", "T")]
    return out


@pytest.mark.parametrize("path_name", ["line", "arc"])
def test_program_reads_back_to_its_points(kr16, tmp_path, path_name):
    robot = kr16.with_tool(TOOL)
    path = demo_paths(robot)[path_name]
    tr = track_path(robot, path, 21, q_start=HOME)
    b = next(b for b in tr.branches if b.complete)
    prog = write_program(robot, b.q, tmp_path / f"{path_name}_prog.src", motion="circ" if path_name == "arc" else "lin",
                         base_frame=BASE, vel_cp=0.3, c_dis=3.0, style="expert")
    src, dat = (tmp_path / f"{path_name}_prog.src").read_bytes(), (tmp_path / f"{path_name}_prog.dat").read_bytes()
    assert src.count(b"\r\n") == src.count(b"\n") and dat.startswith(b"&ACCESS RVP\r\n")
    text = src.decode()
    assert f"DEF {path_name}_prog( )" in text and "$VEL.CP = 0.3" in text and "$APO.CDIS = 3.0" in text
    moves = [ln for ln in text.splitlines() if ln.startswith(("PTP", "LIN", "CIRC"))]
    if path_name == "line":
        assert moves == ["PTP XP1"] + [f"LIN XP{k} C_DIS" for k in range(2, 21)] + ["LIN XP21"]
    else:
        assert moves == ["PTP XP1"] + [f"CIRC XP{k}, XP{k + 1} C_DIS" for k in range(2, 20, 2)] + ["CIRC XP20, XP21"]
    pts = read_positions(tmp_path / f"{path_name}_prog.dat")
    assert list(pts) == [f"XP{k}" for k in range(1, 22)]
    for k, p in prog.points.items():  # what the writer says it wrote is what the text holds
        assert pts[k] == {c: v if c in "ST" else float(real(v)) for c, v in p.items()}
    np.testing.assert_allclose([pts["XP1"][f"A{i}"] for i in range(1, 7)], np.degrees(b.q[0]), atol=1e-4)
    frames = read_positions(tmp_path / f"{path_name}_prog.dat", frames=True)
    np.testing.assert_allclose([frames["FTOOL"][k] for k in "XYZABC"], to_kuka(TOOL), atol=1e-4)
    np.testing.assert_allclose([frames["FBASE"][k] for k in "XYZABC"], to_kuka(BASE), atol=1e-3)
    labels = label_branches(robot, b.q)
    TB = robot.fk(b.q, base_frame=BASE)
    for k in range(2, 22):
        p = pts[f"XP{k}"]
        Tk = from_kuka(*(p[c] for c in "XYZABC"))  # the text, read back
        assert np.linalg.norm(Tk[:3, 3] - TB[k - 1][:3, 3]) * 1000 <= 1e-3  # mm
        assert np.degrees(orientation_distance(Tk, TB[k - 1])) <= 1e-4  # deg
        assert (p["S"], p["T"]) == (labels[k - 1].status, labels[k - 1].turn)
        r = robot.ik_kuka(*(p[c] for c in "XYZABC"), p["S"], p["T"], base_frame=BASE)
        assert len(r) == 1 and np.abs(r.solutions[0] - b.q[k - 1]).max() < 1e-5  # the controller takes our branch


def test_numbers_have_the_controllers_precision(kr16):
    tr = track_path(kr16, demo_paths(kr16)["line"], 21, q_start=HOME)
    prog = build_program(kr16, tr.branches[0].q, base_frame=BASE, style="expert")
    nums = _numbers(prog.dat)
    assert len(nums) == 2 * 6 + 6 + 20 * 6  # FTOOL, FBASE, the E6AXIS, 20 E6POS (no E1..E6: no external axes)
    for tok in nums:
        assert real(np.float32(tok)) == tok, tok  # the shortest decimal of a float32 (a KRL REAL)
        assert len(tok.lstrip("-").replace(".", "").lstrip("0")) <= 9, tok
    exact = e6pos(kr16, tr.branches[0].q, BASE)
    for k, p in enumerate(exact[1:], start=2):
        assert all(abs(float(real(p[c])) - p[c]) <= (5e-4 if c in "XYZ" else 5e-5) for c in "XYZABC")


def test_circ_with_an_odd_number_of_segments_adds_an_arc_midpoint(kr16):
    path = demo_paths(kr16)["arc"]
    tr = track_path(kr16, path, 20, q_start=HOME)
    prog = build_program(kr16, tr.branches[0].q, motion="circ", style="expert")
    assert prog.src.splitlines()[-3] == "CIRC XAUX, XP20"
    aux = np.array([prog.points["XAUX"][c] for c in "XYZ"]) / 1000
    s, dist = path.closest(aux[None])
    assert dist[0] < 1e-9 and tr.s[-2] < s[0] < tr.s[-1]  # on the arc, between the last two points
    assert abs(s[0] - (tr.s[-2] + tr.s[-1]) / 2) < 1e-9


CONTROLLER_DAT = "\ufeff&ACCESS RVP\r\n&REL 12\r\nDEFDAT  demo\r\n; a comment line\r\n" \
    "DECL E6POS XP1={X 1125.30103,Y -216.299805,Z 1546.09998,A -12.9999981,B 40.5999985,C 4.40000057,S 'B010'," \
    "T 'B101010',E1 0.0,E2 0.0,E3 0.0,E4 0.0,E5 0.0,E6 0.0} ; taught\r\n" \
    "decl global e6axis XHOME={A1 0.0,A2 -90.0,A3 90.0,A4 0.0,A5 0.0,A6 0.0,E1 0.0}\r\n" \
    "DECL POS P3={x 1, y 2, z 3, a 4, b 5, c 6}\r\n" \
    "DECL FDAT FP1={TOOL_NO 1,BASE_NO 0,IPO_FRAME #BASE,POINT2[] \" \",TQ_STATE FALSE}\r\nENDDAT\r\n"


def test_read_controller_written_text(kr16, tmp_path):
    f = tmp_path / "demo.dat"
    f.write_bytes(CONTROLLER_DAT.encode("utf-8"))
    pts = read_positions(f)
    assert set(pts) == {"XP1", "XHOME", "P3"}
    assert pts["XP1"]["S"] == 2 and pts["XP1"]["T"] == 42 and pts["XP1"]["X"] == 1125.30103
    assert pts["XHOME"] == {"A1": 0.0, "A2": -90.0, "A3": 90.0, "A4": 0.0, "A5": 0.0, "A6": 0.0, "E1": 0.0}
    assert pts["P3"]["S"] is None and pts["P3"]["C"] == 6.0
    r = kr16.ik_kuka(*(pts["XP1"][c] for c in "XYZABC"), pts["XP1"]["S"], pts["XP1"]["T"])
    assert len(r) == 1 and r.branches[0].name == "front/up/noflip"
    f.write_text("DEFDAT x\nDECL E6POS P1={X 1,Y 2,Z 3,A 0,B 0}\nENDDAT\n")
    with pytest.raises(InputError, match=r"demo.dat:2: P1: E6POS lacks C"):
        read_positions(f, strict=True)
    assert read_positions(f) == {}  # not strict: the line is skipped (read_krl lists it)
    f.write_text("DECL E6AXIS P1={A1 0,A2 0,A3 0,A4 0,A5 0,A6 0}\nDECL E6AXIS p1={A1 0,A2 0,A3 0,A4 0,A5 0,A6 0}\n")
    with pytest.raises(InputError, match=r":2: p1 is given a value twice \(first at line 1"):
        read_positions(f, strict=True)
    f.write_text("DECL E6AXIS P1={A1 0,A2 zero,A3 0,A4 0,A5 0,A6 0}\n")
    with pytest.raises(InputError, match=":1: P1: A2: 'zero' is not a KRL number"):
        read_positions(f, strict=True)


def test_program_input_errors(kr16, tmp_path):
    q = track_path(kr16, demo_paths(kr16)["line"], 5, q_start=HOME).branches[0].q
    with pytest.raises(InputError, match="KRL identifier"):
        build_program(kr16, q, name="1bad name")
    with pytest.raises(InputError, match="motion"):
        build_program(kr16, q, motion="spline")
    with pytest.raises(InputError, match="not finite|finite"):
        build_program(kr16, np.vstack([q, np.full(6, np.nan)]))
    with pytest.raises(InputError, match="must be named"):
        build_program(kr16, q, name="prog").write(tmp_path / "other.src")
