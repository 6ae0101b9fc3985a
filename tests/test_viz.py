"""The meshcat view without a browser: what the scene contains, checked against yourdfpy and numpy.

The exported scene is decoded back from the page (the msgpack commands it replays), so these
tests look at what the browser will be given. Poses of drawn links are compared with an
independent URDF reader (yourdfpy): the viewer goes through Pinocchio's MeshcatVisualizer.
"""

from __future__ import annotations

import base64
import json
import os
import re
import socket
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import umsgpack
import yourdfpy

from kr16kin import InputError
from kr16kin.cli import main
from kr16kin.ik.result import wrap_angle
from kr16kin.poses import from_kuka
from kr16kin.viz import Viewer, branch_rgb, save_branches_html, save_track_html

#: A pose where all 8 branches exist inside the joint limits (KUKA XYZABC, mm / deg).
EIGHT = (400.0, 0.0, 1800.0, 0.0, 90.0, 0.0)
UNREACHABLE = (5000.0, 0.0, 1000.0, 0.0, 90.0, 0.0)


# ---------------------------------------------------------------- decoding an exported page

def page_commands(html: str) -> list[dict]:
    """The meshcat commands an exported page replays, decoded."""
    m = re.search(r"var commands = (\[.*?\]);\n", html, re.S)
    assert m, "no command list in the page"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(m.group(1))]


def scene(html: str) -> dict[str, dict]:
    """path -> {"object": ..., "matrix": 4x4, "animation": ...} of the page's scene."""
    out: dict[str, dict] = {}
    for c in page_commands(html):
        node = out.setdefault(c["path"], {})
        if c["type"] == "set_object":
            node["object"] = c["object"]
        elif c["type"] == "set_transform":
            node["matrix"] = np.array(c["matrix"], dtype=float).reshape(4, 4).T
        elif c["type"] == "set_animation":
            node["animation"] = c
    return out


def robot_roots(sc: dict[str, dict]) -> list[str]:
    return sorted({p.split("/visuals/")[0] for p in sc if "/robots/" in p and "/visuals/" in p})


def colour(obj: dict) -> tuple[int, float]:
    mat = obj["materials"][0]
    return int(mat["color"]), float(mat.get("opacity", 1.0))


@pytest.fixture(scope="module")
def urdf(kr16):
    return yourdfpy.URDF.load(str(kr16.urdf_path), build_scene_graph=True, load_meshes=False)


def link_visuals(urdf, kr16, q) -> dict[str, np.ndarray]:
    """``<link>_<i>`` -> world pose of the link's i-th visual, from yourdfpy."""
    urdf.update_cfg(dict(zip(kr16.joint_names, q)))
    out = {}
    for name, link in urdf.link_map.items():
        for i, vis in enumerate(link.visuals):
            origin = np.eye(4) if vis.origin is None else vis.origin
            out[f"{name}_{i}"] = urdf.get_transform(name) @ origin
    return out


def root_offset(sc, root) -> np.ndarray:
    """The placement of a robot copy's root node (a horizontal shift in the grid layout)."""
    return sc.get(root, {}).get("matrix", np.eye(4))


def pose_error(urdf, kr16, sc, root, q) -> float:
    """Largest difference between the visuals of robot ``root`` (in its root frame) and yourdfpy's at ``q``."""
    expected = link_visuals(urdf, kr16, q)
    assert len(expected) >= 6
    return max(float(np.abs(sc[f"{root}/visuals/{name}"]["matrix"] - T).max()) for name, T in expected.items())


@pytest.fixture(scope="module")
def eight(kr16):
    return kr16.ik(from_kuka(*EIGHT))


@pytest.fixture(scope="module")
def branches_page(kr16, eight, tmp_path_factory):
    path = save_branches_html(kr16, eight, tmp_path_factory.mktemp("viz") / "branches.html")
    return path.read_text()


# ---------------------------------------------------------------- one pose

def test_show_places_every_link_like_yourdfpy(kr16, urdf):
    q = np.radians([30.0, -60.0, 80.0, 40.0, -50.0, 120.0])
    with Viewer(kr16) as v:
        v.show(q)
        sc = scene(v.static_html())
    roots = robot_roots(sc)
    assert roots == ["/meshcat/robots/robot"]
    assert np.array_equal(root_offset(sc, roots[0]), np.eye(4))
    assert pose_error(urdf, kr16, sc, roots[0], q) < 1e-5  # float32 in meshcat's messages
    # the shipped visual meshes themselves (each link's DAE, with its own colours), not a branch colour
    from kr16kin.robot import bundled_urdf

    dae = Path(str(bundled_urdf())).parent / "meshes" / "visual"
    shown = {p.rsplit("/", 1)[1].rsplit("_", 1)[0]: sc[p]["object"]["object"] for p in sc
             if p.startswith(roots[0] + "/visuals/")}
    assert sorted(shown) == sorted(f.stem for f in dae.glob("*.dae"))
    for link, obj in shown.items():
        assert obj["format"] == "dae" and obj["data"] == (dae / f"{link}.dae").read_text(), link


