"""A meshcat server process owned by this process: loopback only, stopped cleanly.

``meshcat.Visualizer()`` spawns ``python -m meshcat.servers.zmqserver`` and kills it only at
interpreter exit (a killed parent leaves it running). :class:`MeshcatServer` starts
meshcat's server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``) itself, so that it can
be stopped on demand:

* loopback only: meshcat binds its ZeroMQ socket to ``127.0.0.1`` but its web server
  (tornado's ``Application.listen(port)``) to every interface, although it announces
  ``http://127.0.0.1:...``; the child started here binds the web server to ``127.0.0.1``
  too (:data:`SERVE_LOOPBACK`), and :meth:`MeshcatServer.start` checks that both
  announced URLs are on loopback and stops the server otherwise;
* the child lives exactly as long as this process, whichever thread started it: its stdin
  is a pipe whose only write end this process holds (close-on-exec, so no other child
  inherits it); a thread of the child exits it when that pipe reaches end of file, which
  the kernel causes when this process ends for any reason, SIGKILL included. (Linux's
  ``PR_SET_PDEATHSIG``, used before, fires when the *thread* that started the child ends:
  a viewer started from a worker thread lost its server when that thread finished.);
* :meth:`MeshcatServer.stop` closes the client socket, terminates the child and waits
  for it (SIGKILL after a timeout). The client socket has send/receive timeouts, so a
  dead server gives an error instead of a hang.
"""

from __future__ import annotations

import atexit
import os
import selectors
import subprocess
import sys
import time
import webbrowser
from typing import Any
from urllib.parse import urlparse

import umsgpack
import zmq

from ..errors import ViewerServerError

__all__ = ["MeshcatServer", "ViewerServerError"]

LOOPBACK = ("127.0.0.1", "localhost", "::1")

#: The child's program: meshcat's server with its web server bound to 127.0.0.1.
SERVE_LOOPBACK = """
import os
import threading

from meshcat.servers import zmqserver


def _exit_with_parent():  # stdin is a pipe held open by the parent process only
    try:
        while os.read(0, 4096):
            pass
    except OSError:
        pass
    os._exit(0)


threading.Thread(target=_exit_with_parent, daemon=True).start()

class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kw: listen(port, address="127.0.0.1", **kw)
        return app

bridge = LoopbackBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""




class MeshcatServer:
    """meshcat's server as a child process bound to 127.0.0.1 (:data:`SERVE_LOOPBACK`), with a client socket.

    Use as a context manager or call :meth:`start` / :meth:`stop`.

    Attributes:
        zmq_url: e.g. ``tcp://127.0.0.1:6000``; ``web_url``: e.g. ``http://127.0.0.1:7000/static/``.
        process: the ``subprocess.Popen`` of the server (``None`` when stopped).
    """

    def __init__(self, *, timeout_s: float = 20.0) -> None:
        self.timeout_s = timeout_s
        self.process: subprocess.Popen | None = None
        self.zmq_url: str | None = None
        self.web_url: str | None = None
        self._socket: Any = None

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def start(self) -> MeshcatServer:
        """Start the server and connect to it.

        Raises:
            ViewerServerError: the server exited, did not announce its URLs within
                ``timeout_s``, or announced a non-loopback address.
        """
        if self.process is not None:
            return self
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-c", SERVE_LOOPBACK],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.PIPE, bufsize=0,
            close_fds=True, env=dict(os.environ),
        )
        atexit.register(self.stop)
        try:
            urls = self._read_urls()
            self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
            for url in (self.zmq_url, self.web_url):
                host = urlparse(url).hostname
                if host not in LOOPBACK:
                    raise ViewerServerError(f"meshcat server announced {url}: expected a loopback address")
            self._connect()
        except BaseException:
            self.stop()
            raise
        return self

    def _read_urls(self) -> dict[str, str]:
        assert self.process is not None and self.process.stdout is not None  # unbuffered: select sees every line
        urls: dict[str, str] = {}
        sel = selectors.DefaultSelector()
        sel.register(self.process.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + self.timeout_s
        try:
            while len(urls) < 2:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise ViewerServerError(f"meshcat server did not announce its URLs within {self.timeout_s:g} s")
                if not sel.select(timeout=left):
                    continue
                line = self.process.stdout.readline().decode("utf-8", "replace").strip()
                if not line and self.process.poll() is not None:
                    raise ViewerServerError(f"meshcat server exited with code {self.process.returncode}")
                for key in ("zmq_url", "web_url"):
                    if line.startswith(key + "="):
                        urls[key] = line[len(key) + 1:]
        finally:
            sel.close()
        return urls

    def _connect(self) -> None:
        ctx = zmq.Context.instance()
        sock = ctx.socket(zmq.REQ)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RCVTIMEO, int(self.timeout_s * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(self.timeout_s * 1000))
        sock.connect(self.zmq_url)
        self._socket = sock

    # -- the meshcat window protocol -----------------------------------------------------

    def send(self, command: Any) -> None:
        """Send one meshcat command and wait for the server's acknowledgement.

        Raises:
            ViewerServerError: not started, or no answer within ``timeout_s``.
        """
        if self._socket is None:
            raise ViewerServerError("meshcat server is not running (call start() first)")
        data = command.lower()
        try:
            self._socket.send_multipart([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
            self._socket.recv()
        except zmq.Again:
            raise ViewerServerError(f"meshcat server at {self.zmq_url} did not answer within "
                                    f"{self.timeout_s:g} s") from None

    def open(self) -> None:
        if self.web_url:
            webbrowser.open(self.web_url, new=2)

    def stop(self) -> None:
        """Close the connection and end the server process (idempotent)."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        proc, self.process = self.process, None
        if proc is None:
            return
        atexit.unregister(self.stop)
        if proc.stdin is not None:
            proc.stdin.close()  # end of file: the child's watcher exits it
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()
