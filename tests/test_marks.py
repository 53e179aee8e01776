"""The plate's marks (app level): the mark model that a run applies to its logged
contact after the run, the plate's picture and mark completeness."""

import numpy as np
import pytest

from drake_systems.signals import Contact, Mark, index, size
from drake_systems.station import p_WPlate
from hcvae.tool import tool_spec
from hcvae_app.marks import MODES, MarkImage, MarkModel, completeness


def _contact(xy, force=1.0, area=4e-7):
    c = Contact(np.zeros(size(Contact)))
    c.fz, c.area, c.num_hydroelastic = force, area, 1
    c.cx, c.cy, c.cz = p_WPlate[0] + xy[0], p_WPlate[1] + xy[1], p_WPlate[2]
    return c[:]


def _marks(model, contacts):
    """The marks of contact samples in order, as a run's log gives them."""
    return model.marks_of(np.array(contacts))


def test_mark_map_inks_a_known_contact():
    dut = MarkModel(p_WCenter=p_WPlate, mode="ink")
    image = MarkImage(size_m=0.02, pixels=100)
    mark = _marks(dut, [_contact([0.005, -0.003])])[0]
    want = Mark(np.zeros(size(Mark)))
    want.x, want.y, want.radius, want.amount = 0.005, -0.003, np.sqrt(4e-7 / np.pi), 1.0
    np.testing.assert_allclose(mark, want[:])
    img = image.rasterize(mark[None], "ink")
    rows, cols = np.nonzero(img)
    x = (cols + 0.5) * image.pixel_m - 0.01
    y = (rows + 0.5) * image.pixel_m - 0.01
    assert img.max() == 1.0
    assert np.allclose([x.mean(), y.mean()], [0.005, -0.003], atol=image.pixel_m)
    assert len(rows) * image.pixel_m**2 == pytest.approx(4e-7, rel=0.5)  # the patch's area
    # a light touch (under the ink pressure) leaves nothing
    light = _marks(dut, [_contact([0.0, 0.0], force=0.01, area=4e-7)])[0]
    assert Mark(light).amount == 0.0 and image.rasterize(light[None], "ink").max() == 0.0
    # no contact, no mark
    assert np.all(_marks(dut, [_contact([0.005, -0.003]), np.zeros(size(Contact))])[1] == 0.0)


def test_mark_map_wear_follows_archard():
    k = 1e-9
    dut = MarkModel(p_WCenter=p_WPlate, mode="wear", wear_coefficient_per_pa=k)
    # slides 0.1 mm per sample at 2 N over 1 mm^2: the first touch removes nothing yet
    marks = _marks(dut, [_contact([x, 0.0], force=2.0, area=1e-6) for x in (0.0, 1e-4, 2e-4)])
    np.testing.assert_allclose(
        marks[:, index(Mark, "amount")], [0.0, k * 2e6 * 1e-4, k * 2e6 * 1e-4], rtol=1e-9
    )
    img = MarkImage(size_m=0.02, pixels=100).rasterize(marks, "wear")
    # the pixel under all three patches: two sliding steps of dh = k p ds
    assert img.max() == pytest.approx(2 * k * (2.0 / 1e-6) * 1e-4, rel=1e-9)


def test_mark_completeness_measures_the_covered_path():
    """A 20 mm stroke inked over its first 15 mm only is covered to 16 mm (the 1 mm
    tolerance): 80 % complete; pen-up rows of NaN between strokes add no length."""
    dut = MarkModel(p_WCenter=p_WPlate, mode="ink")
    marks = _marks(dut, [_contact([x, 0.0]) for x in np.arange(0.0, 0.0151, 2e-4)])
    path = np.c_[np.linspace(0.0, 0.02, 201), np.zeros(201)]  # in the plate frame
    assert completeness(marks, path) == pytest.approx(0.80, abs=0.01)
    assert completeness(marks, path[:100]) == pytest.approx(1.0)
    # a second, unmarked stroke of the same length, after a pen-up break
    other = path + [0.0, 0.01]
    both = np.vstack([path, np.full((3, 2), np.nan), other])
    assert completeness(marks, both) == pytest.approx(0.40, abs=0.01)
    assert completeness(np.zeros((5, size(Mark))), path) == 0.0  # no ink at all
    assert completeness(marks, path[:1]) == 1.0  # a path of no length


