"""The replay and the live view as a person sees them: screenshots from headless Chromium
(Debian's ``chromium``; where the machine has none these tests are skipped and say so).

The mark's ink is found by its colour (`hcvae_app.browser.ink`)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from hcvae_app.browser import DevToolsPage, find_chromium, free_port, ink, screenshot

pytestmark = pytest.mark.slow


@pytest.fixture(autouse=True)
def _chromium():
    if find_chromium() is None:
        pytest.skip("no chromium on this machine: the pages were not checked in a browser")


@pytest.fixture(scope="module")
def replay_of_a(tmp_path_factory) -> Path:
    """The main job's replay.html, written by `hcvae-run` in its own process (a Meshcat
    server left running in this one would hold the page's virtual time)."""
    out = tmp_path_factory.mktemp("replay_A") / "run"
    entry = Path(sys.executable).parent / "hcvae-run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run([str(entry), "--char", "A", "--touch", "short", "--out", str(out)],
                       capture_output=True, text=True, timeout=600, env=env)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    return out / "replay.html"


def test_the_replay_is_framed_on_the_mark_and_the_mark_grows(replay_of_a, tmp_path):
    """Early in the replay part of the letter is there; at its end all of it, and the
    marked area covers at least 15 % of a 1280 x 800 frame."""
    url = replay_of_a.as_uri()
    screenshot(url, tmp_path / "early.png", virtual_ms=5000)
    screenshot(url, tmp_path / "end.png", virtual_ms=20000)
    early, _ = ink(tmp_path / "early.png")
    end, share = ink(tmp_path / "end.png")
    assert end > 2000, "no mark in the replay's last frame"
    assert 0 < early < 0.8 * end, (early, end)
    assert share >= 0.15, f"the marked area covers {share:.0%} of the frame"


def test_the_live_view_shows_the_mark_as_it_is_made(tmp_path):
    """`hcvae-run --meshcat` serves the run; a browser that opens its page as it starts
    sees the arm writing: the mark appears while the run goes."""
    entry = Path(sys.executable).parent / "hcvae-run"
    out = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    args = [str(entry), "--char", "A", "--meshcat", "--no-html", "--out", str(out)]
    with subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=tmp_path
    ) as run:
        url = None
        for line in run.stdout:
            if line.startswith("watch it at "):
                url = line.split()[-1]
                break
        assert url and url.startswith("http://localhost:")
        # one browser, opened as the run starts and watched as a person would
        page = DevToolsPage(url, tmp_path / "profile", port=free_port())
        pixels = 0
        try:
            while pixels <= 500 and run.poll() is None:
                time.sleep(1.0)
                pixels, _ = ink(page.screenshot(tmp_path / "live.png"))
        finally:
            page.close()
        rest = run.stdout.read()
        assert run.wait(timeout=120) == 0, rest[-2000:]
    assert pixels > 500, "no mark in the live view while the run went"
    assert (out / "summary.json").is_file() and not (out / "replay.html").exists()


def test_the_studio_writes_what_is_typed_and_shows_the_results(tmp_path):
    """Drive the studio's page in Chromium: a bad offset is one line and nothing runs;
    then type a text, pick a touch, press run, wait for the end; the 3D view shows the
    mark, and the plate, the force plot and the figures are beside it. A second run
    replaces the first."""
    from hcvae_app.browser import studio_run

    entry = Path(sys.executable).parent / "hcvae-studio"
    port = free_port()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    args = [str(entry), "--port", str(port), "--out", str(tmp_path / "runs")]
    studio = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              env=env)  # fmt: skip
    try:
        assert "the studio is at" in studio.stdout.readline() + studio.stdout.readline()
        page = DevToolsPage(f"http://127.0.0.1:{port}/", tmp_path / "profile", port=free_port())
        try:
            line = studio_run(page, {"height_offset_mm": "abc"})
            assert "height_offset_mm" in line and "not a number" in line, line
            assert page.evaluate("document.getElementById('line').className") == "error"
            assert not (tmp_path / "runs").exists()  # nothing ran
            line = studio_run(page, {"height_offset_mm": "0", "text": "T", "touch": "pen-short"})
            assert line.startswith("T: simulated"), line
            time.sleep(2.0)  # the images load, the view draws the last batch
            images = page.evaluate(
                "[...document.images].filter(i => i.complete && i.naturalWidth > 100).length"
            )
            assert images == 2, "the plate and the force plot are not on the page"
            figures = page.evaluate("document.getElementById('figures').textContent")
            assert "force RMSE" in figures and "mark completeness" in figures
            status = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/status").read())
            assert status["state"] == "done" and status["first_frame_s"] < 5.0, status
            shot = page.screenshot(tmp_path / "studio.png")
            # a second run replaces the first: its files, its figures
            line = studio_run(page, {"text": "L"})
            assert line.startswith("L: simulated"), line
            summary = json.loads((tmp_path / "runs" / "summary.json").read_text())
            assert summary["scenario"]["char"] == "L"
        finally:
            page.close()
    finally:
        studio.terminate()
        studio.wait(timeout=30)
    pixels, _ = ink(shot)
    assert pixels > 500, "no mark in the studio's 3D view"
