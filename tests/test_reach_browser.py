"""The capability map's browser page in a real headless Chromium (fixtures of test_browser.py).

From the screenshot's pixels: the robot (KUKA orange) and the point cloud in the viridis
colours of the index are drawn; with only the voxels reached by every orientation
(``min_index`` just below 1) the cloud is yellow alone, no purple (low index) left; and the
page loads nothing but itself.
"""

from __future__ import annotations

import pytest
from test_browser import KUKA_ORANGE, _hex01, browser, chromium, render  # noqa: F401 - fixtures

from kr16kin.reach import capability_map
from kr16kin.viz.reach import save_map_html

pytestmark = pytest.mark.browser

HIGH = (0xFD / 255, 0xE7 / 255, 0x25 / 255)  # viridis(1)


def test_map_page_shows_the_robot_and_the_cloud_coloured_by_index(browser, kr16, tmp_path):  # noqa: F811, N806
    import matplotlib

    m = capability_map(kr16, resolution=0.2, orientations=8)
    LOW = tuple(matplotlib.colormaps["viridis"](1 / 8)[:3])  # the lowest non-zero index: 1 of 8 orientations
    full = render(browser, save_map_html(kr16, m, tmp_path / "map.html"))
    dexterous = render(browser, save_map_html(kr16, m, tmp_path / "dex.html", min_index=0.999))
    assert full.hue_mask(_hex01(KUKA_ORANGE)).sum() > 500
    assert full.hue_mask(HIGH).sum() > 300 and full.hue_mask(LOW, min_sat=0.5).sum() > 100
    assert dexterous.hue_mask(HIGH).sum() > 100
    assert dexterous.hue_mask(LOW, min_sat=0.5).sum() < 0.02 * full.hue_mask(LOW, min_sat=0.5).sum()
    assert "capability map" in full.text and "reached voxels" in full.text
    assert all(u.startswith("file:") or u.startswith("data:") for u in full.requests)
