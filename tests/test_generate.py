"""Hierarchical generation with the shipped models, and the robot command."""

import numpy as np
import pytest

from hcvae.demonstrator import TOUCH_STYLES, TOUCHES
from hcvae.generate import generate_letter
from hcvae.letters import LETTERS, glyph_strokes
from hcvae.preprocess import count_cycles
from hcvae.registry import (
    UnknownModelError,
    available_letters,
    available_touches,
    stroke_order_model,
    touch_model,
)
from hcvae.robot_command import to_robot_command


def test_every_letter_and_touch_is_shipped():
    assert available_letters() == list(LETTERS)  # capitals, then digits
    assert len(LETTERS) == 36  # the 26 capitals and the 10 digits
    assert available_touches() == sorted(TOUCHES)
    assert TOUCHES == ("pen-short", "pen-long", "grinding-short", "grinding-long")


def test_the_shipped_models_stay_under_40_mb():
    from hcvae.registry import PRETRAINED_DIR

    total = sum(p.stat().st_size for p in PRETRAINED_DIR.rglob("*") if p.is_file())
    assert total < 40e6


def test_shipped_touches_follow_the_shipped_recipe():
    """Each shipped touch model was trained with the whole schedule and the network
    `make train` gives it today (a recipe change without a retrain of the shipped models
    fails here), and
    records what retraining it bit for bit needs."""
    from hcvae.checkpoint import load_checkpoint
    from hcvae.pipeline import job_recipe, job_touch_config, model_schedule, touch_model_config
    from hcvae.registry import PRETRAINED_DIR
    from hcvae.training import schedule_dict

    for touch in TOUCHES:
        ck = load_checkpoint(PRETRAINED_DIR / f"touch_{touch}.pt")
        want = schedule_dict(model_schedule("touch", "fast", None, job_recipe(touch, True)))
        assert ck.provenance["schedule"] == want, touch
        network = touch_model_config(ck.model.config.seq_len, job_touch_config(True))
        assert ck.model.config == network, touch  # and the recipe's network
        assert ck.provenance["data"] == "synthetic demonstrator, seed 0"
        for key in ("torch", "threads", "cpu"):
            assert ck.provenance[key], (touch, key)
        assert "family" in ck.provenance["cpu"], touch  # the CPU generation, not only its name


def test_the_shipped_touches_record_their_demonstrations_force_change_range(tmp_path):
    """The decoder clips a label's force change to this range (`force_change_range_n`)."""
    from hcvae.demonstrator import write_dataset
    from hcvae.preprocess import touch_demos
    from hcvae.recording import load_folder
    from hcvae.training import force_change_range

    data = write_dataset(tmp_path, seed=0, letters=("A",))
    for touch in TOUCHES:
        tm = touch_model(touch)
        want = force_change_range(touch_demos(load_folder(data / "touch" / touch)))
        np.testing.assert_allclose(tm.force_change_range_n, want, rtol=0, atol=1e-9)


def test_a_force_change_beyond_the_demonstrations_is_a_ramp_not_extrapolated():
    """The network sees a label's force change only within the demonstrations' range; the
    rest is a ramp on the force, and the path is that of the range's edge."""
    tm = touch_model("pen-short")
    lo, hi = tm.force_change_range_n
    assert -0.5 < lo < 0 < hi < 0.5  # the demonstrations' own
    edge, beyond = (tm.decode(np.array([[0.01, 0.004, f]]))[0] for f in (hi, 0.7))
    np.testing.assert_array_equal(beyond[:, :2], edge[:, :2])
    tau = np.linspace(0.0, 1.0, tm.seq_len)
    np.testing.assert_allclose(beyond[:, 2], edge[:, 2] + tau * (0.7 - hi), atol=1e-9)
    assert abs(beyond[-1, 2] - 0.7) < 0.05  # the end point still follows the label
    # inside the range, as without it (checkpoints written before it decode every label)
    import dataclasses

    from hcvae.adapters import TouchModel

    inside = np.array([[0.01, 0.004, 0.5 * hi]])
    norm = {k: v for k, v in tm.checkpoint.normalization.items() if k != "force_change_range_n"}
    legacy = TouchModel(dataclasses.replace(tm.checkpoint, normalization=norm))
    assert legacy.force_change_range_n == (-np.inf, np.inf)
    np.testing.assert_array_equal(legacy.decode(inside), tm.decode(inside))