def test_the_tool_picks_the_mark_and_unknown_modes_are_refused():
    assert tool_spec("pen").mark_mode == "ink" and tool_spec("grinder").mark_mode == "wear"
    assert all(tool_spec(t).mark_mode in MODES for t in ("pen", "grinder"))
    with pytest.raises(ValueError, match="unknown mode 'paint'"):
        MarkModel(p_WCenter=p_WPlate, mode="paint")


def test_force_tracking_recovers_the_gain_and_the_lag_of_an_oscillation():
    """A measured force that is the reference's 6 Hz oscillation at 0.4 of its size and
    20 ms late, with noise: the frequency, gain, lag and a high correlation come back; a
    log without strokes long enough gives none."""
    from hcvae_app.metrics import force_tracking

    rng = np.random.default_rng(0)
    t = np.arange(0.0, 6.0, 1e-3)
    stroke = np.where((t > 0.5) & (t < 2.5), 0, np.where((t > 3.0) & (t < 5.5), 1, -1))
    ref = 1.0 + 0.1 * np.sin(2 * np.pi * 6.0 * t)
    measured = 1.0 + 0.04 * np.sin(2 * np.pi * 6.0 * (t - 0.02)) + rng.normal(0, 0.005, len(t))
    ft = force_tracking({"t": t, "stroke": stroke, "fz": measured, "fz_cmd": ref})
    assert ft["frequency_hz"] == pytest.approx(6.0, abs=0.3)
    assert ft["gain"] == pytest.approx(0.4, rel=0.1)
    assert ft["lag_s"] == pytest.approx(0.02, abs=0.003) and ft["correlation"] > 0.9
    short = np.where((t > 0.5) & (t < 0.7), 0, -1)
    assert force_tracking({"t": t, "stroke": short, "fz": measured, "fz_cmd": ref}) is None


@pytest.mark.parametrize("mode", ["ink", "wear"])
def test_the_raster_is_every_pixel_within_each_marks_radius(mode):
    """The compiled raster against numpy, pixel by pixel, on overlapping marks of
    random sizes (some under half a pixel: the nearest pixel still) and amounts (some
    0: no mark)."""
    rng = np.random.default_rng(5)
    image = MarkImage(size_m=0.02, pixels=80)
    marks = np.zeros((300, size(Mark)))
    marks[:, index(Mark, "x")], marks[:, index(Mark, "y")] = rng.uniform(-0.012, 0.012, (2, 300))
    marks[:, index(Mark, "radius")] = rng.uniform(0, 1e-3, 300)
    marks[:, index(Mark, "amount")] = rng.choice([0.0, 0.5, 1.0, 2e-6], 300)
    c = image.centres_m
    expected = np.zeros((image.pixels, image.pixels))
    for m in marks[marks[:, index(Mark, "amount")] > 0]:
        x, y, amount = m[index(Mark, "x")], m[index(Mark, "y")], m[index(Mark, "amount")]
        r = max(m[index(Mark, "radius")], 0.5 * image.pixel_m)
        inside = (c[None, :] - x) ** 2 + (c[:, None] - y) ** 2 <= r * r
        if mode == "ink":
            expected[inside] = np.maximum(expected[inside], amount)
        else:
            expected[inside] += amount
    assert np.array_equal(image.rasterize(marks, mode), expected)
    assert expected.any()
    with pytest.raises(ValueError, match="unknown mode"):
        image.rasterize(marks, "paint")
