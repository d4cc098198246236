"""Render a drivefreq report in headless Chromium and save screenshots to look at.

Usage::

    python tests/screenshot_report.py [--html REPORT.html] [--out-dir DIR] [--width PX]

Without ``--html`` it first runs the main job, ``drivefreq bode --axis base``,
into the output directory. Chromium (Debian package ``chromium``) renders the
page offline with a fresh, empty profile and no network services; the full
page is captured in one tall screenshot (``page.png``), which is then cut into
viewport-sized tiles (``tile-01.png``, ...) that are easy to inspect one by
one. Prints the paths written. Exit code 3 when no Chromium is installed.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(html: Path, png: Path, *, width: int = 1280, height: int = 16000, timeout_s: float = 60.0) -> Path:
    """Capture *html* (a local file) into *png* with headless Chromium."""
    chromium = find_chromium()
    if chromium is None:
        raise FileNotFoundError("no chromium executable on PATH (apt-get install -y chromium)")
    with tempfile.TemporaryDirectory(prefix="drivefreq-chromium-") as profile:
        cmd = [
            chromium,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            f"--user-data-dir={profile}",
            f"--screenshot={png}",
            f"--window-size={width},{height}",
            html.resolve().as_uri(),
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if proc.returncode != 0 or not png.is_file():
        raise RuntimeError(f"chromium failed (exit {proc.returncode}): {proc.stderr.strip()[-500:]}")
    return png


def tiles(png: Path, out_dir: Path, *, tile_height: int = 1400) -> list[Path]:
    """Trim the white bottom of *png* and cut it into tiles of *tile_height* pixels."""
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(png)
    rgb = img[..., :3]
    rows = np.flatnonzero((rgb < 0.98).any(axis=(1, 2)))
    last = int(rows[-1]) + 20 if rows.size else img.shape[0]
    img = img[: min(last, img.shape[0])]
    mpimg.imsave(png, img)
    out = []
    for i, top in enumerate(range(0, img.shape[0], tile_height), start=1):
        path = out_dir / f"tile-{i:02d}.png"
        mpimg.imsave(path, img[top : top + tile_height])
        out.append(path)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--html", type=Path, help="report to render (default: run drivefreq bode --axis base)")
    parser.add_argument("--out-dir", type=Path, default=Path("screenshots"), help="where to write the PNGs")
    parser.add_argument("--width", type=int, default=1280, help="window width in CSS pixels")
    parser.add_argument(
        "--height", type=int, default=16000, help="window height in CSS pixels (the capture is cut to the page)"
    )
    parser.add_argument("--axis", default="base", help="axis for the default report")
    args = parser.parse_args(argv)
    if find_chromium() is None:
        print("no chromium on PATH; install it with: apt-get install -y chromium", file=sys.stderr)
        return 3
    args.out_dir.mkdir(parents=True, exist_ok=True)
    html = args.html
    if html is None:
        html = args.out_dir / f"drivefreq-{args.axis}.html"
        subprocess.run(
            [sys.executable, "-m", "drivefreq", "--quiet", "bode", "--axis", args.axis, "--out", str(html)], check=True
        )
    png = screenshot(html, args.out_dir / "page.png", width=args.width, height=args.height)
    for path in [png, *tiles(png, args.out_dir)]:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
