"""Screenshots of the project's pages (``replay.html``, the live view, the studio) in
headless Chromium, and the mark's ink found in them: what tests/test_browser.py and
tools/screenshots.py look at. Chromium is optional: nothing else needs it."""

from __future__ import annotations

import base64
import json
import shutil
import socket
import subprocess
import time
import urllib.request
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


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now (for a studio or a browser's
    DevTools socket)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _headless(window: tuple[int, int]) -> list[str]:
    """Chromium, headless, with WebGL in software (swiftshader), which Meshcat's page
    needs without a GPU.

    Raises:
        FileNotFoundError: no Chromium on this machine.
    """
    chromium = find_chromium()
    if chromium is None:
        raise FileNotFoundError("no chromium on this machine (" + ", ".join(BROWSERS) + ")")
    return [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--no-first-run",
            f"--window-size={window[0]},{window[1]}"]  # fmt: skip


def screenshot(
    url: str,
    png: Path,
    *,
    virtual_ms: int | None = None,
    wait_ms: int = 5000,
    window: tuple[int, int] = WINDOW,
    timeout_s: float = 120.0,
    attempts: int = 3,
) -> Path:
    """A screenshot of `url` into `png`: after `virtual_ms` of the page's virtual time (a
    static page: its animation runs that far, faster than real time), or after `wait_ms`
    of real time (a live page, whose socket holds virtual time still).

    A Chromium that has not written it within `timeout_s` is stopped and a fresh one
    started, up to `attempts` in all: headless Chromium's virtual time stalls now and
    then (the same replay, 20 s of its virtual time, took from 5 s to over 300 s here).

    Raises:
        FileNotFoundError: no Chromium on this machine.
        RuntimeError: Chromium wrote no screenshot.
    """
    png = Path(png).resolve()
    timing = [f"--virtual-time-budget={virtual_ms}"] if virtual_ms else [f"--timeout={wait_ms}"]
    command = [*_headless(window), *timing, f"--screenshot={png}", url]
    for _ in range(attempts):
        png.unlink(missing_ok=True)
        try:
            subprocess.run(command, capture_output=True, timeout=timeout_s, cwd=png.parent)
        except subprocess.TimeoutExpired:
            continue
        if png.is_file():
            return png
    raise RuntimeError(
        f"chromium wrote no screenshot of {url} in {attempts} tries of {timeout_s:g} s"
    )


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


class DevToolsPage:
    """A page in headless Chromium, driven over its DevTools socket as a person would use
    it: script in the page (typing into a field, pressing a button), then a screenshot.
    Needs `websocket-client` (the dev extra) besides Chromium."""

    def __init__(self, url: str, profile_dir: Path, *, window=WINDOW, port: int = 9333):
        import websocket

        self._process = subprocess.Popen(
            [*_headless(window), f"--remote-debugging-port={port}",
             f"--user-data-dir={profile_dir}", url],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        deadline = time.monotonic() + 30
        socket_url = None
        while socket_url is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json", timeout=2) as r:
                    pages = [p for p in json.load(r) if p.get("type") == "page"]
                socket_url = pages[0]["webSocketDebuggerUrl"] if pages else None
            except OSError:
                pass
            if socket_url is None:
                if time.monotonic() > deadline:
                    self.close()
                    raise RuntimeError("chromium's DevTools socket did not open")
                time.sleep(0.2)
        self._socket = websocket.create_connection(socket_url, timeout=60, suppress_origin=True)
        self._id = 0

    def _call(self, method: str, **params) -> dict:
        self._id += 1
        self._socket.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            reply = json.loads(self._socket.recv())
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page."""
        result = self._call("Runtime.evaluate", expression=expression, returnByValue=True)
        return result.get("result", {}).get("value")

    def wait_for(self, expression: str, timeout_s: float = 30.0):
        """The first truthy value of `expression`, tried while the page loads."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                value = self.evaluate(expression)
            except RuntimeError:  # no page to run it in yet
                value = None
            if value:
                return value
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page never gave {expression}")
            time.sleep(0.3)

    def screenshot(self, png: Path) -> Path:
        data = self._call("Page.captureScreenshot", format="png")["data"]
        Path(png).write_bytes(base64.b64decode(data))
        return Path(png)

    def close(self) -> None:
        if getattr(self, "_socket", None) is not None:
            self._socket.close()
        self._process.terminate()
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()


def studio_run(page: DevToolsPage, fields: dict, *, timeout_s: float = 300.0) -> str:
    """Fills the studio's form with `fields` (id -> value), presses run and waits for the
    run's end; returns the page's line (the result, or the one-line refusal)."""
    page.wait_for("document.getElementById('touch').options.length")
    for key, value in fields.items():
        page.evaluate(f"document.getElementById({json.dumps(key)}).value = {json.dumps(value)}")
    page.evaluate("document.getElementById('run').click()")
    deadline = time.monotonic() + timeout_s
    line = "document.getElementById('line')"
    while True:
        text = page.evaluate(f"{line}.textContent") or ""
        if page.evaluate(f"{line}.className") == "error" or "simulated" in text:
            return text
        if time.monotonic() > deadline:
            raise TimeoutError(f"the studio's run did not end: {text!r}")
        time.sleep(0.3)
