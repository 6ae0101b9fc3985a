"""The exported pages in a real headless Chromium (Debian's ``chromium``, driven by playwright).

What is asserted comes from the screenshots (pixels), the DOM and the requests the page
makes, never from our own scene description:

* the branch page of an 8-branch pose shows 8 robots, each in its own branch colour (hue),
  each standing above its number label, and loads nothing but itself (file://, no network);
* an empty IK result gives the target frame alone and the message;
* the animation page differs between two times (the robot moved), robot colours present
  at both, and the desired path and the accuracy points are drawn;
* kr16kin.viz.browser.screenshot (the CLI screenshot used for docs/) renders too.

A WebGL context that failed gives a page without any of these colours (exactly zero
pixels), so every count below also guards against a silently blank page. Without
Chromium or playwright the tests skip, except under CI (``CI`` set), where they fail.
"""

from __future__ import annotations

import colorsys
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

from kr16kin.poses import from_kuka
from kr16kin.viz import branch_rgb, save_branches_html, save_track_html
from kr16kin.viz.browser import CHROMIUM_FLAGS, find_chromium, screenshot

pytestmark = pytest.mark.browser

EIGHT = (400.0, 0.0, 1800.0, 0.0, 90.0, 0.0)  # KUKA XYZABC with all 8 branches in the limits
UNREACHABLE = (5000.0, 0.0, 1000.0, 0.0, 90.0, 0.0)
SIZE = (1024, 768)
KUKA_ORANGE = 0xF4720C  # the URDF material "kuka_orange"


def _missing(why: str):
    if os.environ.get("CI"):
        pytest.fail(f"browser test under CI: {why}", pytrace=False)
    pytest.skip(why)


@pytest.fixture(scope="module")
def chromium() -> str:
    exe = find_chromium()
    if exe is None:
        _missing("no chromium on PATH (apt-get install chromium, or set KR16KIN_CHROMIUM)")
    return exe


@pytest.fixture(scope="module")
def browser(chromium):
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (pip install '.[test]')")
    tmp = tempfile.TemporaryDirectory(prefix="kr16kin-pw-")
    env = dict(os.environ, HOME=tmp.name, XDG_CONFIG_HOME=tmp.name, XDG_CACHE_HOME=tmp.name)
    flags = [f for f in CHROMIUM_FLAGS if f != "--headless"]  # playwright adds its own headless flag
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=flags, env=env, headless=True)
        try:
            yield b
        finally:
            b.close()
    tmp.cleanup()


class Shot:
    """One rendered page: pixels (RGB uint8), the legend's and labels' boxes, the requests made."""

    def __init__(self, rgb: np.ndarray, legend: dict | None, labels: list[dict], requests: list[str], text: str):
        self.rgb, self.legend, self.labels, self.requests, self.text = rgb, legend, labels, requests, text

    def scene_mask(self) -> np.ndarray:
        """Pixels of the 3-D scene: not the controls bar (top 24 px), not the legend, not the labels."""
        h, w, _ = self.rgb.shape
        m = np.ones((h, w), bool)
        m[:24] = False
        for box in [self.legend, *self.labels]:
            if box:
                x0, y0 = int(box["x"]) - 2, int(box["y"]) - 2
                m[max(y0, 0):int(y0 + box["height"]) + 4, max(x0, 0):int(x0 + box["width"]) + 4] = False
        return m

    def hue_mask(self, rgb01: tuple[float, float, float], tol_deg: float = 12.0, min_sat: float = 0.25) -> np.ndarray:
        """Scene pixels with the hue of ``rgb01`` (+- ``tol_deg``) and saturation above ``min_sat``."""
        x = self.rgb.astype(float) / 255
        mx, mn = x.max(-1), x.min(-1)
        sat = np.where(mx > 0, (mx - mn) / np.maximum(mx, 1e-9), 0)
        r, g, b = x[..., 0], x[..., 1], x[..., 2]
        d = np.maximum(mx - mn, 1e-9)
        hue = np.where(mx == r, ((g - b) / d) % 6, np.where(mx == g, (b - r) / d + 2, (r - g) / d + 4)) * 60
        h0 = colorsys.rgb_to_hsv(*rgb01)[0] * 360
        dh = np.abs((hue - h0 + 180) % 360 - 180)
        return (dh <= tol_deg) & (sat >= min_sat) & (mx > 0.15) & self.scene_mask()