def test_show_rejects_wrong_dof(kr16):
    with Viewer(kr16) as v, pytest.raises(InputError, match=r"\(6,\)"):
        v.show(np.zeros(5))


# ---------------------------------------------------------------- IK branches

def test_branches_one_robot_per_posture_each_on_the_target(kr16, urdf, eight, branches_page):
    sc = scene(branches_page)
    Q = eight.solutions
    # the postures, counted independently: solutions equal modulo 2 pi are one posture
    keys = {tuple(np.round(wrap_angle(q), 6) % np.round(2 * np.pi, 6)) for q in Q}
    roots = robot_roots(sc)
    assert len({b.index for b in eight.branches}) == 8
    assert len(roots) == len(keys) == 8
    drawn = []
    for root in roots:
        offset = root_offset(sc, root)
        assert np.allclose(offset[:3, :3], np.eye(3)) and offset[2, 3] == 0.0
        # which solution this robot shows: every link where yourdfpy puts it for that q
        errors = [pose_error(urdf, kr16, sc, root, q) for q in Q]
        k = int(np.argmin(errors))
        assert errors[k] < 1e-5, f"{root} is at none of the IK solutions"
        urdf.update_cfg(dict(zip(kr16.joint_names, Q[k])))
        assert np.abs(urdf.get_transform("tool0", "base")[:3, 3] - eight.target[:3, 3]).max() < 1e-9
        cols = {colour(sc[p]["object"]) for p in sc if p.startswith(root + "/visuals/")}
        assert len(cols) == 1
        (c, alpha), = cols
        assert 0 < alpha < 1
        r, g, b = branch_rgb(eight.branches[k].index)
        assert c == int(r * 255) * 65536 + int(g * 255) * 256 + int(b * 255)
        drawn.append((eight.branches[k].index, tuple(np.round(offset[:3, 3], 6))))
    assert len({b for b, _ in drawn}) == 8  # one robot per branch, 8 colours
    assert len({o for _, o in drawn}) == 8  # side by side


def test_branches_legend_names_every_branch_with_kuka_status_turn(eight, branches_page):
    legend = re.search(r'<div id="kr16kin-overlay">(.*?)</div>', branches_page, re.S).group(1)
    for b in {b.index: b for b in eight.branches}.values():
        assert b.name in legend
    # KUKA S/T of each drawn posture: S from the branch bits, T from the signs of the joints
    for s, t in re.findall(r"S=(\d) T=(\d+)", legend):
        rows = [(b.status, b.turn) for b in eight.branches]
        assert (int(s), int(t)) in rows
    status = {int(s) for s, _ in re.findall(r"S=(\d) T=(\d+)", legend)}
    assert status == set(range(8))
    assert "target X 400.0 Y 0.0 Z 1800.0 mm" in legend


def test_target_frame_drawn_at_the_target(kr16, eight, branches_page):
    sc = scene(branches_page)
    frames = sorted(p for p in sc if re.fullmatch(r"/meshcat/target_\d+", p))
    assert len(frames) == 8
    for p in frames:
        T = sc[p]["matrix"]
        shift = T[:3, 3] - (kr16.T_world_base @ eight.target)[:3, 3]
        assert abs(shift[2]) < 1e-6  # grid offsets are horizontal
        assert np.abs(T[:3, :3] - (kr16.T_world_base @ eight.target)[:3, :3]).max() < 1e-6


def test_all_windings_draws_every_solution(kr16, eight):
    with Viewer(kr16) as v:
        v.show_branches(eight, all_windings=True, layout="overlay")
        sc = scene(v.static_html())
    assert len(robot_roots(sc)) == len(eight)


def test_empty_result_shows_the_target_and_the_message(kr16, tmp_path):
    res = kr16.ik(from_kuka(*UNREACHABLE))
    assert len(res) == 0 and res.message
    path = save_branches_html(kr16, res, tmp_path / "none.html")
    html = path.read_text()
    sc = scene(html)
    assert robot_roots(sc) == []
    T = sc["/meshcat/target_0"]["matrix"]
    assert np.abs(T[:3, 3] - (kr16.T_world_base @ res.target)[:3, 3]).max() < 1e-6
    assert "no solution" in html and res.message.split()[0] in html


