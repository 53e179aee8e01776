"""Model level: cross-validation on demonstrations never seen (hcvae.training's folds and
bench/bench_unseen.py's bookkeeping)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hcvae.models import TouchCVAEConfig
from hcvae.preprocess import touch_demos
from hcvae.recording import load_folder
from hcvae.training import (
    TOUCH_SCHEDULES,
    demonstration_errors,
    fold_split,
    pool_folds,
    train_without_fold,
)

# a few steps: these tests check what is scored on which demonstrations, not how well
TINY = dataclasses.replace(TOUCH_SCHEDULES["fast"], steps=10, eval_every=10, lr=3e-3, bf16=False)


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_unseen")


def test_every_demonstration_is_held_out_exactly_once():
    folds = fold_split(11, 5, seed=3)
    assert [len(f) for f in folds] == [3, 2, 2, 2, 2]
    assert sorted(np.concatenate(folds).tolist()) == list(range(11))
    assert [f.tolist() for f in fold_split(11, 5, seed=3)] == [f.tolist() for f in folds]
    assert [f.tolist() for f in fold_split(11, 5, seed=4)] != [f.tolist() for f in folds]
    with pytest.raises(ValueError, match="at least 2 folds"):
        fold_split(10, 1)
    with pytest.raises(ValueError, match="too few"):
        fold_split(3, 2)  # a fold of 2 would leave one to train on
    with pytest.raises(ValueError, match="too few"):
        fold_split(4, 5)


def test_demonstrator_draws_are_the_files_a_training_reads(dataset):
    from hcvae.demonstrator import touch_draws

    draws = touch_draws([7, 8], ("pen-short",), touch_repetitions=3)["pen-short"]
    seed7 = touch_demos(load_folder(dataset / "touch" / "pen-short"))  # the fixture: seed 7
    n = len(seed7.trajectories)
    assert len(draws.trajectories) == 2 * n
    np.testing.assert_array_equal(draws.trajectories[:n], seed7.trajectories)
    assert not np.allclose(draws.trajectories[n:], seed7.trajectories)
    assert draws.sources[0] == "seed7/" + Path(seed7.sources[0]).name
    assert draws.sources[n].startswith("seed8/")


def test_a_fold_trains_without_its_demonstrations_and_scores_on_them(dataset):
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    held = fold_split(len(demos.trajectories), 3, seed=0)[1]
    fold = train_without_fold(demos, 1, 3, schedule=TINY, seed=0, config=TouchCVAEConfig(hidden=32))
    assert fold["held_out"] == [demos.sources[i] for i in held]
    assert fold["trained_on"] == len(demos.trajectories) - len(held)
    assert fold["unseen"]["demonstrations"] == len(held)
    for decoded in ("reconstruction", "z_mean"):
        e = fold["unseen"][decoded]
        assert 0 < e["position_rmse_m"] < 0.05 and 0 < e["force_rmse_n"] < 10


def test_held_out_rotations_score_as_the_training_set_itself(dataset):
    """Why the unseen figure exists: the encoder is rotation-invariant, so the training
    demonstrations rotated between the training directions reconstruct as well as the
    training set; and the unseen figure is the same measure on other demonstrations."""
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    from hcvae.training import train_touch

    r = train_touch(demos, schedule=TINY, seed=0, progress=False, config=TouchCVAEConfig(hidden=32))
    train, held = r.metrics["train"], r.metrics["heldout_rotations"]
    for key in ("position_rmse_m", "force_rmse_n"):
        assert held[key] == pytest.approx(train[key], rel=0.01)
    scale = np.asarray(r.normalization["scale"])
    own = demonstration_errors(r.model, demos.trajectories, scale, np.asarray(r.latent["mean"]))
    assert own["demonstrations"] == len(demos.trajectories)
    for key in ("position_rmse_m", "force_rmse_n"):
        assert own["reconstruction"][key] == pytest.approx(held[key], rel=1e-6)
        assert own["z_mean"][key] == pytest.approx(r.metrics["heldout_rotations_z_mean"][key])


def _fold(count, position, force, z_position=1.0, z_force=2.0, fold=0):
    unseen = {
        "demonstrations": count,
        "reconstruction": {"position_rmse_m": position, "force_rmse_n": force},
        "z_mean": {"position_rmse_m": z_position, "force_rmse_n": z_force},
    }
    figures = {"position_rmse_m": 0.1, "force_rmse_n": 0.2}
    return {
        "fold": fold,
        "trained_on": 8,
        "unseen": unseen,
        "train": figures,
        "heldout_rotations": figures,
    }


def test_folds_pool_over_every_demonstration():
    pooled = pool_folds([_fold(3, 1.0, 0.0), _fold(1, 3.0, 4.0)])
    assert pooled["demonstrations"] == 4
    assert pooled["reconstruction_position_rmse_m"] == pytest.approx(np.sqrt((3 + 9) / 4))
    assert pooled["reconstruction_force_rmse_n"] == pytest.approx(np.sqrt(16 / 4))
    assert pooled["reconstruction_position_rmse_m_worst_fold"] == 3.0
    assert pooled["z_mean_force_rmse_n"] == pytest.approx(2.0)
    assert pooled["heldout_rotations_position_rmse_m_mean"] == pytest.approx(0.1)


def test_bad_arguments_are_one_line_and_exit_2(bench, dataset, tmp_path, capsys):
    out = tmp_path / "unseen.json"
    data = ["--data", str(dataset)]
    assert bench.main([*data, "--folds", "1", "--out", str(out)]) == 2
    assert bench.main([*data, "--touches", "no-such", "--out", str(out)]) == 2
    assert bench.main(["--data", str(tmp_path / "none"), "--out", str(out)]) == 2
    # the fixture's 9 demonstrations of a touch cannot make 10 folds
    assert bench.main([*data, "--folds", "10", "--out", str(out)]) == 2
    assert bench.main([*data, "--steps", "0", "--out", str(out)]) == 2
    assert bench.main([*data, "--fresh", "2", "--out", str(out)]) == 2
    assert bench.main(["--repetitions", "0", "--out", str(out)]) == 2
    assert bench.main([*data, "--touch-config", '{"encoder_frames_per_step": 7}']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 8 and all(line.startswith("error: ") for line in err), err
    assert "at least 2 folds" in err[0] and "unknown touch 'no-such'" in err[1]
    assert "too few" in err[3] and "--steps" in err[4]
    assert "not with --data" in err[5] and "--repetitions" in err[6]
    assert "not a multiple" in err[7]
    assert not out.exists()


def test_a_summary_judges_the_pooled_unseen_figure_against_the_targets(bench):
    ok = bench.summarize("t", [_fold(2, 4e-4, 0.04)], {})
    over = bench.summarize("t", [_fold(2, 4e-4, 0.04), _fold(2, 6e-4, 0.04, fold=1)], {})
    assert ok["unseen_meets_targets"] and not over["unseen_meets_targets"]


@pytest.mark.slow  # Ray and two trainings of Table I's network (make test-slow)
def test_the_bench_cross_validates_a_users_folder(bench, dataset, tmp_path):
    import json

    out = tmp_path / "unseen.json"
    args = ["--data", str(dataset), "--touches", "pen-short", "--folds", "3", "--steps", "3"]
    assert bench.main([*args, "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    (touch,) = result["touches"]
    assert touch["touch"] == "pen-short" and touch["schedule"]["steps"] == 3
    assert [f["fold"] for f in touch["folds"]] == [0, 1, 2]
    held = [s for f in touch["folds"] for s in f["held_out"]]
    assert len(held) == len(set(held)) == touch["demonstrations"] == 9
    assert touch["reconstruction_position_rmse_m"] > 0 and touch["z_mean_force_rmse_n"] > 0
    assert touch["trained_on_mean"] == 6
    assert touch["model"] == {}  # a user's folder: Table I's network


@pytest.mark.slow  # Ray and a training of the shipped network (make test-slow)
def test_the_bench_scores_the_demonstrators_touch_on_fresh_draws(bench, tmp_path):
    import json

    from hcvae.demonstrator import TOUCH_ANGLES_DEG, TOUCH_REPETITIONS

    out = tmp_path / "unseen.json"
    args = ["--touches", "pen-short", "--fresh", "2", "--repetitions", "2", "--steps", "3"]
    assert bench.main([*args, "--out", str(out)]) == 0
    (touch,) = json.loads(out.read_text())["touches"]
    from hcvae.pipeline import SHIPPED_TOUCH_CONFIG

    assert touch["model"] == SHIPPED_TOUCH_CONFIG  # the shipped recipe's network
    assert touch["trained_on_mean"] == 2 * len(TOUCH_ANGLES_DEG)
    per_draw = TOUCH_REPETITIONS * len(TOUCH_ANGLES_DEG)
    assert touch["demonstrations"] == 2 * per_draw
    (fold,) = touch["folds"]
    assert [s.split("/")[0] for s in fold["held_out"]] == ["seed1"] * per_draw + [
        "seed2"
    ] * per_draw