def render(browser, html: Path, t: float | None = None, js: str | None = None) -> Shot:
    page = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
    requests: list[str] = []
    page.on("request", lambda r: requests.append(r.url))
    try:
        url = html.resolve().as_uri() + ("" if t is None else f"#t={t!r}")
        page.goto(url)
        page.wait_for_function("window.kr16kin_ready === true", timeout=30_000)
        if js:
            page.evaluate(js)
        # two animation frames: the scene has been drawn and the labels placed
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        page.wait_for_timeout(150)
        from io import BytesIO

        from PIL import Image

        rgb = np.asarray(Image.open(BytesIO(page.screenshot())).convert("RGB"))
        legend = page.locator("#kr16kin-overlay")
        box = legend.bounding_box() if legend.count() else None
        labels = [page.locator(".kr16kin-label").nth(i).bounding_box() for i in range(page.locator(".kr16kin-label").count())]
        text = legend.inner_text() if legend.count() else ""
        return Shot(rgb, box, labels, requests, text)
    finally:
        page.close()


def _hex01(c: int) -> tuple[float, float, float]:
    return ((c >> 16) & 255) / 255, ((c >> 8) & 255) / 255, (c & 255) / 255


@pytest.fixture(scope="module")
def pages(kr16, tmp_path_factory):
    from kr16kin.study.demo import HOME, demo_paths
    from kr16kin.motion.interpolation import JointTrajectory
    from kr16kin.motion.tracking import track_path

    d = tmp_path_factory.mktemp("pages")
    eight = kr16.ik(from_kuka(*EIGHT))
    none = kr16.ik(from_kuka(*UNREACHABLE))
    path = demo_paths(kr16)["arc"]
    tr = track_path(kr16, path, 21, q_start=HOME)
    br = min((b for b in tr.branches if b.complete), key=lambda b: float(np.linalg.norm(b.q[0] - HOME)))
    smp = JointTrajectory(br.q, "quintic", u_knots=tr.s, velocity_limits=kr16.velocity_limits,
                          duration=3.0).sample(150)
    return {
        "eight": eight,
        "none": none,
        "traj": smp,
        "branches": save_branches_html(kr16, eight, d / "branches.html"),
        "empty": save_branches_html(kr16, none, d / "empty.html"),
        "track": save_track_html(kr16, smp, d / "track.html", desired_path=path.positions(np.linspace(0, 1, 200)),
                                 points=tr.targets[:, :3, 3]),
    }


def test_branch_page_one_colour_per_branch(browser, pages):
    shot = render(browser, pages["branches"])
    assert shot.requests == [pages["branches"].resolve().as_uri()]  # nothing but the file itself
    eight = pages["eight"]
    indices = sorted({b.index for b in eight.branches})
    assert indices == list(range(8))
    # 8 number labels, in 8 distinct places
    assert len(shot.labels) == 8
    centres = np.array([[b["x"] + b["width"] / 2, b["y"] + b["height"] / 2] for b in shot.labels])
    assert min(np.linalg.norm(a - b) for i, a in enumerate(centres) for b in centres[i + 1:]) > 40
    # which branch each number is: the legend rows "k. name ..." in the legend text
    rows = [line for line in shot.text.splitlines() if line[:2].rstrip(".").isdigit()]
    assert len(rows) == 8
    by_name = {b.name: b.index for b in eight.branches}
    counts = []
    for row, (cx, cy) in zip(rows, centres):
        name = row.split()[1]
        mask = shot.hue_mask(branch_rgb(by_name[name]))
        ys, xs = np.nonzero(mask)
        counts.append(len(xs))
        assert len(xs) > 1000, (row, len(xs))  # the robot in its branch colour, not only the thin target axes
        # the robot of that colour stands over its label (its pixels' median column near the label)
        assert abs(np.median(xs) - cx) < 90 and np.median(ys) < cy, (row, np.median(xs), cx)
    # and nothing else of weight: the 8 hues make up the coloured part of the scene
    x = shot.rgb.astype(float) / 255
    sat = (x.max(-1) - x.min(-1)) / np.maximum(x.max(-1), 1e-9)
    coloured = int(((sat > 0.25) & (x.max(-1) > 0.15) & shot.scene_mask()).sum())
    assert sum(counts) > 0.8 * coloured


def test_empty_result_page_shows_target_and_message(browser, pages):
    shot = render(browser, pages["empty"])
    assert "no solution" in shot.text and pages["none"].message.split()[0] in shot.text
    assert shot.labels == []
    # the target frame's three axes (red, green, blue) are there, and no robot
    for c in (0xE02020, 0x20B020, 0x2040E0):
        assert shot.hue_mask(_hex01(c), tol_deg=10).sum() > 20
    # no robot: the branch hues other than the axes' red and blue are absent, and the coloured
    # part of the scene is the frame's size (one robot alone is over 1000 pixels)
    for k in (1, 2, 3, 4, 6, 7):
        assert shot.hue_mask(branch_rgb(k)).sum() < 100
    x = shot.rgb.astype(float) / 255
    sat = (x.max(-1) - x.min(-1)) / np.maximum(x.max(-1), 1e-9)
    assert ((sat > 0.25) & (x.max(-1) > 0.15) & shot.scene_mask()).sum() < 5000