def test_branches_bad_input(kr16, eight):
    with Viewer(kr16) as v:
        with pytest.raises(InputError, match="layout"):
            v.show_branches(eight, layout="diagonal")
        with pytest.raises(InputError, match="opacity"):
            v.show_branches(eight, opacity=0.0)


# ---------------------------------------------------------------- trajectories

@pytest.fixture(scope="module")
def trajectory(kr16):
    from kr16kin.study.demo import HOME, demo_paths
    from kr16kin.motion.interpolation import JointTrajectory
    from kr16kin.motion.tracking import track_path

    path = demo_paths(kr16)["line"]
    tr = track_path(kr16, path, 11, q_start=HOME)
    br = next(b for b in tr.branches if b.complete)
    jt = JointTrajectory(br.q, "quintic", u_knots=tr.s, velocity_limits=kr16.velocity_limits, duration=2.0)
    return path, tr, jt.sample(120)


def test_play_keyframes_follow_the_trajectory(kr16, urdf, trajectory, tmp_path):
    path, tr, smp = trajectory
    desired = path.positions(np.linspace(0, 1, 50))
    out = save_track_html(kr16, smp, tmp_path / "track.html", desired_path=desired, points=tr.targets[:, :3, 3])
    sc = scene(out.read_text())
    anim = next(n["animation"] for n in sc.values() if "animation" in n)
    assert anim["options"]["play"] is False
    tracks = {a["path"]: a["clip"] for a in anim["animations"]}
    fps = next(iter(tracks.values()))["fps"]
    for k in (0, len(smp.t) // 2, len(smp.t) - 1):
        expected = link_visuals(urdf, kr16, smp.q[k])
        for name in ("link_2_0", "link_6_0"):
            clip = tracks[f"/meshcat/robots/robot/visuals/{name}"]
            pos = next(t for t in clip["tracks"] if t["name"] == ".position")
            key = min(pos["keys"], key=lambda kk: abs(kk["time"] / fps - (smp.t[k] - smp.t[0])))
            assert abs(key["time"] / fps - (smp.t[k] - smp.t[0])) < 1e-9
            assert np.abs(np.array(key["value"]) - expected[name][:3, 3]).max() < 1e-5
    # the accuracy points as spheres at the targets, the desired path as a line through its points
    spheres = sorted((p for p in sc if p.startswith("/meshcat/points/")), key=lambda p: int(p.rsplit("p", 1)[1]))
    assert len(spheres) == len(tr.targets)
    for p, T in zip(spheres, tr.targets):
        assert sc[p]["object"]["geometries"][0]["type"] == "SphereGeometry"
        assert np.abs(sc[p]["matrix"][:3, 3] - (kr16.T_world_base @ T)[:3, 3]).max() < 1e-6
    line = sc["/meshcat/desired_path/line"]["object"]
    arr = line["geometries"][0]["data"]["attributes"]["position"]["array"]  # msgpack ext: a Float32Array
    xyz = np.frombuffer(arr.data, dtype=np.float32).astype(float).reshape(-1, 3)
    world = (kr16.T_world_base[:3, :3] @ desired.T).T + kr16.T_world_base[:3, 3]
    assert np.abs(xyz - world).max() < 1e-5


def test_play_wrong_dof_and_bad_times_are_clear_errors(kr16):
    class Traj:
        t = np.linspace(0, 1, 5)
        q = np.zeros((5, 7))

    with Viewer(kr16) as v:
        with pytest.raises(InputError, match=r"\(M, 6\).*got \(5, 7\)"):
            v.play(Traj())
        with pytest.raises(InputError, match=r"\(M, 6\)"):
            v.play(np.zeros((4, 5)), times=[0, 1, 2, 3])
        with pytest.raises(InputError, match="increase strictly"):
            v.play(np.zeros((3, 6)), times=[0, 1, 1])
        with pytest.raises(InputError, match="finite"):
            v.play(np.full((2, 6), np.nan), times=[0, 1])
        with pytest.raises(InputError, match="desired_path"):
            v.play(np.zeros((2, 6)), times=[0, 1], desired_path=np.zeros((3, 2)))
        with pytest.raises(InputError, match="initial_time"):
            v.play(np.zeros((2, 6)), times=[0, 1], initial_time=3.0)


# ---------------------------------------------------------------- the page itself

#: A URL naming another host. Allowed: XML namespace names (never fetched) and meshcat's
#: ``ws://${location.host}`` (its live-server connect(), which an exported page never calls).
EXTERNAL = re.compile(r"""(?:https?|wss?|ftp):\/\/(?!www\.w3\.org/|\$\{location\.host\})|(?:src|href)\s*=\s*["']?\s*//""",
                      re.I)


def test_page_is_self_contained(branches_page):
    # one file: the viewer script inlined, no external URL (the browser test also watches requests)
    m = EXTERNAL.search(branches_page)
    assert m is None, branches_page[m.start() - 80:m.end() + 80]
    assert "<script src" not in branches_page and "<link" not in branches_page
    assert "MeshCat.Viewer" in branches_page and len(branches_page) > 500_000
    for ns in re.findall(r"https?://[^\s\"'<>]+", branches_page):
        assert ns.startswith("http://www.w3.org/")


# ---------------------------------------------------------------- the live server

def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(d.name))
    return out


