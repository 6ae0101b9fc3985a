"""Real signals sent to the ``kr16kin`` console script: Ctrl-C anywhere is exit 130 and one line; SIGKILL
during a map's replacement never loses both maps.

Oracles: the process's exit status and stderr (one line, no traceback), the folder's
listing (no output, no temporary file), and for SIGKILL the SHA-256 of the map's files
against the old and the new map's (whichever is at ``-o``, it is whole) and zarr reading it.
The moments: during the imports (after the handler is installed: the process catches
SIGTERM, which Python alone does not, read from ``/proc/PID/status``), inside a compiled
kernel (``errormodel simulate`` of 3 million configurations), on a local Dask cluster (the
signal sent to the whole process group, as a terminal does), in the demo.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from kr16kin.jit import NOTICE

from cli_runs import checksums, run_many, script
from test_jit import HELPED


#: The start of the line a command prints before it compiles kernels that are not in the cache.
_NOTICE = NOTICE.split(" (")[0]


def _catches_sigterm(pid: int) -> bool:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    except OSError:
        pass
    return False


def _wait_for(pred, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not pred():
        assert time.monotonic() - t0 < timeout, "timed out waiting"
        time.sleep(0.02)


def _interrupted(p: subprocess.Popen, *, group: bool = False, timeout: float = 120) -> str:
    if group:
        os.killpg(p.pid, signal.SIGINT)
    else:
        p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=timeout)
    assert p.returncode == 130, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and lines and lines[-1].endswith("interrupted (Ctrl-C)"), err
    return err


def test_ctrl_c_during_the_imports(tmp_path):
    p = script(["info"], tmp_path)
    _wait_for(lambda: _catches_sigterm(p.pid))
    err = _interrupted(p)
    assert len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_in_a_compiled_kernel_and_in_the_demo(tmp_path):
    """``simulate`` of 3e6 configurations runs its kernels for tens of seconds; the demo is interrupted
    after its first progress line (mid-work); neither leaves its output or a temporary file."""
    sim = script(["errormodel", "simulate", "-n", "3000000", "-o", "c.csv"], tmp_path)
    demo = script(["demo", "-o", "d", "--no-html", "--no-figures"], tmp_path)
    first = demo.stdout.readline()  # "  0.0 s  ..." progress: the demo has started its work
    assert "s " in first
    time.sleep(3)
    assert sim.poll() is None and demo.poll() is None
    for p in (sim, demo):  # one line, after the first-use compile notice when the kernels were not cached
        assert len([line for line in _interrupted(p).splitlines() if not line.startswith(_NOTICE)]) == 1
    assert list(tmp_path.iterdir()) == []  # no c.csv, no d/, no .c.kr16kin-* temporary


@pytest.mark.skipif(__import__("importlib").util.find_spec("distributed") is None, reason="needs dask.distributed")
def test_ctrl_c_on_a_local_dask_cluster(tmp_path):
    p = script(["reach", "--resolution", "0.05", "--orientations", "64", "--workers", "1", "-o", "m.zarr",
                "--no-progress"],
               tmp_path, start_new_session=True)
    _wait_for(lambda: any(c.name.startswith(".m.zarr.kr16kin-") and any(c.rglob("zarr.json"))
                          for c in tmp_path.iterdir()), timeout=120)  # the store is being written
    time.sleep(2)
    err = _interrupted(p, group=True)
    assert len(err.splitlines()) <= 2  # the estimate line, then "interrupted"
    assert list(tmp_path.iterdir()) == []


_SWAPPER = r"""
import sys
from pathlib import Path
from kr16kin.cli.outputs import swap_folder
a, b = Path(sys.argv[1]), Path(sys.argv[2])
print("ready", flush=True)
while True:
    swap_folder(a, b)   # b and a exchange their contents, again and again
