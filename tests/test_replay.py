"""The replay's geometry, without a browser: the mark's pieces on each kind of work piece,
their times and decimation, and the camera's framing (tests/test_browser.py looks at the
page itself)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_systems.signals import Mark, index, size
from drake_systems.surfaces import make_surface
from hcvae_app.replay import (
    FIELD_OF_VIEW_DEG,
    FRAME_FILL,
    LIFT_M,
    MAX_PIECES,
    MIN_HALF_WIDTH_M,
    camera_pose,
    mark_pieces,
)

CENTRE = np.array([0.45, 0.0, 0.1])


def _marks(t: np.ndarray, *, amount=1.0, radius=6e-4) -> np.ndarray:
    """A letter-like path sampled at `t`: a 30 mm line along u then one along v, with a
    gap (the tool up) between."""
    s = np.clip(t / t[-1], 0, 1)
    marks = np.zeros((len(t), size(Mark)))
    first = s < 0.45
    marks[:, index(Mark, "x")] = np.where(first, -0.015 + 0.03 * s / 0.45, 0.0)
    marks[:, index(Mark, "y")] = np.where(first, 0.0, -0.015 + 0.03 * (s - 0.55) / 0.45)
    drawing = first | (s > 0.55)
    marks[:, index(Mark, "radius")] = np.where(drawing, radius, 0.0)
    marks[:, index(Mark, "amount")] = np.where(drawing, amount, 0.0)
    return marks


@pytest.mark.parametrize("spec", ["plate", "tilted:30", "cylinder:0.08", "mesh"])
def test_the_mark_lies_on_the_work_piece_along_its_normal(spec, tmp_path):
    if spec == "mesh":  # a dome: a 0.25 m sphere's cap
        import trimesh

        trimesh.creation.icosphere(subdivisions=4, radius=0.25).export(tmp_path / "dome.obj")
        spec = f"mesh:{tmp_path / 'dome.obj'}"
    surface = make_surface(spec, CENTRE)
    t = np.arange(0.0, 4.0, 1e-3)
    marks = _marks(t)
    pieces = mark_pieces(marks, t, surface, "ink")
    assert pieces
    uvh = surface.coordinates(np.hstack([p.vertices for p in pieces]).T)
    np.testing.assert_allclose(uvh[:, 2], LIFT_M, atol=2e-5)  # on it, lifted by LIFT_M
    # within the drawn path's reach, widened by the mark's half width
    drawn = marks[marks[:, index(Mark, "amount")] > 0][:, :2]
    lo, hi = drawn.min(axis=0) - 1e-3, drawn.max(axis=0) + 1e-3
    assert np.all((uvh[:, :2] >= lo) & (uvh[:, :2] <= hi))
    for p in pieces:  # a valid mesh: faces index its vertices, colours in [0, 1]
        assert p.faces.dtype == np.int32 and p.faces.min() >= 0
        assert p.faces.max() < p.vertices.shape[1] == p.colors.shape[1]
        assert np.all((p.colors >= 0) & (p.colors <= 1))


def test_the_pieces_come_in_time_order_and_none_during_the_gap():
    surface = make_surface("plate", CENTRE)
    t = np.arange(0.0, 4.0, 1e-3)
    pieces = mark_pieces(_marks(t), t, surface, "ink", piece_s=0.25)
    times = [p.t for p in pieces]
    assert times == sorted(times) and times[0] == 0.0
    # the tool is up between 45 % and 55 % of the run: no piece starts inside the gap
    gap = [x for x in times if 0.45 * 4.0 + 0.25 <= x < 0.55 * 4.0 - 0.25]
    assert gap == []
    assert len(pieces) == pytest.approx(4.0 * 0.9 / 0.25, abs=2)


def test_a_long_run_is_decimated_into_few_pieces_and_few_vertices():
    surface = make_surface("plate", CENTRE)
    t = np.arange(0.0, 600.0, 1e-3)  # ten minutes at 1 kHz
    marks = _marks(t)
    pieces = mark_pieces(marks, t, surface, "ink", spacing_m=3e-4)
    assert len(pieces) <= MAX_PIECES
    vertices = sum(p.vertices.shape[1] for p in pieces)
    # two edges of one sample per 0.3 mm of the 60 mm path, and each piece's joints
    assert vertices <= 2 * (0.06 / 3e-4 + 2 * len(pieces) + 10)


def test_a_narrow_or_single_sample_mark_still_shows():
    surface = make_surface("plate", CENTRE)
    t = np.arange(0.0, 1.0, 1e-3)
    marks = np.zeros((len(t), size(Mark)))
    marks[500, index(Mark, "amount")] = 1.0  # one inked sample, no radius
    (piece,) = mark_pieces(marks, t, surface, "ink")
    span = np.ptp(surface.coordinates(piece.vertices.T)[:, :2], axis=0)
    assert span.max() >= 2 * MIN_HALF_WIDTH_M - 1e-9


def test_wear_is_shaded_by_its_depth():
    surface = make_surface("plate", CENTRE)
    t = np.arange(0.0, 2.0, 1e-3)
    marks = _marks(t)
    a = index(Mark, "amount")
    marks[:, a] *= np.linspace(1e-9, 1e-7, len(t))  # deeper as it goes
    pieces = mark_pieces(marks, t, surface, "wear")
    first, last = pieces[0].colors.mean(axis=1), pieces[-1].colors.mean(axis=1)
    assert last.sum() < first.sum()  # darker where deeper


def test_no_mark_no_pieces():
    surface = make_surface("plate", CENTRE)
    t = np.arange(0.0, 1.0, 1e-3)
    assert mark_pieces(np.zeros((len(t), size(Mark))), t, surface, "ink") == []


@pytest.mark.parametrize("spec", ["plate", "tilted:30"])
def test_the_camera_frames_the_mark_from_its_minus_v_side(spec):
    surface = make_surface(spec, CENTRE)
    uv = np.array([[-0.015, -0.02], [0.015, -0.02], [0.0, 0.02]])
    points = surface.point(uv)
    camera, target = camera_pose(surface, points)
    R_WF = surface.frames(surface.coordinates(target[None])[:, :2])[0]
    view = target - camera
    # above the work piece, on its -v side, looking at the mark's centre
    assert (camera - target) @ R_WF[:, 2] > 0 and (camera - target) @ R_WF[:, 1] < 0
    radius = np.max(np.linalg.norm(points - target, axis=1))
    half_height = np.linalg.norm(view) * math.tan(math.radians(FIELD_OF_VIEW_DEG) / 2)
    assert radius / half_height == pytest.approx(FRAME_FILL)