def _listening(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket process ``pid`` listens on (from /proc)."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = []
    for table, fam in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A = LISTEN
                continue
            addr, port = f[1].split(":")
            raw = bytes.fromhex(addr)
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
            out.append((socket.inet_ntop(fam, raw), int(port, 16)))
    return out


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc to inspect sockets")
def test_server_mode_loopback_only_and_stops_cleanly(kr16):
    threads = threading.active_count()
    before = _children(os.getpid())
    v = Viewer(kr16, server=True)
    try:
        pid = v.server.pid
        assert _children(os.getpid()) - before == {pid}
        listening = []
        deadline = time.monotonic() + 10
        while len(listening) < 2 and time.monotonic() < deadline:  # zmq and web sockets
            listening = _listening(pid)
            time.sleep(0.05)
        assert len(listening) >= 2
        assert all(a in ("127.0.0.1", "::1") for a, _ in listening), listening
        v.show(np.zeros(6))  # every command is acknowledged by the server
        assert v.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(v.url, timeout=10) as r:
            assert r.status == 200 and b"meshcat" in r.read().lower()
        port = int(v.url.split(":")[2].split("/")[0])
        assert port in {p for _, p in listening}
    finally:
        v.close()
    assert v.server.process is None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # gone and reaped
    assert _children(os.getpid()) == before
    assert threading.active_count() == threads
    sc = scene(v.static_html())  # the offline copy of the scene outlives the server
    assert robot_roots(sc) == ["/meshcat/robots/robot"]


# ---------------------------------------------------------------- CLI

def test_cli_view_ik_writes_the_branch_page(tmp_path, capsys, eight):
    out = tmp_path / "b.html"
    assert main(["view", "ik", *map(str, EIGHT), "--kuka", "-o", str(out)]) == 0
    assert "8 robot(s) drawn" in capsys.readouterr().out
    sc = scene(out.read_text())
    assert len(robot_roots(sc)) == 8
    # metres and radians without --kuka: the same target
    out2 = tmp_path / "b2.html"
    x, y, z, a, b, c = EIGHT
    args = [x / 1000, y / 1000, z / 1000, *np.radians([a, b, c])]
    assert main(["view", "ik", *(repr(float(a)) for a in args), "-o", str(out2)]) == 0
    assert len(robot_roots(scene(out2.read_text()))) == 8


def test_cli_view_ik_unreachable_is_a_page_with_the_message(tmp_path, capsys):
    out = tmp_path / "none.html"
    assert main(["view", "ik", *map(str, UNREACHABLE), "--kuka", "-o", str(out)]) == 1  # as `kr16kin ik`
    assert "no solution" in out.read_text()


def test_cli_view_track(tmp_path, capsys, kr16):
    out = tmp_path / "t.html"
    assert main(["view", "track", "--path", "arc", "--points", "11", "--samples", "60", "-o", str(out)]) == 0
    sc = scene(out.read_text())
    assert any("animation" in n for n in sc.values())
    assert len([p for p in sc if p.startswith("/meshcat/points/")]) == 11
    # a branch that cannot follow the path: a clear error, exit code 1
    assert main(["view", "track", "--branch", "4", "--points", "11", "-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert "branch 4" in err and "cannot follow" in err
    with pytest.raises(SystemExit) as exc:  # usage, from the option's own type
        main(["view", "track", "--branch", "9", "-o", str(tmp_path / "x.html")])
    assert exc.value.code == 2
    assert "0..7" in capsys.readouterr().err