@pytest.mark.parametrize("touch", TOUCHES)
def test_a_line_shorter_than_any_demonstration_is_the_shortest_one_made_smaller(touch):
    """Below the shortest demonstrated line the network is not asked to extrapolate: the
    touch is its decode at that length in the line's direction, scaled to the line's
    length in the plane (the force as it is), and it ends on the line."""
    tm = touch_model(touch)
    shortest = tm.length_range_m[0]
    d = np.array([np.cos(0.7), np.sin(0.7)])
    z = tm.sample_latent(np.random.default_rng(3), 1)
    fc = 0.5 * tm.force_change_range_n[1]  # a force change the touch was shown
    at_shortest = tm.decode(np.array([[*(shortest * d), fc]]), z)[0]
    for length in (0.25 * shortest, 0.6 * shortest):
        short = tm.decode(np.array([[*(length * d), fc]]), z)[0]
        np.testing.assert_allclose(short[:, :2], at_shortest[:, :2] * length / shortest, atol=1e-12)
        np.testing.assert_array_equal(short[:, 2], at_shortest[:, 2])
        assert np.linalg.norm(short[-1, :2] - length * d) < 0.1 * length
    # continuous at the shortest length, and untouched above it
    just_under = tm.decode(np.array([[*(0.999 * shortest * d), fc]]), z)[0]
    np.testing.assert_allclose(just_under[:, :2], at_shortest[:, :2], atol=0.01 * shortest)
    longer = np.array([[*(1.5 * shortest * d), fc]])
    shown, shrink = tm.shown_labels(longer)
    np.testing.assert_array_equal(shown, longer)
    assert shrink.tolist() == [1.0]
    # a line of no length: the touch presses where it is
    dot = tm.decode(np.zeros((1, 3)), z)[0]
    np.testing.assert_array_equal(dot[:, :2], 0.0)


@pytest.mark.parametrize("touch", TOUCHES)
def test_every_shipped_touch_draws_a_line_whatever_force_change_it_is_asked(touch):
    """A letter's line asks for force changes no touch demonstration has (touchdown to
    writing force); the shipped touches stay within the fit check's limit on them."""
    from hcvae.data_report import LINE_DEVIATION_LIMIT
    from hcvae.tool import tool_spec

    tm = touch_model(touch)
    shortest = tm.length_range_m[0]
    top = tool_spec(tm.tool).force_range_n[1]
    for length in (0.4 * shortest, shortest, tm.length_range_m[1]):
        for angle in np.deg2rad(np.arange(0, 360, 45)):
            d = np.array([np.cos(angle), np.sin(angle)])
            for dfz in (-top, *tm.force_change_range_n, 0.0, top):
                xy = tm.decode(np.array([[*(length * d), dfz]]))[0, :, :2]
                across = np.abs(xy[:, 0] * d[1] - xy[:, 1] * d[0]).max()
                assert across < LINE_DEVIATION_LIMIT * max(length, shortest), (length, dfz)


@pytest.mark.parametrize("touch", TOUCHES)
@pytest.mark.parametrize("char", LETTERS)
def test_generation_of_every_shipped_letter_and_touch(char, touch):
    from scipy.spatial import cKDTree

    from hcvae.strokes import at_fractions

    letter = generate_letter(char, touch)
    ref = glyph_strokes(char)
    assert len(letter.strokes) == len(ref)
    for s, path in zip(letter.strokes, ref, strict=True):
        assert np.all(np.isfinite(s.xyf)) and np.all(np.diff(s.t) > 0)
        # the stroke starts at VAE_point's start, ends near its end, near the glyph's
        np.testing.assert_allclose(s.xyf[0, :2], s.start[:2], atol=1e-3)
        assert np.linalg.norm(s.xyf[-1, :2] - s.end[:2]) < 3e-3
        a, b = path[0], path[-1]
        assert np.linalg.norm(s.start[:2] - a) < 5e-3 and np.linalg.norm(s.end[:2] - b) < 5e-3
        # its lines follow the glyph's stroke, curves included
        via = at_fractions(s.via[:, :2], np.linspace(0, 1, 200))
        dense = at_fractions(path, np.linspace(0, 1, 400))
        assert cKDTree(dense).query(via)[0].max() < 3e-3
        assert 0.1 < np.median(s.xyf[:, 2]) < 10.0


