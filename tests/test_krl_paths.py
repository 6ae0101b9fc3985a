"""KRL programs as joint paths: each point in its own tool and base (checked by FK against the text of
hand-written files), bases never merged, missing frames refused; write -> read -> the same joints
(1e-9 rad) for every branch; ik_kuka's label at axes on zero; the written program's KRC4 structure."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from kr16kin.errors import InputError
from kr16kin.export.krl import MachineLimits, build_program, krl_joint_paths, read_krl, read_machine_limits
from kr16kin.ik.kuka import kuka_axes
from kr16kin.ik.result import label_branches
from kr16kin.motion.tracking import track_path
from kr16kin.poses import from_kuka, orientation_distance, to_kuka
from kr16kin.study.demo import HOME, demo_paths

DATA = Path(__file__).parent / "data" / "krl"
TOOL = (12.5, -4.0, 180.0, 0.0, 30.0, 0.0)  # TOOL_DATA[1] of tests/data/krl/config.dat
BASE2 = (900.0, -350.0, 420.0, 35.0, 0.0, 180.0)  # BASE_DATA[2]


@pytest.fixture
def program(tmp_path):
    for f in ("palletise.src", "palletise.dat", "config.dat"):
        shutil.copy(DATA / f, tmp_path / f)
    src = tmp_path / "palletise.src"
    src.write_text(src.read_text().replace("LIN XNOWHERE\n", ""))
    return tmp_path


def test_points_in_their_own_tool_and_base(kr16, program):
    with pytest.raises(InputError, match=r"palletise.src:\d+: LIN XNOWHERE: point XNOWHERE is declared in none of"):
        krl_joint_paths(kr16, DATA / "palletise.src", config=DATA / "config.dat")
    paths = krl_joint_paths(kr16, program / "palletise.src", config=program / "config.dat")
    assert [(p.tool, p.base, p.names) for p in paths] == [
        (None, None, ["XHOME"]),
        (1, 0, ["XP1", "XP2"]),
        (1, 2, ["XP3", "XP4", "XP5", "MasterSackPos[1,1]", "MasterSackPos[1,2]", paths[2].names[-1]]),
    ]
    np.testing.assert_allclose(paths[0].q[0], np.radians([0, -90, 90, 0, 0, 0]), atol=0)
    dat = read_krl(program / "palletise.dat")
    for p in paths[1:]:
        np.testing.assert_allclose(p.tool_frame, from_kuka(*TOOL), atol=1e-15)
        np.testing.assert_allclose(p.base_frame, np.eye(4) if p.base == 0 else from_kuka(*BASE2), atol=1e-15)
        robot = kr16.with_tool(from_kuka(*TOOL))
        assert p.complete, p.reasons
        for name, q in zip(p.names, p.q):
            if name.startswith("<"):
                continue
            pt = dat.points[name]
            T = robot.fk(q, base_frame=p.base_frame)  # the joints put the TCP where the text says, in its base
            target = from_kuka(*(pt[c] for c in "XYZABC"))
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-9 and orientation_distance(T, target) < 1e-9
            b = label_branches(kr16, kuka_axes(q[None]))[0]
            assert (b.status, b.turn) == (pt["S"] & 7, pt["T"] & 63)  # bit 4 of S (S 18) does not choose


def test_a_frame_that_is_not_given_is_refused(kr16, program):
    with pytest.raises(InputError, match=r"palletise.src:\d+: PTP XHOME: point XHOME is declared in none of "
                                         r"palletise.src, palletise.dat$"):
        krl_joint_paths(kr16, program / "palletise.src")  # XHOME is in $config.dat
    cfg = program / "config.dat"
    text = cfg.read_text()
    cfg.write_text(text.replace("TOOL_DATA[1]=", "TOOL_DATA[5]="))
    with pytest.raises(InputError, match=r"palletise.src:\d+: PTP XP1: needs TOOL_DATA\[1\], which is not given: "
                                         r"give the \$config.dat"):
        krl_joint_paths(kr16, program / "palletise.src", config=cfg)
    cfg.write_text(text.replace("BASE_DATA[2]=", "BASE_DATA[3]="))
    with pytest.raises(InputError, match=r"LIN XP3: needs BASE_DATA\[2\]"):
        krl_joint_paths(kr16, program / "palletise.src", config=cfg)
    paths = krl_joint_paths(kr16, program / "palletise.src", config=cfg, frames={"BASE_DATA[2]": from_kuka(*BASE2)})
    assert paths[2].complete


@pytest.mark.parametrize("path_name", ["line", "arc"])
def test_write_read_same_joints_every_branch(kr16, tmp_path, path_name):
    tool, base = from_kuka(*TOOL), from_kuka(*BASE2)
    robot = kr16.with_tool(tool)
    tr = track_path(robot, demo_paths(robot)[path_name], 21, q_start=HOME)
    (tmp_path / "cfg.dat").write_text("DEFDAT $CONFIG\nDECL FRAME TOOL_DATA[16]\n"
                                      "TOOL_DATA[4]={X 12.5,Y -4.0,Z 180.0,A 0.0,B 30.0,C 0.0}\n"
                                      "DECL FRAME BASE_DATA[32]\nBASE_DATA[7]={X 900,Y -350,Z 420,A 35,B 0,C 180}\n"
                                      "ENDDAT\n")
    done = 0
    for b in tr.branches:
        if not b.complete:
            continue
        name = f"rt{b.index}"
        prog = build_program(robot, b.q, motion="circ" if path_name == "arc" else "lin", name=name, base_frame=base,
                             tool_no=4, base_no=7, precision="double")
        prog.write(tmp_path / f"{name}.src")
        paths = krl_joint_paths(kr16, tmp_path / f"{name}.src", config=tmp_path / "cfg.dat")
        assert len(paths) == 1 and (paths[0].tool, paths[0].base) == (4, 7)
        q = paths[0].q
        if "XAUX" in prog.points:  # CIRC XAUX, XP21: the auxiliary point comes before the end
            q = np.delete(q, len(q) - 2, axis=0)
        assert q.shape == b.q.shape and np.abs(q - b.q).max() < 1e-9
        done += 1
    assert done >= 2


def test_ik_kuka_label_at_axes_on_zero(kr16):
    """A4 and A6 at +0, -0, +-1e-16, +-1e-12 (KUKA: an axis at 0 is not negative, T bit 0): the returned
    branch carries the asked S and T, and its joints agree with T's definition away from 0."""
    for v in (0.0, -0.0, 1e-16, -1e-16, 1e-12, -1e-12):
        q = np.array([0.3, -1.2, 1.4, v, 0.7, v])
        x = [float(c) for c in to_kuka(kr16.fk(q))]
        b = label_branches(kr16, kuka_axes(q[None]))[0]
        assert b.turn & 0b101000 == 0  # A4, A6 at 0: bits 3 and 5 clear
        for turn in (b.turn, b.turn | 0b001000, b.turn | 0b100000):
            r = kr16.ik_kuka(*x, b.status, turn)
            assert len(r) == 1, (v, turn, r.message)
            got = r.branches[0]
            assert (got.status, got.turn) == (b.status, turn)
            qr = r.solutions[0]
            assert np.abs(qr - q).max() < 1e-9
            for j in range(6):
                if abs(qr[j]) > 1e-5:
                    assert bool(turn >> j & 1) == (qr[j] < 0)
        r = kr16.ik_kuka(*x, b.status, b.turn)
        assert label_branches(kr16, r.solutions)[0].turn == b.turn  # the solution labels itself as asked
    r = kr16.ik_kuka(3000.0, 0, 600, 0, 0, 0, 2, 0)
    assert r.message.count("out of reach") == 1


