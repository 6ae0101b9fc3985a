"""The viewer's processes: the meshcat server lives as long as the process that started it,
whichever thread did, and never longer (SIGKILL included); Chromium profile folders left by a
killed process are removed by the next screenshot. Oracles: the kernel's process table
(``os.kill(pid, 0)``, ``/proc/<pid>/stat``), the server's own acknowledgements, the temporary
folder's listing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from kr16kin.viz import Viewer
from kr16kin.viz.server import MeshcatServer


def _alive(pid: int) -> bool:
    """Running (not gone and not a zombie)."""
    stat = Path(f"/proc/{pid}/stat")
    if stat.exists():
        return stat.read_text().rsplit(")", 1)[1].split()[0] != "Z"
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_server_started_by_a_thread_outlives_the_thread(kr16):
    box = {}

    def start():
        box["viewer"] = Viewer(kr16, server=True)

    t = threading.Thread(target=start)
    t.start()
    t.join()
    v = box["viewer"]
    try:
        time.sleep(0.5)  # PR_SET_PDEATHSIG would have killed it by now
        assert _alive(v.server.pid)
        t0 = time.monotonic()
        v.show(np.zeros(6))  # acknowledged by the server: it still answers
        assert time.monotonic() - t0 < 10
    finally:
        v.close()


CHILD = """
import sys, threading
from kr16kin.viz.server import MeshcatServer
box = {}
t = threading.Thread(target=lambda: box.setdefault("s", MeshcatServer().start()))
t.start(); t.join()
print(box["s"].pid, flush=True)
sys.stdin.readline()
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_server_dies_with_a_killed_parent():
    parent = subprocess.Popen([sys.executable, "-c", CHILD], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True)
    try:
        pid = int(parent.stdout.readline())
        assert _alive(pid)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pid), "the meshcat server outlived the process that started it"
    finally:
        if parent.poll() is None:
            parent.kill()


def test_stop_ends_the_server():
    s = MeshcatServer().start()
    pid = s.pid
    s.stop()
    assert s.process is None and not _alive(pid)


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_stale_chromium_profiles_are_cleaned(tmp_path):
    from kr16kin.viz.browser import PROFILE_PREFIX, clean_stale_profiles

    dead = tmp_path / f"{PROFILE_PREFIX}{_dead_pid()}-abc"
    live = tmp_path / f"{PROFILE_PREFIX}{os.getpid()}-def"
    old = tmp_path / f"{PROFILE_PREFIX}x1y2z3"  # kr16kin 0.1.0's names: no pid, removed when old
    young = tmp_path / f"{PROFILE_PREFIX}q9w8e7"
    other = tmp_path / "not-ours"
    for d in (dead, live, old, young, other):
        (d / "Default").mkdir(parents=True)
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    link = tmp_path / f"{PROFILE_PREFIX}{_dead_pid()}-link"
    link.symlink_to(other)
    removed = clean_stale_profiles(tmp_path)
    assert sorted(removed) == sorted([dead, old])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (live, young, other, link))
    assert (other / "Default").is_dir()  # a symlink is not followed


SHOOT = """
import sys
from kr16kin.viz.browser import screenshot
screenshot(sys.argv[1], sys.argv[2], timeout_s=60)
"""


def test_a_killed_screenshot_leaves_a_profile_that_the_next_one_removes(tmp_path, monkeypatch):
    from kr16kin.errors import Kr16kinError
    from kr16kin.viz.browser import PROFILE_PREFIX, screenshot

    slow = tmp_path / "slow-chromium"
    slow.write_text(f"#!/bin/sh\necho $$ > {tmp_path}/chromium.pid\nexec sleep 60\n")
    slow.chmod(0o755)
    page = tmp_path / "p.html"
    page.write_text("<html></html>")
    env = dict(os.environ, KR16KIN_CHROMIUM=str(slow), TMPDIR=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-c", SHOOT, str(page), str(tmp_path / "p.png")], env=env)
    pid_file = tmp_path / "chromium.pid"
    deadline = time.monotonic() + 60
    while not pid_file.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        profiles = [p for p in tmp_path.iterdir() if p.name.startswith(PROFILE_PREFIX)]
        assert len(profiles) == 1 and profiles[0].name.startswith(f"{PROFILE_PREFIX}{proc.pid}-")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert profiles[0].is_dir()  # left behind
    finally:
        if proc.poll() is None:
            proc.kill()
        if pid_file.exists():
            try:
                os.kill(int(pid_file.read_text()), signal.SIGKILL)  # the fake chromium this test started
            except ProcessLookupError:
                pass
    fail = tmp_path / "failing-chromium"
    fail.write_text("#!/bin/sh\nexit 1\n")
    fail.chmod(0o755)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with pytest.raises(Kr16kinError):
        screenshot(page, tmp_path / "q.png", chromium=str(fail))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(PROFILE_PREFIX)]