"""


def test_sigkill_during_the_swap_never_loses_a_map(tmp_path):
    """The swap primitive killed at 12 moments: ``-o`` always holds one of the two maps, whole."""
    old, new = tmp_path / "old", tmp_path / "new"
    for d, text in ((old, "old"), (new, "new")):
        (d / "index").mkdir(parents=True)
        for k in range(20):
            (d / "index" / f"c{k}").write_text(f"{text} {k}\n" * 100)
        (d / ".kr16kin-map").write_text(text)
    sums = {"old": checksums(old), "new": checksums(new)}
    target, other = tmp_path / "m.zarr", tmp_path / ".m.zarr.kr16kin-x"
    shutil.move(old, target)
    shutil.move(new, other)
    for k in range(12):
        p = subprocess.Popen([sys.executable, "-c", _SWAPPER, str(other), str(target)], stdout=subprocess.PIPE,
                             text=True)
        assert p.stdout.readline().strip() == "ready"
        time.sleep(0.01 + 0.017 * k)
        p.kill()
        p.wait()
        assert checksums(target) in (sums["old"], sums["new"])
        assert checksums(other) in (sums["old"], sums["new"]) and checksums(other) != checksums(target)


def test_sigkill_during_reach_keeps_a_whole_map(tmp_path):
    """``reach -o m.zarr`` over an older map, killed at three moments: m.zarr is the old map (same bytes) or
    the new one (readable), and a later run cleans nothing it should not."""
    import zarr

    (setup,) = run_many([["reach", "--resolution", "0.5", "--orientations", "2", "-o", "m.zarr", "--no-progress"]],
                        tmp_path)
    assert setup.code == 0, setup.stderr
    old = checksums(tmp_path / "m.zarr")
    old_shape = zarr.open_array(tmp_path / "m.zarr", path="index", mode="r").shape
    argv = ["reach", "--resolution", "0.4", "--orientations", "2", "-o", "m.zarr", "--no-progress"]
    for delay in (1.0, 3.0, 6.0):
        p = script(argv, tmp_path)
        time.sleep(delay)
        p.kill()
        p.communicate()
        now = checksums(tmp_path / "m.zarr")
        if now != old:
            assert zarr.open_array(tmp_path / "m.zarr", path="index", mode="r").shape != old_shape
            assert (tmp_path / "m.zarr" / ".kr16kin-map").is_file()
            old = now


def test_an_interrupt_lost_in_a_gc_callback_is_delivered_again_without_a_traceback(capsys):
    """Python prints, and drops, an exception raised in a garbage-collector callback (Dask's workers
    install one): the first signal's KeyboardInterrupt must still stop the command, with no traceback."""
    import gc
    import signal

    from kr16kin.cli import interrupts

    interrupts.install()
    interrupts.reset()
    fired = []

    def callback(phase, info):
        if phase == "start" and interrupts.requested() and not fired:
            fired.append(True)
            raise KeyboardInterrupt  # what the handler raises when the signal lands here

    caught = False
    interrupts._state["signal"] = signal.SIGINT  # as after the first Ctrl-C
    gc.callbacks.append(callback)
    try:
        gc.collect()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 5:
            pass
    except KeyboardInterrupt:
        caught = True
    finally:
        gc.callbacks.remove(callback)
        interrupts.reset()
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    assert fired and caught
    assert "Traceback" not in capsys.readouterr().err


#: test_jit's module of two kernels with steps, its second step made slow (5 minutes before it compiles).
_SLOW_HELPER = HELPED + """

def step_b():
    import time

    time.sleep(300)
    kernel_b(1.0)
"""
_SECOND_SIGNAL = '''
import sys, time
from kr16kin.cli import interrupts
interrupts.install()
interrupts.reset()
from kr16kin import jit
import k16_slow as m
a = jit.Step("k16 slow a", ("k16_slow:kernel_a",), 1.0, m.step_a)
b = jit.Step("k16 slow b", ("k16_slow:kernel_b",), 5.0, m.step_b)
jit.warm_up([a, b], notify=lambda msg: None, workers=2, later={"k16 slow b"})
try:  # entered before the pid is printed: the test's first signal may come at once
    print(jit._pending["k16 slow b"][0].proc.pid, flush=True)
    time.sleep(300)
except KeyboardInterrupt:
    print("first", flush=True)
    time.sleep(300)
'''


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (``/proc/PID/status``)."""
    try:
        state = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("State:"))
    except (OSError, StopIteration):
        return False
    return state.split()[1] != "Z"


def test_second_signal_kills_the_background_compile_helpers(tmp_path):
    """A second Ctrl-C ends the process by ``os._exit`` (no ``atexit``): the helper compiling a kernel in the
    background (``warm_up``'s ``later``, here a step that would take 5 minutes) is killed with it, not left
    running; the helper's state is read from ``/proc``."""
    (tmp_path / "k16_slow.py").write_text(_SLOW_HELPER)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    p = subprocess.Popen([sys.executable, "-c", _SECOND_SIGNAL], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, cwd=tmp_path)
    helper = 0
    try:
        helper = int(p.stdout.readline())
        assert _alive(helper)
        p.send_signal(signal.SIGINT)
        line = p.stdout.readline().strip()
        assert line == "first", p.communicate(timeout=60)[1]
        assert _alive(helper)  # the first signal is the command's to handle: nothing killed yet
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 130 and err.strip().endswith("interrupted (Ctrl-C); stopped at once"), err
        _wait_for(lambda: not _alive(helper), timeout=10)
    finally:
        p.kill()
        if helper and _alive(helper):
            os.kill(helper, signal.SIGKILL)