def test_grinding_presses_harder_than_the_pen():
    pen = np.concatenate([s.xyf[:, 2] for s in generate_letter("W", "pen-short").strokes])
    grind = np.concatenate([s.xyf[:, 2] for s in generate_letter("W", "grinding-short").strokes])
    assert np.median(grind) > 2.0 * np.median(pen)


@pytest.mark.parametrize("touch", TOUCHES)
def test_the_touch_reciprocates(touch):
    tm = touch_model(touch)
    lo, hi = tm.length_range_m
    labels = np.array(
        [[np.cos(a) * (lo + hi) / 2, np.sin(a) * (lo + hi) / 2, 0.0] for a in (0.2, 1.3, 2.9)]
    )
    cycles = [count_cycles(t) for t in tm.decode(labels)]
    want = TOUCH_STYLES[touch].cycles
    assert all(abs(c - want) <= 2 for c in cycles), cycles


@pytest.fixture(scope="module")
def shipped_demos():
    """The demonstrations the shipped touches were trained on (the demonstrator, seed 0)."""
    from hcvae.demonstrator import touch_draws

    return touch_draws([0], TOUCHES)


@pytest.mark.parametrize("touch", TOUCHES)
def test_the_touch_draws_its_demonstrations_swing_at_every_length(touch, shipped_demos):
    """From the shortest third of the demonstrations to the longest, the stroke drawn at z
    = the mean swings as wide as they do (a small letter's strokes are drawn as the
    shortest demonstration scaled down, so the short end sets its marks' width)."""
    from hcvae.adapters import swing_by_length

    parts = swing_by_length(touch_model(touch), shipped_demos[touch].trajectories)
    assert [p["demonstrations"] for p in parts] == [10, 10, 10]
    assert parts[0]["lengths_m"][1] <= parts[1]["lengths_m"][0]  # sorted by length
    ratios = [p["ratio"] for p in parts]
    assert all(0.8 <= r <= 1.25 for r in ratios), ratios


def _wavy(ends: np.ndarray, amplitude: float) -> np.ndarray:
    """Strokes to `ends` (B, 2+), each swinging `amplitude` [m] across its line 5 times."""
    tau = np.linspace(0, 1, 100)[None, :, None]
    ends = np.asarray(ends)[:, None, :2]
    normal = np.stack([-ends[..., 1], ends[..., 0]], -1) / np.linalg.norm(ends, axis=-1)[..., None]
    xy = tau * ends + amplitude * np.sin(2 * np.pi * 5 * tau) * normal
    return np.concatenate([xy, np.zeros_like(tau).repeat(len(ends), 0)], -1)


def test_swing_by_length_compares_each_length_third_with_the_demonstrations():
    from hcvae.adapters import swing_by_length

    angles = np.linspace(0, 6, 9)
    lengths = np.linspace(0.01, 0.03, 9)
    ends = np.c_[lengths * np.cos(angles), lengths * np.sin(angles)]
    demos = _wavy(ends, 1e-3)

    class HalfSwing:  # draws every stroke with half the demonstrations' swing
        def decode(self, labels):
            return _wavy(labels, 0.5e-3)

    parts = swing_by_length(HalfSwing(), demos)
    assert [p["demonstrations"] for p in parts] == [3, 3, 3]
    lengths = np.array([p["lengths_m"] for p in parts])
    np.testing.assert_allclose(lengths, [[0.01, 0.015], [0.0175, 0.0225], [0.025, 0.03]])
    assert [p["ratio"] for p in parts] == pytest.approx([0.5, 0.5, 0.5], rel=0.02)
    # the cubic that takes out the progress along the line takes a little of the swing
    assert parts[0]["demonstrated_swing_m"] == pytest.approx(1e-3 / np.sqrt(2), rel=0.05)


