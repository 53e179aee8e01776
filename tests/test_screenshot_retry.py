"""`hcvae_app.browser.screenshot` without a browser: a Chromium that stalls is stopped
and a fresh one tried, and one that never writes the picture is one clear error."""

import subprocess
from pathlib import Path

import pytest

from hcvae_app import browser


def _chromium_that(monkeypatch, stalls: int):
    """A stand-in for Chromium: its first `stalls` starts time out, the next writes the
    screenshot it is asked for. Returns the list of commands it was started with."""
    started = []

    def run(command, **kwargs):
        started.append(command)
        if len(started) <= stalls:
            raise subprocess.TimeoutExpired(command, kwargs["timeout"])
        png = next(a for a in command if a.startswith("--screenshot=")).split("=", 1)[1]
        Path(png).write_bytes(b"\x89PNG")

    monkeypatch.setattr(browser, "find_chromium", lambda: "/usr/bin/chromium")
    monkeypatch.setattr(browser.subprocess, "run", run)
    return started


def test_a_stalled_chromium_is_tried_again(monkeypatch, tmp_path):
    started = _chromium_that(monkeypatch, stalls=2)
    png = browser.screenshot("file:///x.html", tmp_path / "a.png", virtual_ms=5000, timeout_s=1)
    assert png.read_bytes() == b"\x89PNG" and len(started) == 3
    assert all("--virtual-time-budget=5000" in c for c in started)


def test_a_chromium_that_always_stalls_is_one_error(monkeypatch, tmp_path):
    started = _chromium_that(monkeypatch, stalls=10)
    with pytest.raises(RuntimeError, match=r"no screenshot of file:///x.html in 3 tries of 1 s"):
        browser.screenshot("file:///x.html", tmp_path / "a.png", virtual_ms=5000, timeout_s=1)
    assert len(started) == 3 and not (tmp_path / "a.png").exists()