def test_animation_page_moves(browser, pages):
    duration = float(pages["traj"].t[-1] - pages["traj"].t[0])
    a = render(browser, pages["track"], t=0.0)
    b = render(browser, pages["track"], t=duration)
    assert a.requests[0].startswith("file://") and all(r.startswith("file://") for r in a.requests + b.requests)
    orange_a, orange_b = a.hue_mask(_hex01(KUKA_ORANGE)), b.hue_mask(_hex01(KUKA_ORANGE))
    assert orange_a.sum() > 5000 and orange_b.sum() > 5000  # the arm, in the URDF's orange
    moved = (orange_a ^ orange_b).sum()
    assert moved > 0.05 * orange_a.sum(), moved
    for shot in (a, b):
        assert shot.hue_mask(_hex01(0x18A050), tol_deg=12).sum() > 100  # accuracy points (green spheres)
        assert "desired path" in shot.text and "21 accuracy points" in shot.text
    # the same time twice gives the same picture (the page is deterministic), so the difference is the motion
    a2 = render(browser, pages["track"], t=0.0)
    assert (a2.hue_mask(_hex01(KUKA_ORANGE)) ^ orange_a).sum() < 0.01 * orange_a.sum()


def test_cli_screenshot_helper_renders(chromium, pages, tmp_path):
    from PIL import Image

    png = screenshot(pages["branches"], tmp_path / "b.png", size=SIZE)
    rgb = np.asarray(Image.open(png).convert("RGB"))
    assert rgb.shape == (SIZE[1], SIZE[0], 3)
    shot = Shot(rgb, None, [], [], "")
    for k in range(8):
        assert shot.hue_mask(branch_rgb(k)).sum() > 1000


def test_live_server_page_shows_the_scene(browser, kr16, pages):
    """Server mode end to end: the page served on 127.0.0.1 gets the scene over its websocket."""
    from io import BytesIO

    from PIL import Image

    from kr16kin.viz import Viewer

    with Viewer(kr16, server=True) as v:
        v.show_branches(pages["eight"])
        page = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
        try:
            page.goto(v.url)
            page.wait_for_function(
                "() => { try { return viewer.scene_tree.find(['meshcat', 'robots', 'solution_7', 'visuals'])"
                ".object.children.length > 0; } catch (e) { return false; } }", timeout=30_000)
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            page.wait_for_timeout(300)
            rgb = np.asarray(Image.open(BytesIO(page.screenshot())).convert("RGB"))
        finally:
            page.close()
        pid = v.server.pid
    shot = Shot(rgb, None, [], [], "")
    for k in range(8):
        assert shot.hue_mask(branch_rgb(k)).sum() > 1000, k
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_track_legend_lists_only_what_is_drawn(browser, kr16, pages, tmp_path):
    """Every coloured entry of the track view's legend is visible in the rendered scene."""
    from kr16kin.study.demo import demo_paths
    from kr16kin.viz import Viewer

    path = demo_paths(kr16)["arc"]
    with Viewer(kr16) as v:
        v.play(pages["traj"], desired_path=path.positions(np.linspace(0, 1, 200)),
               points=path.accuracy_points(21)[:, :3, 3])
        rows = [(c, text) for c, text in v.legend_rows if c]
        page = v.save_html(tmp_path / "track.html")
    assert [t.split(" (")[0] for _, t in rows] == ["desired path", "21 accuracy points"]
    shot = render(browser, page, t=0.0)
    for colour, text in rows:
        assert shot.hue_mask(_hex01(int(colour[1:], 16)), tol_deg=10).sum() > 20, text  # visible: the real meshes hide more of the path at t = 0 (50 px seen) than the primitives did
        assert text in shot.text
    assert "TCP" not in shot.text


# ---------------------------------------------------------------- a robot drawn from mesh visuals


