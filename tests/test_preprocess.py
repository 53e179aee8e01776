"""Preprocessing: segmentation on a recording with known strokes, resampling, augmentation."""

import numpy as np
import pytest

from hcvae.demonstrator import TOUCH_STYLES, touch_path
from hcvae.letters import glyph
from hcvae.preprocess import (
    contact_segments,
    count_cycles,
    letter_points,
    offset_to_start,
    resample,
    rotate_xy,
    rotation_augment,
    stroke_points,
    touch_demos,
)
from hcvae.recording import COLUMNS, Recording, load_folder


def _known_recording():
    """Three strokes: contact on rows [10, 30), [50, 61), [80, 120) of 140."""
    n = 140
    data = np.zeros((n, len(COLUMNS)))
    data[:, 0] = np.arange(n) * 0.008
    data[:, 1] = np.arange(n) * 1e-4  # x grows with the row
    data[:, 2] = -np.arange(n) * 2e-4
    for a, b, f in ((10, 30, 1.0), (50, 61, 0.6), (80, 120, 1.4)):
        data[a:b, 9] = f
    data[70:72, 9] = 1.0  # a 16 ms blip: noise, not a stroke
    data[40, 9] = 0.2  # under the 0.25 N threshold
    return Recording(data, "known.csv")


def test_segmentation_finds_the_known_strokes():
    rec = _known_recording()
    segs = contact_segments(rec)
    assert [(s.start, s.stop) for s in segs] == [(10, 30), (50, 61), (80, 120)]
    pts = stroke_points(rec)
    assert pts.shape == (3, 6)
    np.testing.assert_allclose(pts[:, 0], [10e-4, 50e-4, 80e-4])  # start x
    np.testing.assert_allclose(pts[:, 3], [29e-4, 60e-4, 119e-4])  # end x
    np.testing.assert_allclose(pts[:, 2], [1.0, 0.6, 1.4])  # force at the start


def test_demonstrated_letters_have_their_glyph_strokes(dataset):
    points = letter_points(load_folder(dataset / "letters" / "A"))
    assert points.shape == (6, 3, 6)
    ref = glyph("A")
    mean = points.mean(axis=0)
    # each stroke's start and end lie near the glyph's (the person varies a few mm)
    np.testing.assert_allclose(mean[:, [0, 1]], ref[:, 0], atol=3e-3)
    np.testing.assert_allclose(mean[:, [3, 4]], ref[:, 1], atol=3e-3)
    assert np.all(points[..., [2, 5]] > 0.25)


def test_touch_demos_are_offset_and_resampled(dataset):
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    assert demos.trajectories.shape == (9, 100, 3)
    np.testing.assert_array_equal(demos.trajectories[:, 0], 0.0)  # eq. (4)
    lo, hi = TOUCH_STYLES["pen-short"].length_range_m
    assert np.all((demos.lengths_m > lo - 2e-3) & (demos.lengths_m < hi + 2e-3))


def test_rotation_augmentation_gives_18_copies():
    traj = offset_to_start(np.cumsum(np.ones((5, 100, 3)) * 1e-4, axis=1))
    aug = rotation_augment(traj, 20.0)
    assert aug.shape == (90, 100, 3)
    # rotations keep lengths and force
    np.testing.assert_allclose(
        np.linalg.norm(aug[:, -1, :2], axis=1), np.linalg.norm(traj[0, -1, :2])
    )
    np.testing.assert_allclose(aug[..., 2], np.tile(traj[..., 2], (18, 1)))


def test_resample_keeps_the_end_points():
    t = np.linspace(0, 2.0, 251)
    xyf = np.c_[np.sin(t), t, np.ones_like(t)]
    out = resample(t, xyf, 100)
    assert out.shape == (100, 3)
    np.testing.assert_allclose(out[[0, -1]], xyf[[0, -1]], atol=2e-3)


@pytest.mark.parametrize("name", list(TOUCH_STYLES))
def test_cycle_count_of_a_clean_touch(name):
    style = TOUCH_STYLES[name]
    xy, force = touch_path(style, np.mean(style.length_range_m), 0.3, 400, np.random.default_rng(0))
    traj = offset_to_start(resample(np.linspace(0, 1, 400), np.c_[xy, force], 100))
    assert abs(count_cycles(traj) - style.cycles) <= 1


def test_swing_amplitude_is_the_rms_of_the_back_and_forth_on_either_axis():
    from hcvae.preprocess import reciprocation, swing_amplitude

    tau = np.linspace(0, 1, 200)
    wave = 1e-3 * np.sin(2 * np.pi * 6 * tau)  # 6 cycles, 1 mm amplitude: RMS 1 / sqrt 2 mm
    along = np.c_[0.02 * tau, np.zeros_like(tau)]
    across = rotate_xy(np.c_[along, np.zeros_like(tau)] + np.c_[0 * tau, wave, 0 * tau], 0.7)
    assert swing_amplitude(across) == pytest.approx(1e-3 / np.sqrt(2), rel=0.03)
    grind = np.c_[0.02 * tau + wave, np.zeros_like(tau), np.zeros_like(tau)]  # along the line
    assert swing_amplitude(grind) == pytest.approx(1e-3 / np.sqrt(2), rel=0.03)
    assert all(abs(count_cycles(t) - 6) <= 1 for t in (across, grind))
    assert reciprocation(across).shape == (200,)
    straight = np.c_[0.02 * tau, 0.01 * tau**2, np.zeros_like(tau)]  # no back-and-forth
    assert swing_amplitude(straight) < 1e-6