def test_written_program_is_a_krc4_module(kr16, tmp_path):
    tool, base = from_kuka(*TOOL), from_kuka(*BASE2)
    robot = kr16.with_tool(tool)
    q = track_path(robot, demo_paths(robot)["line"], 5, q_start=HOME).branches[0].q
    reserved = ["XP1", "xp2", "FP3", "PPDAT1", "LCPDAT1"]
    prog = build_program(robot, q, name="weld", base_frame=base, tool_no=1, base_no=2, reserved=reserved)
    src = prog.src.splitlines()
    assert src[:2] == ["&ACCESS RVP", "&REL 1"] and "DEF weld( )" in src and src[-1] == "END"
    assert "    GLOBAL INTERRUPT DECL 3 WHEN $STOPMESS==TRUE DO IR_STOPM ( )" in src
    assert src.index("    INTERRUPT ON 3") < src.index("    BAS (#INITMOV,0 )")
    assert sum(line.startswith(";FOLD ") for line in src) == sum(line == ";ENDFOLD" for line in src) + 1  # + INI
    (tmp_path / "weld.src").write_text(prog.src)
    (tmp_path / "weld.dat").write_text(prog.dat)
    d = read_krl(tmp_path / "weld.src")
    assert not d.skipped and not d.dat.skipped
    assert [(m.kind, m.tool, m.base) for m in d.motions] == [("PTP", 1, 2)] + [("LIN", 1, 2)] * 4
    declared = {n.upper() for n in [*d.dat.points, *d.dat.data, *d.dat.frames]}
    assert declared.isdisjoint(r.upper() for r in reserved)
    assert not any(k.startswith("E") and k[1:].isdigit() for p in d.dat.points.values() for k in p)  # no E1..E6
    with pytest.raises(InputError, match=r"\$VEL.CP = 3.5 m/s is above the machine's limit 3 m/s"):
        build_program(robot, q, base_frame=base, tool_no=1, base_no=2, vel_cp=3.5)
    with pytest.raises(InputError, match="give tool_no"):
        build_program(robot, q, base_frame=base, base_no=2)
    m = tmp_path / "$machine.dat"
    m.write_text("DEFDAT $MACHINE PUBLIC\nDECL CP $VEL_MA={CP 2.0,ORI1 400.0,ORI2 400.0}\n"
                 "DECL CP $ACC_MA={CP 4.0,ORI1 800.0,ORI2 800.0}\nENDDAT\n")
    lim = read_machine_limits(m)
    assert lim == MachineLimits(2.0, 400.0, 400.0, 4.0, source=f"$VEL_MA/$ACC_MA of {m}")
    with pytest.raises(InputError, match=r"\$VEL.ORI1 = 450 deg/s is above the machine's limit 400"):
        build_program(robot, q, base_frame=base, style="expert", vel_ori1=450.0, limits=lim)
    with pytest.raises(InputError, match=r"\$ACC.CP = 5 m/s\^2 is above"):
        build_program(robot, q, base_frame=base, style="expert", acc_cp=5.0, limits=lim)
    expert = build_program(robot, q, base_frame=base, style="expert", tool_no=1, base_no=2, load_no=3, vel_ori1=300.0)
    for line in ("$TOOL = TOOL_DATA[1]", "$BASE = BASE_DATA[2]", "$LOAD = LOAD_DATA[3]", "$VEL.ORI1 = 300.0"):
        assert line in expert.src.splitlines()
