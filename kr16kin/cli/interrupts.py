"""Ctrl-C (SIGINT) and SIGTERM on the command line: one line, exit 130 (143), nothing half written.

:func:`install` is the first thing the ``kr16kin`` command does (before its heavy imports), so
that a signal at any moment is handled the same way:

* during the imports (nothing written yet) a signal ends the process at once, with one line;
* after them, the first signal is remembered (:func:`requested`) and raised as ``KeyboardInterrupt`` in
  the main thread, so that every ``with`` block and ``finally`` of the command runs: the
  output plans remove their temporary files (:mod:`kr16kin.cli.outputs`), a Dask cluster is
  closed. Inside a :func:`critical` section (renaming outputs into place) it is deferred to
  the section's end, so that a rename sequence is never cut in two;
* an exception that a compiled kernel turns the interrupt into (numba reports a
  ``SystemError`` when a signal arrives while it runs), or any other exception raised after
  the signal, still ends the command with exit 130: :func:`requested` is what decides;
* code that catches broad exceptions on purpose (the demo's optional outputs) calls
  :func:`check` between steps, so that it stops there instead of going on;
* a second signal ends the process at once (``os._exit``), after the same one line, and kills the helper
  processes compiling kernels in the background (:func:`kr16kin.jit.kill_helpers`), which ``os._exit``
  would leave running.

SIGKILL cannot be handled: a run killed by it may leave its hidden temporary files
(``.<name>.kr16kin-*``) behind, never a half-replaced output.
"""

from __future__ import annotations

import _thread
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = ["install", "reset", "requested", "exit_status", "check", "critical"]

_state: dict[str, int] = {"signal": 0, "depth": 0, "deferred": 0, "early": 1, "redeliver": 0}
_NAMES = {signal.SIGINT: "interrupted (Ctrl-C)", signal.SIGTERM: "terminated (SIGTERM)"}


def _on_signal(signum: int, frame: FrameType | None) -> None:
    if _state["redeliver"]:  # the first signal again, its KeyboardInterrupt lost in a callback (below)
        _state["redeliver"] = 0
        raise KeyboardInterrupt
    if _state["signal"] or _state["early"]:  # a second signal, or during the imports: stop now
        try:
            again = "; stopped at once" if _state["signal"] else ""
            os.write(2, f"kr16kin: {_NAMES.get(signum, 'signal')}{again}\n".encode())
            jit = sys.modules.get("kr16kin.jit")  # loaded, it may have helpers compiling in the background
            if jit is not None:
                jit.kill_helpers()
        finally:
            os._exit(128 + signum)
    _state["signal"] = signum
    if _state["depth"]:
        _state["deferred"] = 1
        return
    raise KeyboardInterrupt


def _unraisable(u: Any) -> None:
    """The signal's ``KeyboardInterrupt``, raised where Python cannot propagate it (a garbage collector
    callback, a ``__del__``: Dask's workers run such callbacks), is not printed as a traceback: the
    signal is delivered again, so that the command still stops, once, with its one line."""
    if isinstance(u.exc_value, KeyboardInterrupt) and _state["signal"]:
        _state["redeliver"] = 1  # from another thread: raised here, inside the hook, it would be lost again
        threading.Timer(0.01, _thread.interrupt_main, (_state["signal"],)).start()
        return
    _previous_hook(u)


_previous_hook = sys.unraisablehook


def install() -> None:
    """Handle SIGINT and SIGTERM as the module doc says (main thread only; idempotent)."""
    if threading.current_thread() is not threading.main_thread():
        return
    sys.unraisablehook = _unraisable
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:  # nohup and friends keep their choice
            signal.signal(sig, _on_signal)


def reset() -> None:
    """Forget a signal received before (a new command run in the same process); from now on a
    signal is raised as ``KeyboardInterrupt`` (before: during the imports, it ends the process)."""
    _state.update(signal=0, depth=0, deferred=0, early=0)


def requested() -> int:
    """The signal received (``signal.SIGINT``...), 0 if none."""
    return _state["signal"]


def exit_status() -> tuple[int, str]:
    """``(exit code, message)`` of the received signal: ``(130, "interrupted (Ctrl-C)")``..."""
    sig = _state["signal"] or signal.SIGINT
    return 128 + sig, _NAMES.get(sig, "interrupted")


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a signal was received (for code that swallows broad exceptions).

    Raises:
        KeyboardInterrupt: a signal was received.
    """
    if _state["signal"]:
        raise KeyboardInterrupt


@contextmanager
def critical() -> Iterator[None]:
    """A section a signal does not cut: its ``KeyboardInterrupt`` is raised when the section ends.

    Raises:
        KeyboardInterrupt: a signal arrived during the section.
    """
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1
        if not _state["depth"] and _state["deferred"]:
            _state["deferred"] = 0
            if sys.exc_info()[0] is None:
                raise KeyboardInterrupt