def test_seeded_generation_is_reproducible_and_varies():
    a, b = generate_letter("A", "short", seed=4), generate_letter("A", "short", seed=4)
    c = generate_letter("A", "short", seed=5)
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.allclose(a.points, c.points)
    z0 = generate_letter("A", "short")
    np.testing.assert_array_equal(z0.points, stroke_order_model("A").decode())


def test_unknown_names_list_the_available_ones():
    with pytest.raises(UnknownModelError, match=r"character 'q'; glyphs available: A B C"):
        generate_letter("q", "short")
    with pytest.raises(
        UnknownModelError,
        match=r"touch model 'soft'; available: grinding-long.*short \(= pen-short\)",
    ):
        generate_letter("A", "soft")


def test_robot_command_is_continuous_at_1ms():
    letter = generate_letter("A", "pen-short")
    cmd = to_robot_command(letter.strokes)
    np.testing.assert_allclose(np.diff(cmd.t), 1e-3)
    assert cmd.paper_channels().shape == (len(cmd.t), 5)
    step = np.linalg.norm(np.diff(cmd.position, axis=0), axis=1)
    assert step.max() < 2e-4  # under 0.2 m/s for 1 ms
    drawing = cmd.stroke >= 0
    assert set(np.unique(cmd.stroke)) == {-1, 0, 1, 2}
    np.testing.assert_array_equal(cmd.position[drawing, 2], 0.0)  # on the surface
    assert cmd.position[~drawing, 2].max() == pytest.approx(0.005)  # pen-up lift
    assert np.all(cmd.force[~drawing] <= cmd.force[drawing].max())
    assert np.all(cmd.force >= 0) and cmd.force[0] == 0.0 and cmd.force[-1] == 0.0
    # the velocity is the position's derivative
    v_fd = np.gradient(cmd.position[:, 0], cmd.t)
    assert (
        np.sqrt(np.mean((v_fd - cmd.velocity[:, 0]) ** 2)) < 0.05 * np.abs(cmd.velocity[:, 0]).max()
    )


def test_one_seed_gives_the_latents_of_both_levels():
    """latents_for_seed: reproducible, z_point independent of how many touch pieces are
    drawn, z_traj one row per piece, and None for no seed."""
    from hcvae.decode import latents_for_seed

    letter, touch = stroke_order_model("A"), touch_model("pen-short")
    a = latents_for_seed(5, letter=letter, touch=touch, num_pieces=3)
    b = latents_for_seed(5, letter=letter)
    c = latents_for_seed(5, touch=touch, num_pieces=3)
    np.testing.assert_array_equal(a.z_point, b.z_point)
    np.testing.assert_array_equal(a.z_traj, c.z_traj)
    assert a.z_traj.shape == (3, len(touch.latent_mean)) and b.z_traj is None
    assert not np.allclose(latents_for_seed(6, letter=letter).z_point, a.z_point)
    none = latents_for_seed(None, letter=letter, touch=touch, num_pieces=3)
    assert none.z_point is None and none.z_traj is None
    with pytest.raises(ValueError, match=r"z_traj has 2 rows for \d+ touch pieces"):
        from hcvae.decode import hierarchical_decode

        points = stroke_order_model("A").decode()
        hierarchical_decode(points, touch, z_traj=a.z_traj[:2])


def test_touch_latents_draw_one_row_per_touch_piece_of_the_points():
    """touch_latents: the seed's z_traj for as many pieces as the points' strokes take
    (a stroke longer than the touch's demonstrations is several), the rows the same as
    latents_for_seed draws for that count, and None for no seed."""
    from hcvae.decode import latents_for_seed, stroke_pieces, touch_latents

    touch = touch_model("pen-short")
    points = stroke_order_model("A").decode().copy()
    points[0, 3:5] = points[0, :2] + [2.5 * touch.length_range_m[1], 0.0]  # a long line
    pieces = stroke_pieces(points, touch)
    assert pieces[0] >= 3 and sum(pieces) > len(points)
    z = touch_latents(4, touch, points.ravel())  # a flat stroke-points vector, as a port
    assert z.shape == (sum(pieces), len(touch.latent_mean))
    np.testing.assert_array_equal(
        z, latents_for_seed(4, touch=touch, num_pieces=sum(pieces)).z_traj
    )
    assert touch_latents(None, touch, points) is None
