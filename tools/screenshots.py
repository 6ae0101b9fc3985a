"""Write the README's screenshots of the two browser pages: docs/branches.png, docs/track.png.

    python tools/screenshots.py [--out docs] [--html DIR]

Builds the pages exactly as ``kr16kin view ik 400 0 1800 0 90 0 --kuka`` and ``kr16kin view
track --path arc`` do (through the CLI), then renders them in headless Chromium
(:func:`kr16kin.viz.browser.screenshot`; the animation halfway through the path).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from kr16kin.cli import main as cli

ROOT = Path(__file__).resolve().parent.parent
IK_POSE = ["400", "0", "1800", "0", "90", "0"]  # KUKA XYZABC [mm, deg]: all 8 branches inside the limits


def run(out: Path, html_dir: Path, size: tuple[int, int] = (1280, 800)) -> list[Path]:
    from kr16kin.viz.browser import screenshot

    out.mkdir(parents=True, exist_ok=True)
    b, t = html_dir / "branches.html", html_dir / "track.html"
    if cli(["view", "ik", *IK_POSE, "--kuka", "-o", str(b)]) != 0:
        raise SystemExit("kr16kin view ik failed")
    if cli(["view", "track", "--path", "arc", "-o", str(t)]) != 0:
        raise SystemExit("kr16kin view track failed")
    import re

    m = re.search(r"over ([0-9.]+) s", t.read_text())
    half = 0.5 * float(m.group(1)) if m else None
    shots = [screenshot(b, out / "branches.png", size=size), screenshot(t, out / "track.png", size=size, t=half)]
    for s in shots:
        print(f"wrote {s.relative_to(ROOT) if s.is_relative_to(ROOT) else s}")
    return shots


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs", help="folder for the PNGs (default: docs/)")
    ap.add_argument("--html", type=Path, help="keep the HTML pages in this folder (default: a temporary one)")
    a = ap.parse_args()
    if a.html:
        a.html.mkdir(parents=True, exist_ok=True)
        run(a.out, a.html)
    else:
        with tempfile.TemporaryDirectory() as d:
            run(a.out, Path(d))