def _mesh_visual_urdf(tmp_path: Path) -> tuple[Path, tuple[float, float, float]]:
    """The bundled kinematics and collision elements, the shipped DAE files as <visual> meshes (relative
    paths, no <material>: the DAE's own colours); and link_2's DAE diffuse colour, read from the file."""
    import xml.etree.ElementTree as ET

    from kr16kin.robot import bundled_urdf

    urdf = Path(str(bundled_urdf()))
    dae = urdf.parent / "meshes" / "visual"
    root = ET.parse(urdf).getroot()
    for link in root.iter("link"):
        for el in link.findall("visual"):
            link.remove(el)
        mesh = dae / f"{link.get('name')}.dae"
        if mesh.is_file():
            v = ET.SubElement(link, "visual")
            ET.SubElement(v, "origin", xyz="0 0 0", rpy="0 0 0")
            ET.SubElement(ET.SubElement(v, "geometry"), "mesh", filename=os.path.relpath(mesh, tmp_path))
    for el in root.iter("mesh"):  # the collision meshes, relative to the bundled URDF, found from tmp_path
        if not el.get("filename", "").endswith(".dae"):
            el.set("filename", str(urdf.parent / el.get("filename")))
    out = tmp_path / "arm.urdf"
    out.write_text(ET.tostring(root, encoding="unicode"))
    ns = {"c": "http://www.collada.org/2005/11/COLLADASchema"}
    colour = ET.parse(dae / "link_2.dae").getroot().find(".//c:diffuse/c:color", ns).text.split()
    return out, tuple(float(x) for x in colour[:3])


def _changed(a: Shot, b: Shot) -> np.ndarray:
    """Scene pixels that differ between two shots by more than a faint shade."""
    d = np.abs(a.rgb.astype(int) - b.rgb.astype(int)).sum(-1)
    return (d > 40) & a.scene_mask() & b.scene_mask()


def test_mesh_visuals_are_drawn_and_collision_hulls_toggle(browser, tmp_path):
    from kr16kin import Robot
    from kr16kin.viz import Viewer
    from kr16kin.viz.viewer import HULL_RGBA

    path, orange = _mesh_visual_urdf(tmp_path)
    robot = Robot.from_urdf(path)
    assert all(g.meshPath.endswith(".dae") for g in robot.visual_model().geometryObjects)
    q = np.radians([30.0, -80.0, 95.0, 0.0, 40.0, 0.0])
    with Viewer(robot) as v:
        v.show(q)
        page = v.save_html(tmp_path / "mesh.html")
        v.vis["robots"].delete()  # the same camera, floor and background, no robot
        v.vis["tcp"].delete()
        empty = v.save_html(tmp_path / "empty.html")
    with Viewer(robot, show_collision=True) as v:
        v.show(q)
        hulls = v.save_html(tmp_path / "hulls.html")
    a, e, h = render(browser, page), render(browser, empty), render(browser, hulls)
    # the robot: a large region of pixels unlike the empty scene, standing where the arm is (centre)
    robot_px = _changed(a, e)
    ys, xs = np.nonzero(robot_px)
    assert robot_px.sum() > 15_000, robot_px.sum()
    assert ys.max() - ys.min() > 200 and abs(np.median(xs) - SIZE[0] / 2) < 250
    # drawn from the DAE files with their own materials: link_2's orange is there, not in the empty scene
    assert a.hue_mask(orange, tol_deg=8).sum() > 3000 and e.hue_mask(orange, tol_deg=8).sum() == 0
    # the collision hulls: hidden by default, shown with show_collision=True, and switched on in the page
    green = HULL_RGBA[:3]
    assert a.hue_mask(green, tol_deg=15).sum() < 50
    assert h.hue_mask(green, tol_deg=15).sum() > 5000
    switch_on = 'viewer.set_property(["meshcat", "robots", "robot", "collisions"], "visible", true); viewer.set_dirty()'
    on = render(browser, page, js=switch_on)  # what the controls' "visible" box of that path does
    assert on.hue_mask(green, tol_deg=15).sum() > 5000
    assert e.hue_mask(green, tol_deg=15).sum() == 0


def test_mesh_robot_branches_take_their_colours(browser, tmp_path):
    """A DAE keeps its own materials in meshcat: the branch copies must still show their branch hues."""
    from kr16kin import Robot

    path, _ = _mesh_visual_urdf(tmp_path)
    robot = Robot.from_urdf(path)
    result = robot.ik(from_kuka(*EIGHT))
    shot = render(browser, save_branches_html(robot, result, tmp_path / "branches.html"))
    for k in sorted({b.index for b in result.branches}):
        assert shot.hue_mask(branch_rgb(k)).sum() > 1000, k


# ---------------------------------------------------------------- a planned move, animated (kr16kin plan --html)

PILLAR_TOML = """name = "pillar"
[units]
length = "mm"
angle = "deg"
[[obstacle]]
name = "pillar"
type = "box"
size = [200, 200, 2400]
xyz = [1000, 0, 1200]
"""

