"""The generated trajectory as SVG paths (`hcvae-generate --svg-out`)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

from hcvae.generate import generate_letter
from hcvae.robot_command import to_robot_command
from hcvae_app.svg import SPACING_MM, WIDTH_MM, WIDTH_MM_PER_N, command_svg

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def command_a():
    return to_robot_command(generate_letter("A", "pen-short").strokes)


def _points(path) -> np.ndarray:
    return np.array([[float(v) for v in p.split(",")] for p in path.get("d")[2:].split(" L ")])


def test_one_path_per_stroke_through_the_touchs_own_swing(command_a):
    root = ET.fromstring(command_svg(command_a, title="A"))
    paths = root.findall(f"{SVG}path")
    strokes = sorted(set(command_a.stroke[command_a.stroke >= 0].tolist()))
    assert [p.get("id") for p in paths] == [f"stroke-{s}" for s in strokes]
    width, height = (float(v) for v in root.get("viewBox").split()[2:])
    xy = command_a.position[:, :2] * 1e3
    drawn = xy[command_a.stroke >= 0]
    lo = drawn.min(axis=0) - 2.0
    hi_y = drawn.max(axis=0)[1] + 2.0
    for path, s in zip(paths, strokes, strict=True):
        pts = _points(path)
        assert np.all((pts >= 0) & (pts <= [width, height]))
        back = np.c_[pts[:, 0] + lo[0], hi_y - pts[:, 1]]  # into the work piece's mm
        # every commanded sample of the stroke lies near the path: the swing is kept
        samples = xy[command_a.stroke == s]
        nearest = np.min(np.linalg.norm(samples[:, None] - back[None], axis=2), axis=1)
        assert nearest.max() < 2 * SPACING_MM
        steps = np.linalg.norm(np.diff(back, axis=0), axis=1)
        assert np.all(steps[:-1] >= SPACING_MM - 2e-3)  # decimated (to 1 um), but its end
        forces = np.array([float(f) for f in path.get("data-force-n").split()])
        assert len(forces) == len(pts) and forces.mean() > 0.3
        width_mm = float(path.get("stroke-width"))
        assert width_mm == pytest.approx(WIDTH_MM + WIDTH_MM_PER_N * forces.mean(), abs=0.02)


def test_a_command_that_draws_nothing_is_refused(command_a):
    up = replace(command_a, stroke=np.full_like(command_a.stroke, -1))
    with pytest.raises(ValueError, match="no stroke"):
        command_svg(up)
