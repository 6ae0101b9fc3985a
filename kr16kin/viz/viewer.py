"""The meshcat view of a robot: one pose, every IK branch, an animated trajectory.

A thin layer over Pinocchio's :class:`pinocchio.visualize.MeshcatVisualizer`, which loads
the robot's visual model, whatever its URDF holds, into a meshcat scene: primitives, or meshes
(DAE with their own materials, OBJ, STL; ``package://``, ``file://`` and relative paths found
through :attr:`Robot.package_dirs`), in the URDF material colours where it names one. One
``MeshcatVisualizer`` per robot copy, each under its own node ``robots/<name>``, with two
children: ``visuals`` and ``collisions``. ``collisions`` holds the collision geometry as the
checks see it (each mesh as its convex hull, primitives as they are), translucent green; it is
hidden unless ``show_collision=True``, and can be switched in the page's controls ("Open
Controls", ``meshcat/robots/<name>/collisions``, "visible").

* ``Viewer(robot)`` builds the scene offline (in this process, nothing is started);
  ``Viewer(robot, server=True)`` also mirrors it live to a meshcat server bound to
  ``127.0.0.1`` (:class:`kr16kin.viz.server.MeshcatServer`), stopped by :meth:`Viewer.close`.
* :meth:`Viewer.show_branches` draws every solution of an :class:`kr16kin.ik.IKResult` as
  its own semi-transparent robot, coloured by :attr:`Branch.index` (see
  :mod:`kr16kin.viz.style`), the target frame as red/green/blue x/y/z arrows, and a legend
  (branch name, KUKA S/T, limit/singularity flags) as an HTML overlay of the exported
  page, with a number over each robot; solutions that differ only by A4/A6 windings are one
  posture and drawn once (their T values listed), unless ``all_windings=True``.
* :meth:`Viewer.play` animates the robot along a trajectory (``t`` [s], ``q`` [rad]); the
  desired path is drawn as a line (and a thin tube), accuracy points as spheres.
* :meth:`Viewer.show_plan` animates a planned move (:func:`kr16kin.plan.plan`, timed or not) in the
  cell, the tool's path drawn as a line (:mod:`kr16kin.viz.animation`).
* :meth:`Viewer.save_html` writes one self-contained page (works from ``file://``; the
  animation time can be given at export or in the URL, ``page.html#t=1.5``).

Frames: everything is drawn in the URDF's world frame; targets and paths, given in the
robot's base frame like every pose in kr16kin, are mapped through the base placement.
The camera orbits ``look_at`` (meshcat 0.3.2 orbits the origin, so the scene root
``/meshcat`` is shifted by ``-look_at``).
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Literal

import coal
import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pinocchio.visualize import MeshcatVisualizer

from ..cell.collision import first_collision_along
from ..errors import InputError, check_flag
from ..ik.registry import with_collisions
from ..joints import check_q
from ..poses import to_kuka
from ..robot import Robot
from .obstacles import COLLISION_RGB, NEAR, colliding_links, draw_scene, near_obstacles
from .scene import SceneRecorder
from .server import MeshcatServer
from .style import (BACKGROUND_BOTTOM, BACKGROUND_TOP, GRID_VIEW, TARGET_VIEW, TRACK_VIEW, branch_hex, branch_rgb,
                    camera_for, fit_camera, grid_offsets, legend_html, posture_groups)
from .animation import animate, plan_motion, polyline
from .hulls import HULL_RGBA, collision_hulls
from .trajectory import as_path_points, as_trajectory, sample_frames

__all__ = ["Viewer", "Layout"]

Layout = Literal["grid", "overlay"]

BRANCH_OPACITY = 0.55
COLLISION_HEX = "#73000d"  # kr16kin.viz.obstacles.COLLISION_RGB
TARGET_AXIS_M = 0.18  # length of the drawn target axes [m]
PATH_COLOUR = 0x1060D0  # the desired path (tube) of a track view
POINT_COLOUR = 0x18A050  # the accuracy points (spheres) of a track view
PLAN_COLOUR = 0xC02890  # the tool path and waypoints of a planned move


class Viewer:
    """A meshcat scene of ``robot``, offline (default) or mirrored to a local server.

    Args:
        robot: the arm.
        server: start a meshcat server on ``127.0.0.1`` and mirror the scene to it
            (``viewer.url`` is the page to open); ``False`` builds the scene for export only.
        look_at, camera: world points [m] the camera orbits and stands at (default: framed
            from the arm's size at q = 0).
        scene: a :class:`kr16kin.cell.scene.Scene` drawn in every view (translucent grey); links in
            contact with it or with the robot itself are drawn red (:mod:`kr16kin.viz.obstacles`).
        show_collision: draw the collision geometry (convex hulls of meshes) over the visual
            one; either way it is in the page, switchable in its controls.

    Raises:
        ViewerServerError: ``server=True`` and the server does not start on loopback.
        URDFError: a visual mesh cannot be loaded; or ``show_collision=True`` and the collision
            geometry cannot be loaded.
        CollisionGeometryError: ``show_collision=True`` and the URDF has no collision geometry.
    """

    def __init__(self, robot: Robot, *, server: bool = False, look_at: ArrayLike | None = None,
                 camera: ArrayLike | None = None, scene: Any = None, show_collision: bool = False) -> None:
        self.robot = robot
        self.show_collision = check_flag(show_collision, "show_collision")
        self._hulls = collision_hulls(robot, required=self.show_collision)
        self.scene = scene
        self.server = MeshcatServer().start() if server else None
        self._recorder = SceneRecorder(forward_to=self.server)
        self.vis = meshcat.Visualizer(window=self._recorder)
        self._geom = robot.visual_model()
        self._data = robot.model.createData()
        self._T_world_base = robot.T_world_base
        size = float(np.linalg.norm(robot.fk(np.zeros(robot.dof))[:3, 3]))
        la, cam = camera_for(size)
        self.look_at = la if look_at is None else np.asarray(look_at, dtype=float)
        self.camera = cam if camera is None else np.asarray(camera, dtype=float)
        self._user_camera = look_at is not None or camera is not None
        self._size = size
        self._title = robot.name
        self._overlay = ""
        self.legend_rows: list[tuple[str, str]] = []  # (colour, text) of the legend of play()
        self._initial_time: float | None = None
        self.clear()

    # ---------------------------------------------------------------- scene

    @property
    def url(self) -> str | None:
        """The live page (server mode), else ``None``."""
        return None if self.server is None else self.server.web_url

    def clear(self, *, look_at: ArrayLike | None = None, camera: ArrayLike | None = None,
              floor_centre: ArrayLike = (0.0, 0.0), floor_half: ArrayLike | None = None) -> None:
        """Empty the scene: background, camera and floor only (camera and floor overridable)."""
        v = self.vis
        look_at = self.look_at if look_at is None or self._user_camera else np.asarray(look_at, dtype=float)
        camera = self.camera if camera is None or self._user_camera else np.asarray(camera, dtype=float)
        v["/"].delete()
        v["/Grid"].set_property("visible", False)
        v["/Axes"].set_property("visible", False)
        v["/Background"].set_property("top_color", list(BACKGROUND_TOP))
        v["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
        c = camera - look_at
        v["/Cameras/default/rotated/<object>"].set_property("position", [float(c[0]), float(c[2]), float(-c[1])])
        v.set_transform(tf.translation_matrix(-look_at))
        self._floor(np.asarray(floor_centre, dtype=float), floor_half)
        self._overlay, self._initial_time, self._robots, self._labels = "", None, [], []

    def _floor(self, centre: NDArray[np.float64], half: ArrayLike | None) -> None:
        """A floor grid of 0.25 m squares around ``centre`` (x, y) [m], half-extents ``half`` (x, y)."""
        hx, hy = np.broadcast_to(np.ceil(2.4 * self._size) / 2 if half is None else np.asarray(half, float), (2,))
        xs = np.arange(-hx, hx + 1e-9, 0.25) + centre[0]
        ys = np.arange(-hy, hy + 1e-9, 0.25) + centre[1]
        segs = []
        for x in xs:
            segs += [[x, ys[0], 0.0], [x, ys[-1], 0.0]]
        for y in ys:
            segs += [[xs[0], y, 0.0], [xs[-1], y, 0.0]]
        pts = np.array(segs, dtype=np.float32).T
        self.vis["floor"].set_object(mg.LineSegments(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=0xb0b4ba)))

    def _robot(self, name: str, rgba: tuple[float, float, float, float] | None = None,
               offset: ArrayLike = (0.0, 0.0, 0.0), highlight: set[str] | frozenset[str] = frozenset()) -> Any:
        """Load one copy of the robot under ``robots/<name>``; ``rgba`` overrides the URDF colours,
        the links named in ``highlight`` (in contact) are drawn red."""
        geom = copy.deepcopy(self._geom)
        for g in geom.geometryObjects:
            red = self.robot.model.frames[g.parentFrame].name in highlight
            if not red and rgba is None:
                continue
            g.meshColor = np.array([*COLLISION_RGB, 1.0] if red else rgba, dtype=float)
            g.overrideMaterial = True
            if g.meshPath.lower().endswith(".dae") and isinstance(g.geometry, coal.BVHModelBase):
                # meshcat's DAE loader keeps the file's own materials: draw the mesh's triangles
                # (as loaded, already scaled) in the colour instead
                g.meshPath, g.meshScale = "", np.ones(3)
        hulls = copy.deepcopy(self._hulls) if self._hulls is not None else None
        viz = MeshcatVisualizer(self.robot.model, hulls, geom, data=self.robot.model.createData())
        viz.initViewer(viewer=self.vis)
        viz.loadViewerModel(rootNodeName=f"robots/{name}", collision_color=list(HULL_RGBA))
        if hulls is not None:
            viz.display_collisions = True  # placed with the visuals by display(), shown or not:
            self.vis[f"robots/{name}/collisions"].set_property("visible", self.show_collision)
        if np.any(np.asarray(offset) != 0):
            self.vis[f"robots/{name}"].set_transform(tf.translation_matrix(offset))
        self._robots.append(viz)
        return viz

    def _frame(self, name: str, T_base: NDArray[np.float64], length: float = TARGET_AXIS_M,
               offset: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """Draw a frame (x red, y green, z blue arrows as thin cylinders) at the base-frame pose ``T_base``."""
        node = self.vis[name]
        r = 0.012 * length / TARGET_AXIS_M
        # meshcat cylinders lie along their y axis: rotate y onto x and onto z.
        to_axis = {0: tf.rotation_matrix(-np.pi / 2, [0, 0, 1]), 1: np.eye(4), 2: tf.rotation_matrix(np.pi / 2, [1, 0, 0])}
        for i, colour in enumerate((0xe02020, 0x20b020, 0x2040e0)):
            shift = tf.translation_matrix([length / 2 if k == i else 0.0 for k in range(3)])
            node[f"axis{i}"].set_object(mg.Cylinder(length, r), mg.MeshLambertMaterial(color=colour))
            node[f"axis{i}"].set_transform(shift @ to_axis[i])
        node["origin"].set_object(mg.Sphere(1.8 * r), mg.MeshLambertMaterial(color=0x202020))
        node.set_transform(tf.translation_matrix(offset) @ self._T_world_base @ T_base)

    def _world(self, P: ArrayLike, offset: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """Base-frame points ``(K, 3)`` in the world frame (plus ``offset``)."""
        W = self._T_world_base
        return (W[:3, :3] @ np.asarray(P, dtype=float).reshape(-1, 3).T).T + W[:3, 3] + np.asarray(offset, float)

    def _arm_points(self, Q: ArrayLike, offset: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
        """World points spanning the arm at each configuration of ``Q``: base, joint origins, flange."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        P = [np.vstack([np.zeros((1, 3)), self.robot.joint_origins(q), self.robot.fk(q)[:3, 3]]) for q in Q]
        return self._world(np.vstack(P), offset)

    def _clear_framing(self, points: NDArray[np.float64], direction: ArrayLike, **fit: Any) -> None:
        """:meth:`clear` with the camera fitted to ``points`` (world, padded) seen from ``direction``."""
        pad = 0.15 * self._size
        box = np.vstack([points.min(0) - pad, points.max(0) + pad])
        box[0, 2] = min(box[0, 2], 0.0)
        corners = np.array([[x, y, z] for x in box[:, 0] for y in box[:, 1] for z in box[:, 2]])
        look_at, camera = fit_camera(corners, direction, **fit)
        half = 0.5 * (box[1, :2] - box[0, :2]) + 0.5 * self._size
        self.clear(look_at=look_at, camera=camera, floor_centre=0.5 * (box[0, :2] + box[1, :2]), floor_half=half)

    # ---------------------------------------------------------------- views

    def show(self, q: ArrayLike) -> None:
        """One opaque robot (URDF colours) at ``q`` [rad], ``(6,)``.

        Raises:
            InputError: ``q`` of the wrong shape or not finite.
        """
        qv = check_q(q, self.robot.dof)
        if qv.ndim != 1:
            raise InputError(f"q must have shape ({self.robot.dof},), got {qv.shape}")
        self._clear_framing(self._arm_points(qv), self.camera - self.look_at, fill=(0.8, 0.8), lift=0.1)
        hits = self.robot.collisions(qv, self.scene) if self.scene is not None else []
        self._draw_scene()
        self._robot("robot", highlight=colliding_links(hits, self._links)).display(qv)
        T = self.robot.fk(qv)
        self._frame("tcp", T, 0.6 * TARGET_AXIS_M)
        rows = [("", "q [deg] " + " ".join(f"{x:.1f}" for x in np.degrees(qv)))]
        rows += [(COLLISION_HEX, f"collision: {a} vs {b}") for a, b in hits]
        self._overlay = legend_html(self.robot.name, rows)

    def show_branches(self, ik_result: Any, *, layout: Layout = "grid", opacity: float = BRANCH_OPACITY,
                      all_windings: bool = False) -> None:
        """Every solution of ``ik_result`` as its own semi-transparent robot, coloured by branch.

        Solutions that differ only by full turns of a joint (A4/A6 windings: the same posture,
        another KUKA T) look identical, so by default one robot is drawn per posture and the
        legend lists the other windings' T; ``all_windings=True`` draws every solution.
        ``layout="grid"`` puts the robots side by side (up to 4 per row, numbered in the
        scene and in the legend, back row first), each with its own copy of the target
        frame; ``"overlay"`` draws them all on the one base. An empty result shows the target
        frame alone with the result's message (no exception).

        Args:
            ik_result: an :class:`kr16kin.ik.IKResult` (``solutions``, ``branches``, ``target``, ``message``).
            layout: ``"grid"`` or ``"overlay"``.
            opacity: of each robot copy, in (0, 1].
            all_windings: draw every solution, not one per posture.

        Raises:
            InputError: solutions of the wrong dof, branches not matching them, an unknown
                layout, or ``opacity`` outside (0, 1].
        """
        if layout not in ("grid", "overlay"):
            raise InputError(f"layout must be 'grid' or 'overlay', got {layout!r}")
        if not 0.0 < float(opacity) <= 1.0:
            raise InputError(f"opacity must be in (0, 1], got {opacity}")
        Q = np.asarray(ik_result.solutions, dtype=float)
        Q = Q.reshape(0, self.robot.dof) if Q.size == 0 else Q
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof:
            raise InputError(f"ik_result.solutions must have shape (K, {self.robot.dof}), got {Q.shape}")
        branches = list(ik_result.branches)
        if len(branches) != len(Q):
            raise InputError(f"ik_result has {len(Q)} solutions but {len(branches)} branches")
        target = np.asarray(ik_result.target, dtype=float)
        within = np.asarray(getattr(ik_result, "within_limits", np.ones(len(Q), bool)), dtype=bool)
        singular = np.asarray(getattr(ik_result, "singular", np.zeros(len(Q), bool)), dtype=bool)
        collisions = getattr(ik_result, "collisions", None)
        if collisions is None and self.scene is not None:
            collisions = with_collisions(self.robot, ik_result, self.scene).collisions
        collisions = collisions if collisions is not None else (None,) * len(Q)
        groups = [[i] for i in range(len(Q))] if all_windings else posture_groups(Q, within)
        n = len(groups)
        offsets = grid_offsets(n, self._size) if layout == "grid" and n > 1 else np.zeros((max(n, 1), 3))
        # frame every drawn robot and target frame
        tgt = self._world(target[:3, 3])
        pts = [tgt] + [np.vstack([self._arm_points(Q[g[0]], offsets[k]), tgt + offsets[k]]) for k, g in enumerate(groups)]
        view = GRID_VIEW if layout == "grid" and n > 1 else TARGET_VIEW if n == 0 else self.camera - self.look_at
        self._clear_framing(np.vstack(pts), view, **({} if n > 1 else {"fill": (0.8, 0.8), "lift": 0.1}))
        rows, labels = [], []
        grid = layout == "grid" and n > 1
        near = near_obstacles(self.robot, Q[[g[0] for g in groups]], self.scene) if grid and self.scene else None
        for k, g in enumerate(groups):
            i = g[0]
            br = branches[i]
            rgb = branch_rgb(br.index)
            self._robot(f"solution_{k}", (*rgb, float(opacity)), offsets[k],
                        colliding_links([collisions[i]], self._links)).display(Q[i])
            if layout == "grid" or k == 0:
                self._frame(f"target_{k}", target, offset=offsets[k])
                self._draw_scene(f"scene_{k}", offsets[k], near[k] if near else None)
            flags = ("" if within[i] else "  outside limits") + ("  singular" if singular[i] else "")
            flags += f"  collision: {collisions[i][0]} vs {collisions[i][1]}" if collisions[i] else ""
            more = [branches[j].turn for j in g[1:]]
            extra = f"  (+{len(more)} winding{'s' if len(more) > 1 else ''}: T={','.join(map(str, more))})" if more else ""
            num = f"{k + 1}. " if layout == "grid" and n > 1 else ""
            rows.append((branch_hex(br.index), f"{num}{br.name}  S={br.status} T={br.turn}{extra}{flags}"))
            if num:
                base = self._world([0.0, -0.32 * self._size, 0.0], offsets[k])[0]
                labels.append((f"labels/l{k}", str(k + 1), base))
        for path, _, where in labels:
            self.vis[path].set_transform(tf.translation_matrix(where))
        if n == 0:
            self._frame("target_0", target)
            self._draw_scene()
        k = np.round(to_kuka(target), 1) + 0.0  # no -0.0
        where = (f"target X {k[0]:.1f} Y {k[1]:.1f} Z {k[2]:.1f} mm, A {k[3]:.1f} B {k[4]:.1f} C {k[5]:.1f} deg")
        message = "" if n else f"no solution: {ik_result.message or 'empty IK result'}"
        if near is not None:
            rows.append(("", f"{self.scene.name}: obstacles within {NEAR * 1000:.0f} mm of each posture "
                             "(--layout overlay: the whole cell)"))
        sols = f"{len(Q)} IK solution{'s' if len(Q) != 1 else ''}"
        self._title = f"{self.robot.name}: {sols}" + (f", {n} postures" if n != len(Q) else "")
        self._overlay = legend_html(self._title, [("", where)] + rows, message)
        self._labels = [(path.split("/"), text) for path, text, _ in labels]

    def play(self, trajectory: Any, desired_path: ArrayLike | None = None, points: ArrayLike | None = None, *,
             times: ArrayLike | None = None, initial_time: float | None = None, max_frames: int = 400,
             loop: bool = True, label: str = "") -> None:
        """Animate the robot (URDF colours) along ``trajectory``.

        Args:
            trajectory: an object with ``t`` ``(M,)`` [s] and ``q`` ``(M, 6)`` [rad], or a
                ``(M, 6)`` array with ``times``.
            desired_path: ``(K, 3)`` [m, base frame], drawn as a line.
            points: ``(P, 3)`` [m, base frame] accuracy points, drawn as spheres.
            times: ``(M,)`` [s] when ``trajectory`` is an array.
            initial_time: the time [s] shown when the exported page opens (default 0, paused).
            max_frames: key frames kept (evenly spaced samples, first and last always kept).
            loop: the live/browser animation repeats (otherwise it plays once).
            label: a line for the legend (e.g. which branch and path).

        Raises:
            InputError: wrong dof or shapes, NaN, times not increasing, ``initial_time`` out of range.
        """
        t, Q = as_trajectory(trajectory, self.robot.dof, times)
        path = as_path_points(desired_path, "desired_path")
        pts = as_path_points(points, "points")
        if initial_time is not None and not t[0] <= float(initial_time) <= t[-1]:
            raise InputError(f"initial_time = {initial_time} s is outside the trajectory [{t[0]:g}, {t[-1]:g}] s")
        seen = [self._arm_points(Q[sample_frames(len(t), 12)])]
        seen += [self._world(x) for x in (path, pts) if x is not None]
        hit = self._animated(t, Q, np.vstack(seen), max_frames, loop)
        if path is not None:
            self._polyline("desired_path", path, PATH_COLOUR)
        if pts is not None:
            self._spheres("points", pts, POINT_COLOUR)
        self._initial_time = None if initial_time is None else float(initial_time) - float(t[0])
        self._title = f"{self.robot.name}: trajectory of {len(t)} samples over {t[-1] - t[0]:.3g} s"
        # The legend lists what the scene draws, nothing else (a TCP trace would lie under the
        # desired path, micrometres away, and could not be seen).
        rows = [("", label)] if label else []
        if path is not None:
            rows.append((f"#{PATH_COLOUR:06x}", f"desired path ({len(path)} points)"))
        if pts is not None:
            rows.append((f"#{POINT_COLOUR:06x}", f"{len(pts)} accuracy points"))
        if self.scene is not None:
            rows.append((COLLISION_HEX, str(hit)) if hit else ("", f"no collision in {self.scene.name} ({len(t)} samples)"))
        self.legend_rows = rows
        self._overlay = legend_html(self._title, rows)

    def show_plan(self, plan: Any, *, times: ArrayLike | None = None, scene: Any = None, label: str = "",
                  initial_time: float | None = None, max_frames: int = 400, loop: bool = True) -> None:
        """Animate the robot along a planned path in the cell, the tool's path drawn as a line.

        The arm moves along the plan's straight joint segments (:func:`kr16kin.viz.animation.plan_motion`);
        the TCP's path (FK of every sample) is drawn as a line, its waypoints as spheres; the legend says
        the waypoints, the duration and, with a scene, the first colliding sample or that none collides.

        Args:
            plan: a :class:`kr16kin.plan.PlanResult`, its ``(N, 6)`` waypoints [rad], a timed
                :class:`kr16kin.motion.segments.SegmentedTrajectory` (``robot.plan`` then ``time_segments``),
                or samples (``t`` [s], ``q`` [rad]) of a timed motion (such as the demo's cycle).
            times: ``(N,)`` arrival times [s] at the waypoints (default: every segment at the joint
                velocity limits); not with a timed trajectory.
            scene: the cell (default: the viewer's ``scene``); it becomes the viewer's scene.
            label, initial_time, max_frames, loop: as for :meth:`play`.

        Raises:
            InputError: a plan that is not ok (with its reason), malformed waypoints or times,
                ``initial_time`` out of range.
        """
        m = plan_motion(self.robot, plan, times, max_frames)
        if initial_time is not None and not 0.0 <= float(initial_time) <= m.t[-1]:
            raise InputError(f"initial_time = {initial_time} s is outside the plan [0, {m.t[-1]:g}] s")
        self.scene = self.scene if scene is None else scene
        tcp = self.robot.fk_batch(m.q)[:, :3, 3]
        seen = np.vstack([self._arm_points(m.q[sample_frames(len(m.t), 12)]), self._world(tcp)])
        hit = self._animated(m.t, m.q, seen, max_frames + len(m.t_knots), loop)
        self._polyline("tool_path", tcp, PLAN_COLOUR)
        if len(m.waypoints):
            self._spheres("waypoints", self.robot.fk_batch(m.waypoints)[:, :3, 3], PLAN_COLOUR)
        self._initial_time = None if initial_time is None else float(initial_time)
        how = "timed" if m.timed or times is not None else "at the joint velocity limits"
        n = f"{len(m.waypoints)} waypoints" if len(m.waypoints) else f"{len(m.t)} samples"
        self._title = f"{self.robot.name}: planned motion, {n}, {m.t[-1]:.3g} s ({how})"
        rows = ([("", label)] if label else []) + [(f"#{PLAN_COLOUR:06x}", f"tool path ({n})")]
        if self.scene is not None:
            rows.append((COLLISION_HEX, str(hit)) if hit else ("", f"no collision in {self.scene.name} ({len(m.t)} samples)"))
        self.legend_rows = rows
        self._overlay = legend_html(self._title, rows)

    @property
    def _links(self) -> set[str]:
        return {f.name for f in self.robot.model.frames}

    def _draw_scene(self, node: str = "scene", offset: ArrayLike = (0.0, 0.0, 0.0), scene: Any = None) -> None:
        """The scene's obstacles (if any; or those of ``scene``) under ``node``, shifted by ``offset``."""
        if self.scene is not None:
            draw_scene(self.vis, scene or self.scene, self._T_world_base, prefix=node, offset=offset)

    def _polyline(self, name: str, path: NDArray[np.float64], colour: int) -> None:
        """A base-frame path as a 1-px line plus a thin tube (:func:`kr16kin.viz.animation.polyline`)."""
        polyline(self.vis[name], self._world(path), colour, 0.0045 * max(self._size, 0.3) / 1.5)

    def _spheres(self, name: str, P: NDArray[np.float64], colour: int) -> None:
        """Small spheres at the base-frame points ``P``."""
        r = 0.0075 * max(self._size, 0.3) / 1.5
        for i, p in enumerate(P):
            node = self.vis[f"{name}/p{i}"]
            node.set_object(mg.Sphere(r), mg.MeshLambertMaterial(color=colour))
            node.set_transform(self._T_world_base @ tf.translation_matrix(p))

    def _animated(self, t: NDArray[np.float64], Q: NDArray[np.float64], seen: NDArray[np.float64],
                  max_frames: int, loop: bool) -> Any:
        """The scene framed on ``seen`` (world points), the robot animated along ``(t, Q)`` and, with a
        scene, its first colliding sample as a red-linked ghost (returned, or None)."""
        self._clear_framing(seen, TRACK_VIEW, fill=(0.8, 0.8), lift=0.12)
        viz = self._robot("robot")
        viz.display(Q[0])
        self._draw_scene()
        hit = None
        if self.scene is not None:
            hit = first_collision_along(self.robot, t, Q, self.scene)
            if hit is not None:
                self._robot("first_collision", (0.85, 0.85, 0.85, 0.5), highlight=colliding_links(
                    [hit.pair], self._links)).display(Q[hit.index])
        animate(self.vis, viz, t, Q, sample_frames(len(t), max_frames), loop=loop)
        return hit

    # ---------------------------------------------------------------- export, lifetime

    def static_html(self, *, initial_time: float | None = None) -> str:
        """The current scene as one self-contained HTML page."""
        t = self._initial_time if initial_time is None else float(initial_time)
        labels = [(["meshcat", *path], text) for path, text in self._labels]
        return self._recorder.static_html(title=self._title, overlay_html=self._overlay, initial_time=t, labels=labels)

    def save_html(self, path: str | os.PathLike, *, initial_time: float | None = None) -> Path:
        """Write :meth:`static_html` to ``path`` (one file; works from ``file://``, no server, no network).

        Args:
            initial_time: animation time [s] from the trajectory's start shown when the page
                opens (default: as given to :meth:`play`, else 0); the URL ``#t=...`` overrides it.
        """
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.static_html(initial_time=initial_time), encoding="utf-8")
        return p

    def close(self) -> None:
        """Stop the server (server mode); the offline scene stays exportable."""
        if self.server is not None:
            self.server.stop()
            self._recorder.forward_to = None

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
