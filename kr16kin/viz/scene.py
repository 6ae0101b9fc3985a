"""A meshcat scene kept in this process, and its export as one self-contained HTML file.

meshcat's own ``Visualizer.static_html()`` asks its server for the scene it has recorded,
so an export needs a running server. :class:`SceneRecorder` is a drop-in meshcat
"window" (the object a ``meshcat.Visualizer`` sends its commands to) that keeps the same
scene tree as meshcat's ``zmqserver`` (same caching, same replacement rules, see
``meshcat/servers/zmqserver.py``), optionally forwards each command to a live server, and
writes the page itself:

* the viewer script ``meshcat/viewer/dist/main.min.js`` inlined (the page needs no network
  and no server: it works from ``file://``),
* every recorded command decoded *synchronously* (base64 -> bytes -> ``handle_command_bytearray``),
  so that the scene is complete when the page's script ends (meshcat's own export uses
  asynchronous ``fetch`` calls),
* an optional HTML overlay (legend, message) and an animation time: ``initial_time`` at
  export, overridable in the URL as ``page.html#t=1.5``.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Any

import umsgpack

__all__ = ["SceneRecorder", "MESHCAT_COMMANDS"]

#: The commands meshcat's server keeps in its scene tree.
MESHCAT_COMMANDS = ("set_transform", "set_object", "delete", "set_property", "set_animation")


class _Node(dict):
    """One node of the scene tree: its latest object, transform, properties, animation."""

    __slots__ = ("object", "transform", "properties", "animation")

    def __init__(self) -> None:
        super().__init__()
        self.object: bytes | None = None
        self.transform: bytes | None = None
        self.properties: list[bytes] = []
        self.animation: bytes | None = None

    def find(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.setdefault(name, _Node())
        return node

    def walk(self):
        yield self
        for child in self.values():
            yield from child.walk()


def _viewer_js() -> str:
    import meshcat

    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return p.read_text(encoding="utf-8")


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#kr16kin-overlay {{ position: absolute; left: 8px; bottom: 8px; max-width: 45vw; padding: 6px 9px;
  font: 13px/1.35 sans-serif; color: #111; background: rgba(255, 255, 255, 0.85); border-radius: 4px; }}
#kr16kin-overlay .sw {{ display: inline-block; width: 12px; height: 12px; margin-right: 6px;
  vertical-align: -1px; border: 1px solid #333; }}
#kr16kin-overlay .msg {{ font-weight: bold; color: #a00; }}
.kr16kin-label {{ position: absolute; transform: translate(-50%, -50%); font: bold 15px sans-serif; color: #111;
  background: rgba(255, 255, 255, 0.8); border: 1px solid #555; border-radius: 9px; padding: 0 5px;
  pointer-events: none; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
{overlay}
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {commands};
  for (var i = 0; i < commands.length; i++) {{
    var s = atob(commands[i]), b = new Uint8Array(s.length);
    for (var j = 0; j < s.length; j++) b[j] = s.charCodeAt(j);
    viewer.handle_command_bytearray(b);
  }}
  var t = {initial_time};
  var m = /(?:^|[#&])t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (m) t = parseFloat(m[1]);
  var a = viewer.animator;
  if (a.actions.length) {{
    // enable the clip actions without running the clock, then show time t (0 by default)
    a.play();
    a.pause();
    t = Math.max(0, Math.min(a.duration, t === null ? 0 : t));
    a.seek(t);
    a.display_progress(t);
  }}
  // numbered labels: HTML boxes kept over scene nodes (projected with the viewer's camera)
  var labels = {labels}, boxes = [];
  for (var i = 0; i < labels.length; i++) {{
    var d = document.createElement("div");
    d.className = "kr16kin-label";
    d.textContent = labels[i][1];
    document.body.appendChild(d);
    boxes.push(d);
  }}
  function place() {{
    var cam = viewer.camera, el = viewer.renderer.domElement;
    viewer.scene.updateMatrixWorld(true);
    cam.updateMatrixWorld(true);
    var V = cam.matrixWorldInverse.elements, P = cam.projectionMatrix.elements;
    for (var i = 0; i < labels.length; i++) {{
      var w = viewer.scene_tree.find(labels[i][0]).object.matrixWorld.elements;
      var x = w[12], y = w[13], z = w[14], v = [0, 0, 0, 0], c = [0, 0, 0, 0];
      for (var r = 0; r < 4; r++) v[r] = V[r] * x + V[4 + r] * y + V[8 + r] * z + V[12 + r];
      for (var r = 0; r < 4; r++) c[r] = P[r] * v[0] + P[4 + r] * v[1] + P[8 + r] * v[2] + P[12 + r] * v[3];
      var box = boxes[i];
      if (c[3] <= 0) {{ box.style.display = "none"; continue; }}
      box.style.display = "";
      box.style.left = ((c[0] / c[3] + 1) / 2 * el.clientWidth) + "px";
      box.style.top = ((1 - c[1] / c[3]) / 2 * el.clientHeight) + "px";
    }}
    window.requestAnimationFrame(place);
  }}
  if (labels.length) place();
  window.kr16kin_ready = true;
}})();
</script>
</body>
</html>
"""


