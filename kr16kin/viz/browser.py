"""Screenshots of exported pages with a real headless Chromium (for tests and docs).

Runs ``chromium --headless --screenshot`` with WebGL on SwiftShader (``--disable-gpu
--enable-unsafe-swiftshader``; ``--use-gl=swiftshader`` and friends give a white page with
exit code 0 on Debian's Chromium), a throw-away profile and ``HOME``/``XDG_*`` pointed at
a temporary directory, so that nothing is written into the user's home. The page's
animation time can be chosen through the URL fragment (``#t=1.5``, see
:mod:`kr16kin.viz.scene`).

The profile folder is ``<tmp>/kr16kin-chromium-<pid>-XXXX`` (about 2.6 MB), removed when
the screenshot is done. A process killed meanwhile (SIGKILL) cannot remove it, so every
:func:`screenshot` first removes the folders of this user whose process is gone
(:func:`clean_stale_profiles`).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from ..errors import BrowserError

__all__ = ["find_chromium", "screenshot", "clean_stale_profiles", "BrowserError", "CHROMIUM_FLAGS"]

PROFILE_PREFIX = "kr16kin-chromium-"

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--mute-audio",
)


def find_chromium() -> str | None:
    """The Chromium executable: ``$KR16KIN_CHROMIUM``, else ``chromium``/``chromium-browser`` on PATH."""
    env = os.environ.get("KR16KIN_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else None
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def clean_stale_profiles(tmp: str | os.PathLike | None = None, *, min_age_s: float = 3600.0) -> list[Path]:
    """Remove the Chromium profile folders left in ``tmp`` by killed processes; return what was removed.

    Only folders of this user are touched: ``kr16kin-chromium-<pid>-*`` whose process is gone,
    and unnamed ones (``kr16kin-chromium-*`` without a pid, from kr16kin 0.1.0) older than
    ``min_age_s``. Symlinks are never followed.
    """
    base = Path(tmp or tempfile.gettempdir())
    removed = []
    try:
        entries = list(base.iterdir())
    except OSError:
        return removed
    for d in entries:
        if not d.name.startswith(PROFILE_PREFIX):
            continue
        try:
            st = d.lstat()
        except OSError:
            continue
        if not d.is_dir() or d.is_symlink() or st.st_uid != os.getuid():
            continue
        m = re.fullmatch(re.escape(PROFILE_PREFIX) + r"(\d+)-.+", d.name)
        stale = (not _process_alive(int(m.group(1)))) if m else (time.time() - st.st_mtime > min_age_s)
        if stale:
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


def screenshot(html: str | os.PathLike, png: str | os.PathLike, *, size: tuple[int, int] = (1024, 768),
               t: float | None = None, timeout_s: float = 60.0, chromium: str | None = None) -> Path:
    """Render ``html`` (a file) to ``png`` in headless Chromium and return the PNG's path.

    Args:
        t: animation time [s] to show (appended to the URL as ``#t=...``).

    Raises:
        BrowserError: no Chromium found, it timed out, or it wrote no image.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise BrowserError("no chromium found (install Debian's chromium, or set KR16KIN_CHROMIUM)")
    url = Path(html).resolve().as_uri() + ("" if t is None else f"#t={float(t)!r}")
    out = Path(png).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        out.unlink()
    clean_stale_profiles()
    with tempfile.TemporaryDirectory(prefix=f"{PROFILE_PREFIX}{os.getpid()}-") as tmp:
        env = dict(os.environ, HOME=tmp, XDG_CONFIG_HOME=tmp, XDG_CACHE_HOME=tmp)
        cmd = [exe, *CHROMIUM_FLAGS, f"--user-data-dir={tmp}", f"--window-size={size[0]},{size[1]}",
               f"--screenshot={out}", url]
        try:
            proc = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise BrowserError(f"chromium did not finish within {timeout_s:g} s for {url}") from None
    if not out.exists():
        tail = proc.stderr.decode("utf-8", "replace")[-600:]
        raise BrowserError(f"chromium wrote no screenshot for {url} (exit {proc.returncode}): {tail}")
    return out
