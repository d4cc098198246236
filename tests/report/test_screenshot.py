"""Render the default report in headless Chromium (skipped when Chromium is not installed).

The screenshots are for a person to look at (``python tests/screenshot_report.py``);
this test checks that the page renders at all and is not blank: the figures
draw ink across the page width.
"""

from __future__ import annotations

import pytest

from tests import screenshot_report as shot

pytestmark = pytest.mark.skipif(shot.find_chromium() is None, reason="chromium is not installed")


def test_default_report_renders_in_headless_chromium(tmp_path):
    import matplotlib.image as mpimg

    from tests._bode_run import default_run

    run = default_run()  # the main job's report (shared with test_cli_bode)
    assert run["code"] == 0, run["err"]
    # the first 5000 px (summary and Bode plots) are enough to see that it renders; the whole page
    # is for a person to look at (python tests/screenshot_report.py)
    assert (
        shot.main(["--html", str(run["file"]), "--out-dir", str(tmp_path), "--width", "1200", "--height", "5000"]) == 0
    )
    img = mpimg.imread(tmp_path / "page.png")[..., :3]
    assert img.shape[1] == 1200
    ink = (img < 0.6).any(axis=2)
    rows_with_ink = ink.any(axis=1).mean()
    cols_with_ink = ink.any(axis=0).mean()
    # text and figures: a real page has dark pixels on many rows and across most of its width
    assert rows_with_ink > 0.2 and cols_with_ink > 0.5
    assert img.shape[0] > 2000  # several sections, not an error page
    assert sorted(p.name for p in tmp_path.glob("tile-*.png"))[0] == "tile-01.png"
