"""Screenshots of the project's pages (``replay.html``, the live view, the studio) in
headless Chromium, and the mark's ink found in them: what tests/test_browser.py and
tools/screenshots.py look at. Chromium is optional: nothing else needs it."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

WINDOW = (1280, 800)
BROWSERS = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """The Chromium on this machine's PATH, or None."""
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    url: str,
    png: Path,
    *,
    virtual_ms: int | None = None,
    wait_ms: int = 5000,
    window: tuple[int, int] = WINDOW,
    timeout_s: float = 300.0,
) -> Path:
    """A screenshot of `url` into `png`: after `virtual_ms` of the page's virtual time (a
    static page: its animation runs that far, faster than real time), or after `wait_ms`
    of real time (a live page, whose socket holds virtual time still).

    Raises:
        FileNotFoundError: no Chromium on this machine.
        RuntimeError: Chromium wrote no screenshot.
    """
    chromium = find_chromium()
    if chromium is None:
        raise FileNotFoundError("no chromium on this machine (" + ", ".join(BROWSERS) + ")")
    png = Path(png).resolve()
    timing = [f"--virtual-time-budget={virtual_ms}"] if virtual_ms else [f"--timeout={wait_ms}"]
    # swiftshader: WebGL in software, which Meshcat's page needs without a GPU
    command = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
               "--enable-unsafe-swiftshader", f"--window-size={window[0]},{window[1]}",
               *timing, f"--screenshot={png}", url]  # fmt: skip
    png.unlink(missing_ok=True)
    subprocess.run(command, capture_output=True, timeout=timeout_s, cwd=png.parent)
    if not png.is_file():
        raise RuntimeError(f"chromium wrote no screenshot of {url}")
    return png


def ink(png: Path) -> tuple[int, float]:
    """The pen's mark in a screenshot, by its colour as the page lights
    `hcvae_app.replay.INK_RGB` (apart from the pen's pure blue tip): (its pixels, the share
    of the frame its bounding box covers)."""
    from PIL import Image

    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    mask = (r >= 5) & (r <= 80) & (g >= 15) & (g <= 85) & (b >= 90) & (b - r >= 60)
    if not mask.any():
        return 0, 0.0
    ys, xs = np.nonzero(mask)
    box = (np.ptp(ys) + 1) * (np.ptp(xs) + 1)
    return int(mask.sum()), float(box / (rgb.shape[0] * rgb.shape[1]))