_PLACEMENTS = """([names, times]) => {
  const out = [];
  for (const t of times) {
    viewer.animator.seek(t);  // what the page does for #t=...: the animation's clip at time t
    viewer.scene.updateMatrixWorld(true);
    const root = viewer.scene_tree.find(["meshcat", "robots", "robot"]).object.matrixWorld;
    const inv = root.clone();
    if (inv.invert) inv.invert(); else inv.getInverse(root);
    const one = {};
    for (const n of names) {
      const m = viewer.scene_tree.find(["meshcat", "robots", "robot", "visuals", n]).object.matrixWorld;
      one[n] = inv.clone().multiply(m).elements;
    }
    out.push(one);
  }
  return out;
}"""


def _placements(browser, html: Path, times: list[float], names: list[str]) -> list[dict[str, np.ndarray]]:
    """Each visual node's 4x4 placement in the robot's frame, as the page shows it at each animation time."""
    page = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
    try:
        page.goto(html.resolve().as_uri())
        page.wait_for_function("window.kr16kin_ready === true", timeout=30_000)
        got = page.evaluate(_PLACEMENTS, [names, [float(t) for t in times]])
    finally:
        page.close()
    return [{n: np.array(v, dtype=float).reshape(4, 4).T for n, v in one.items()} for one in got]  # column-major


_VISUALS: dict[int, object] = {}


def _fk_placements(robot, q: np.ndarray) -> dict[str, np.ndarray]:
    """Pinocchio's FK placement of every visual geometry at ``q``."""
    import pinocchio as pin

    if id(robot) not in _VISUALS:  # loaded once: the meshes take 0.1 s
        _VISUALS[id(robot)] = robot.visual_model()
    geom = _VISUALS[id(robot)]
    data, gdata = robot.model.createData(), geom.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, geom, gdata)
    return {g.name: gdata.oMg[k].homogeneous for k, g in enumerate(geom.geometryObjects)}


def test_plan_page_plays_the_move_as_fk_says(browser, kr16, tmp_path, capsys):
    """``kr16kin plan --html``: at each waypoint's arrival time (from the CSV) the browser places every link
    where Pinocchio's FK puts it at that waypoint; between two waypoints, on the straight joint segment
    joining them; the links move between times; the tool path is drawn in its colour."""
    import csv

    from kr16kin.cli import main
    from kr16kin.viz.viewer import PLAN_COLOUR

    cell, out, html = tmp_path / "cell.toml", tmp_path / "path.csv", tmp_path / "plan.html"
    cell.write_text(PILLAR_TOML)
    code = main(["plan", "--cell", str(cell), "--start", "-45", "-60", "60", "0", "60", "0", "--goal", "45", "-60",
                 "60", "0", "60", "0", "--out", str(out), "--html", str(html), "--time-limit", "10"])
    assert code == 0, capsys.readouterr().err
    rows = list(csv.DictReader(out.open()))
    P = np.radians([[float(r[f"a{j}_deg"]) for j in range(1, 7)] for r in rows])
    t = np.array([float(r["t_s"]) for r in rows])
    assert len(P) >= 3  # the straight line hits the pillar: at least one waypoint between
    names = [g.name for g in kr16.visual_model().geometryObjects]
    *shown, mid = _placements(browser, html, [*t, 0.5 * (t[0] + t[1])], names)
    for q, got in zip(P, shown):
        want = _fk_placements(kr16, q)
        for n in names:
            np.testing.assert_allclose(got[n], want[n], atol=2e-5, err_msg=n)  # float32 in the page
    moved = max(np.abs(shown[0][n][:3, 3] - shown[-1][n][:3, 3]).max() for n in names)
    assert moved > 0.3  # [m]: the arm swings round the pillar
    # halfway in time along the first segment: a configuration on the segment, strictly inside it
    s = np.linspace(0, 1, 1001)
    err = [max(np.abs(mid[n][:3, 3] - f[n][:3, 3]).max() for n in names)
           for f in (_fk_placements(kr16, P[0] + x * (P[1] - P[0])) for x in s)]
    k = int(np.argmin(err))
    assert err[k] < 2e-3 and 0.05 < s[k] < 0.95, (err[k], s[k])
    shot = render(browser, html, t=float(t[1]))
    assert shot.hue_mask(_hex01(PLAN_COLOUR), tol_deg=10).sum() > 100  # the tool path, drawn
    assert f"tool path ({len(P)} waypoints)" in shot.text and "no collision in pillar" in shot.text