class SceneRecorder:
    """A meshcat window that records the scene tree (and forwards to a live server if given).

    Args:
        forward_to: a ``meshcat.visualizer.ViewerWindow`` connected to a running server, or
            ``None`` for an offline scene.
    """

    def __init__(self, forward_to: Any = None) -> None:
        self.tree = _Node()
        self.forward_to = forward_to
        self.web_url = getattr(forward_to, "web_url", None)

    # -- the window protocol used by meshcat.Visualizer ------------------------------------

    def send(self, command: Any) -> None:
        """Record one meshcat command (and forward it to the live server, if any)."""
        data = command.lower()
        kind = data["type"]
        if kind in MESHCAT_COMMANDS:
            self._record(kind, [p for p in data["path"].split("/") if p], umsgpack.packb(data))
        if self.forward_to is not None:
            self.forward_to.send(command)

    def _record(self, kind: str, path: list[str], blob: bytes) -> None:
        if kind == "delete":
            if not path:
                self.tree = _Node()
            else:
                self.tree.find(path[:-1]).pop(path[-1], None)
            return
        node = self.tree.find(path)
        if kind == "set_transform":
            node.transform = blob
        elif kind == "set_object":
            node.object = blob
            node.properties = []
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob

    def open(self) -> None:
        if self.forward_to is not None:
            self.forward_to.open()

    # -- export ---------------------------------------------------------------------------

    def commands(self) -> list[bytes]:
        """The recorded commands in replay order (per node: object, properties, transform, animation)."""
        out: list[bytes] = []
        for node in self.tree.walk():
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def static_html(self, *, title: str = "kr16kin", overlay_html: str = "",
                    initial_time: float | None = None, labels: list[tuple[list[str], str]] = ()) -> str:
        """The scene as one self-contained HTML page (no server, no network needed).

        ``labels``: ``(scene path, text)`` pairs, each drawn as a small HTML box kept over
        the origin of that scene node (e.g. ``(["meshcat", "labels", "l0"], "1")``).
        """
        cmds = [base64.b64encode(c).decode("ascii") for c in self.commands()]
        overlay = f'<div id="kr16kin-overlay">{overlay_html}</div>' if overlay_html else ""
        return _PAGE.format(title=html.escape(title), overlay=overlay, viewer_js=_viewer_js(),
                            commands=json.dumps(cmds), labels=json.dumps([[list(p), str(t)] for p, t in labels]).replace("</", "<\\/"),
                            initial_time="null" if initial_time is None else repr(float(initial_time)))

    def save_html(self, path: str | os.PathLike, **kwargs: Any) -> Path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.static_html(**kwargs), encoding="utf-8")
        return p
