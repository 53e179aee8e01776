"""Model level: short training runs lower the loss; the pipeline trains from a data folder."""

import dataclasses
import json

import numpy as np
import pytest

from hcvae.checkpoint import load_checkpoint
from hcvae.models import TouchCVAEConfig
from hcvae.pipeline import train_models
from hcvae.preprocess import letter_points, touch_demos
from hcvae.recording import RecordingError, load_folder
from hcvae.training import POINT_SCHEDULES, TOUCH_SCHEDULES, train_stroke_order, train_touch


def test_stroke_order_training_lowers_the_loss(dataset):
    points = letter_points(load_folder(dataset / "letters" / "A"))
    sched = dataclasses.replace(POINT_SCHEDULES["fast"], steps=300, eval_every=50)
    r = train_stroke_order(points, schedule=sched, seed=0, progress=False)
    recon = r.history["recon"]
    assert np.mean(recon[-20:]) < 0.2 * np.mean(recon[:20])
    assert r.history["eval"][-1] < r.history["eval"][0]
    assert r.metrics["active_units"] >= 1  # the decoder reads z: not collapsed


def test_touch_training_lowers_the_loss(dataset):
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    sched = dataclasses.replace(
        TOUCH_SCHEDULES["fast"], steps=60, batch_size=16, eval_every=20, lr=3e-3
    )
    r = train_touch(
        demos, schedule=sched, seed=0, progress=False, config=TouchCVAEConfig(hidden=32)
    )
    recon = r.history["recon"]
    assert np.mean(recon[-10:]) < 0.5 * np.mean(recon[:10])
    assert r.normalization["length_range_m"][0] < r.normalization["length_range_m"][1]
    # the demonstrations' own force change, start to end, which the decoder is shown
    np.testing.assert_array_equal(demos.trajectories[:, 0], 0.0)  # offset to the start
    dfz = demos.trajectories[:, -1, 2] - demos.trajectories[:, 0, 2]
    assert r.normalization["force_change_range_n"] == [dfz.min(), dfz.max()]
    # early stopping reads the held-out loss, both channels, recorded beside it in SI
    h = r.history
    assert len(h["eval"]) == len(h["eval_position_rmse_m"]) == len(h["eval_force_rmse_n"]) == 3
    assert h["eval"][-1] < h["eval"][0] and h["eval_force_rmse_n"][-1] < h["eval_force_rmse_n"][0]
    best = h["eval_step"][int(np.argmin(h["eval"]))]
    assert r.metrics["best_step"] == best


def test_without_bf16_the_touch_trains_in_fp32_as_an_fp32_schedule(dataset, monkeypatch):
    """A CPU without oneDNN's bf16 LSTM (AVX2 only) trains the bf16 recipe in fp32: the
    same weights as the schedule with bf16 off, and the checkpoint says so."""
    import torch

    import hcvae.training as training

    state = torch.get_rng_state()
    training.bf16_autocast_works.__wrapped__()  # the real probe, uncached
    assert torch.equal(torch.get_rng_state(), state)  # probing draws nothing from the seed

    monkeypatch.setattr(training, "bf16_autocast_works", lambda: False)
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    base = dataclasses.replace(TOUCH_SCHEDULES["fast"], steps=6, batch_size=8, eval_every=3)
    assert base.bf16
    config = TouchCVAEConfig(hidden=16, layers=1)
    runs = [
        train_touch(demos, schedule=s, seed=1, progress=False, config=config)
        for s in (base, dataclasses.replace(base, bf16=False))
    ]
    assert [r.metrics["precision"] for r in runs] == ["fp32", "fp32"]
    assert runs[0].history["loss"] == runs[1].history["loss"]
    weights = [r.model.state_dict() for r in runs]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_hcvae_train_warns_once_where_the_cpu_has_no_bf16_lstm(dataset, tmp_path, monkeypatch):
    import hcvae.training as training

    monkeypatch.setattr(training, "bf16_autocast_works", lambda: False)
    warnings = []
    summary = train_models(
        out_dir=tmp_path,
        data_dir=dataset,
        models=["pen-short", "grinding-short"],
        steps=1,
        workers=1,
        progress=False,
        on_warning=warnings.append,
        # Table I's size costs a minute here; the encoder reading 4 samples a step
        touch_config={"hidden": 16, "layers": 1, "encoder_frames_per_step": 4},
    )
    assert [w for w in warnings if "bf16" in w] == [
        "this CPU's torch has no bf16 LSTM (oneDNN needs AVX-512): the touches train in fp32, "
        "several times slower; each checkpoint records its precision"
    ]
    assert {m["precision"] for m in summary["models"]} == {"fp32"}
    ckpt = load_checkpoint(tmp_path / "touch_pen-short.pt")
    assert ckpt.provenance["metrics"]["precision"] == "fp32"
    # the network it was trained as is the one saved, and the one loaded
    assert (ckpt.model.config.hidden, ckpt.model.config.encoder_frames_per_step) == (16, 4)
    assert ckpt.model.encoder.input_size == 4 * 3 + 2


def test_the_shipped_recipes_network_is_for_the_demonstrator_only(dataset, tmp_path, monkeypatch):
    """The built-in demonstrator's touches train with `SHIPPED_TOUCH_CONFIG` (the encoder
    reading ten samples a step); a user's folder with Table I's network; the caller's
    changes go on top of either (Table I's own value back included)."""
    import hcvae.pipeline as pipeline
    from hcvae.demonstrator import write_dataset

    frames = pipeline.SHIPPED_TOUCH_CONFIG["encoder_frames_per_step"]
    assert frames > 1
    assert pipeline.job_touch_config(False) == {}
    assert pipeline.job_touch_config(True)["encoder_frames_per_step"] == frames
    back = pipeline.job_touch_config(True, {"encoder_frames_per_step": 1, "hidden": 8})
    assert (back["encoder_frames_per_step"], back["hidden"]) == (1, 8)
    # the two named networks: the shipped one for a user's data, Table I's back for ours
    shipped = pipeline.parse_touch_config("shipped")
    assert pipeline.job_touch_config(False, shipped) == pipeline.SHIPPED_TOUCH_CONFIG
    table_one = pipeline.job_touch_config(True, pipeline.parse_touch_config("table-1"))
    assert pipeline.touch_model_config(100, table_one) == TouchCVAEConfig()
    shipped["hidden"] = 1  # a copy: the recipe itself is never changed through it
    assert pipeline.SHIPPED_TOUCH_CONFIG["hidden"] != 1
    # the demonstrator's whole dataset (36 letters) is not needed to train one touch
    monkeypatch.setattr(
        pipeline, "write_dataset", lambda out, seed: write_dataset(out, seed=seed, letters=())
    )
    small = {"hidden": 16, "layers": 1}  # Table I's size costs a minute here
    for data_dir, want in [(None, frames), (dataset, 1)]:
        out = tmp_path / str(want)
        train_models(
            out_dir=out,
            data_dir=data_dir,
            models=["pen-short"],
            steps=1,
            workers=1,
            progress=False,
            touch_config=small,
        )
        config = load_checkpoint(out / "touch_pen-short.pt").model.config
        assert (config.encoder_frames_per_step, config.hidden) == (want, 16), data_dir


def test_a_touch_network_change_is_checked_before_any_training(dataset, tmp_path):
    for changes, match in [
        ({"encoder_frames_per_step": 3}, "not a multiple"),  # N = 100
        ({"hiden": 16}, "unknown touch model field.*hiden"),
        ({"seq_len": 50}, "seq_len"),
    ]:
        with pytest.raises(ValueError, match=match):
            train_models(out_dir=tmp_path, data_dir=dataset, touch_config=changes, progress=False)
    assert not list(tmp_path.glob("*.pt"))


def test_force_weight_scales_the_force_channel_of_the_loss(dataset):
    """eq. (5) with the force channel weighted: the first step's reconstruction loss (the
    same seed, so the same model and batch) grows linearly with the weight."""
    demos = touch_demos(load_folder(dataset / "touch" / "grinding-short"))
    config = TouchCVAEConfig(hidden=16, layers=1)
    first = []
    for w in (1.0, 2.0, 3.0):
        sched = dataclasses.replace(
            TOUCH_SCHEDULES["fast"], steps=1, batch_size=8, bf16=False, force_weight=w
        )
        r = train_touch(demos, schedule=sched, seed=3, progress=False, config=config)
        first.append(r.history["recon"][0])
    force_part = first[1] - first[0]
    assert force_part > 0.01 * first[0]  # the force channel carries weight
    assert first[2] - first[1] == pytest.approx(force_part, rel=1e-4)
    with pytest.raises(ValueError, match="force_weight"):
        dataclasses.replace(TOUCH_SCHEDULES["fast"], force_weight=0.0)


def test_training_is_seeded(dataset):
    points = letter_points(load_folder(dataset / "letters" / "I"))
    sched = dataclasses.replace(POINT_SCHEDULES["fast"], steps=40, eval_every=20)
    a = train_stroke_order(points, schedule=sched, seed=5, progress=False)
    b = train_stroke_order(points, schedule=sched, seed=5, progress=False)
    assert a.history["loss"] == b.history["loss"]


def test_table_one_touch_steps_are_bit_identical_at_the_same_threads():
    """The arithmetic that can differ between runs on one machine: Table I's CVAE_traj
    (2 x 256 LSTMs), two Adam steps at 2 threads, run twice from the same seed, gives
    the same weights bit for bit."""
    import torch

    from hcvae.models import TouchCVAE

    def two_steps():
        torch.manual_seed(0)
        model = TouchCVAE(TouchCVAEConfig())
        start = model.head.weight.detach().clone()
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        x = torch.randn(4, 100, 3)
        for _ in range(2):
            x_hat, mu, logvar = model(x, x[:, -1])
            loss = (x_hat - x).pow(2).mean() + 1e-4 * (mu.pow(2) + logvar.exp()).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        return model.state_dict(), start

    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        (a, start), (b, _) = two_steps(), two_steps()
    finally:
        torch.set_num_threads(threads)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["head.weight"], start)  # the steps trained


def test_pipeline_trains_on_a_users_folder(dataset, tmp_path, monkeypatch):
    monkeypatch.setitem(
        POINT_SCHEDULES, "fast", dataclasses.replace(POINT_SCHEDULES["fast"], steps=30)
    )
    summary = train_models(out_dir=tmp_path, data_dir=dataset, models=["I"], progress=False)
    assert [m["name"] for m in summary["models"]] == ["I"]
    ck = load_checkpoint(tmp_path / "point_I.pt")
    assert ck.provenance["data"] == str(dataset.resolve()) and ck.provenance["seed"] == 0
    assert ck.provenance["schedule"]["steps"] == 30
    # what bit-identical retraining depends on: torch, the thread count and the CPU
    assert ck.provenance["torch"] and ck.provenance["threads"] >= 1 and ck.provenance["cpu"]
    assert (tmp_path / "curves" / "loss_point_I.png").stat().st_size > 1000
    assert json.loads((tmp_path / "training_summary.json").read_text())["models"][0]["name"] == "I"


@pytest.mark.slow
def test_parallel_training_matches_one_process(dataset, tmp_path):
    """Two worker processes train the same models, bit for bit, as one process does with
    the same threads (each model is seeded on its own)."""
    import torch

    summaries = {
        workers: train_models(
            out_dir=tmp_path / f"workers{workers}",
            data_dir=dataset,
            models=["letters"],
            progress=False,
            workers=workers,
            threads=1,
        )
        for workers in (1, 2)
    }
    assert [summaries[w]["workers"] for w in (1, 2)] == [1, 2]
    assert [m["name"] for m in summaries[2]["models"]] == ["A", "I"]
    for name in ("A", "I"):
        a, b = (
            load_checkpoint(tmp_path / f"workers{w}" / f"point_{name}.pt").model.state_dict()
            for w in (1, 2)
        )
        assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_malformed_recording_stops_training_before_any_model(dataset, tmp_path):
    import shutil

    data = tmp_path / "data"
    for letter in ("A", "I"):
        shutil.copytree(dataset / "letters" / letter, data / "letters" / letter)
    bad = sorted((data / "letters" / "I").glob("*.csv"))[-1]
    lines = bad.read_text().splitlines()
    lines[4] = "nan," + lines[4].split(",", 1)[1]  # line 5 of the file
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=rf"{bad.name}: row 5, column 't'"):
        train_models(out_dir=tmp_path / "out", data_dir=data, progress=False)
    assert not list((tmp_path / "out").glob("*.pt"))  # "A" was not trained first


def test_pipeline_errors(dataset, tmp_path):
    with pytest.raises(
        ValueError, match="unknown model 'Q'.*available: all, letters, touches, A, I"
    ):
        train_models(out_dir=tmp_path, data_dir=dataset, models=["Q"], progress=False)
    with pytest.raises(RecordingError, match="no recordings found"):
        train_models(out_dir=tmp_path, data_dir=tmp_path, progress=False)
    with pytest.raises(ValueError, match="workers must be at least 1"):
        train_models(out_dir=tmp_path, data_dir=dataset, workers=0, progress=False)


def test_paper_schedule_is_table_one():
    p, t = POINT_SCHEDULES["paper"], TOUCH_SCHEDULES["paper"]
    assert (p.batch_size, p.epochs, t.batch_size, t.epochs) == (4, 10_000, 10, 50_000)
    assert p.beta == t.beta == 1.0


def test_active_units_counts_the_dimensions_the_decoder_reads():
    import torch

    from hcvae.training import active_units

    mu = torch.randn(200, 3, generator=torch.Generator().manual_seed(0))
    target = 2.0 * mu[:, 0] - mu[:, 2]  # a "decoder" that reads dimensions 0 and 2

    def error(z):
        return float((2.0 * z[:, 0] - z[:, 2] - target).pow(2).mean() + 1e-3)

    assert active_units(mu, error) == 2
    assert active_units(mu, lambda z: 1.0) == 0  # a decoder that ignores z


def test_the_latent_norm_freeze_changes_only_the_final_steps_and_scores_as_kept(dataset):
    """`latent_norm_freeze`: the steps before it are those of a run without it, the steps
    in it another training; each candidate is scored with the latent BatchNorm's
    whole-training-set statistics, so the kept model's held-out figure is its score."""
    import torch

    demos = touch_demos(load_folder(dataset / "touch" / "grinding-short"))
    config = TouchCVAEConfig(hidden=16, layers=1)
    base = dataclasses.replace(
        TOUCH_SCHEDULES["fast"],
        steps=8,
        batch_size=8,
        eval_every=4,
        bf16=False,
        latent_norm_freeze=0.0,
        early_stopping=False,  # keep the last candidate, scored at step 8
    )
    runs = [
        train_touch(
            demos,
            schedule=dataclasses.replace(base, latent_norm_freeze=f),
            seed=2,
            progress=False,
            config=config,
        )
        for f in (0.0, 0.5)
    ]
    plain, frozen = (r.history["loss"] for r in runs)
    assert plain[:4] == frozen[:4] and plain[4:] != frozen[4:]
    # the last candidate (kept: no early stopping) was scored as it is kept: its
    # evaluation set (each demonstration once, at one of the held-out rotations)
    # decodes to the force error the history recorded
    from hcvae.preprocess import rotation_augment
    from hcvae.training import touch_errors

    scale = np.asarray(runs[1].normalization["scale"])
    held = torch.as_tensor(
        rotation_augment(demos.trajectories, 20.0, phase_deg=10.0) / scale, dtype=torch.float32
    )
    r = len(demos.trajectories)
    k = len(held) // r
    x_eval = held[torch.arange(r) + r * (torch.arange(r) % k)]
    for run in runs:
        kept = touch_errors(run.model, x_eval, scale)
        assert kept["force_rmse_n"] == pytest.approx(run.history["eval_force_rmse_n"][-1], rel=1e-5)
    with pytest.raises(ValueError, match="latent_norm_freeze"):
        dataclasses.replace(base, latent_norm_freeze=1.0)


@pytest.mark.slow  # two interpreters importing torch: 10-20 s (make test-slow)
def test_a_training_worker_exits_when_its_parent_is_killed(tmp_path):
    """A parent killed by SIGKILL leaves no worker training on (`_exit_with_parent`)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = f"""
import os, time
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from hcvae.pipeline import _exit_with_parent
if __name__ == "__main__":
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=ctx, initializer=_exit_with_parent,
                             initargs=(os.getpid(), 0.1)) as pool:
        pid = pool.submit(os.getpid).result()
        open({str(tmp_path / "worker")!r}, "w").write(str(pid))
        pool.submit(time.sleep, 120).result()
"""
    (tmp_path / "parent.py").write_text(script)
    parent = subprocess.Popen([sys.executable, str(tmp_path / "parent.py")])
    worker_file = tmp_path / "worker"
    deadline = time.monotonic() + 90
    while not worker_file.exists() or not worker_file.read_text():
        assert parent.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    worker = int(worker_file.read_text())

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        try:
            with open(f"/proc/{pid}/stat") as f:  # a zombie has exited, unreaped
                return f.read().rsplit(")", 1)[1].split()[0] != "Z"
        except FileNotFoundError:
            return not os.path.exists("/proc")  # no /proc: the signal answered

    assert alive(worker)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10
    while alive(worker) and time.monotonic() < deadline:
        time.sleep(0.1)
    gone = not alive(worker)
    if not gone:
        os.kill(worker, signal.SIGKILL)
    assert gone


def _entry(kind: str, **figures) -> dict:
    if kind == "touch":
        held = {"position_rmse_m": figures["position_m"], "force_rmse_n": figures["force_n"]}
        return {"name": "t", "kind": kind, "heldout_rotations": held}
    if kind == "stroke_order":
        return {
            "name": "A",
            "kind": kind,
            "zero_latent_max_endpoint_error_m": figures["endpoint_m"],
        }
    return {"name": "t", "kind": kind}


def test_missed_targets_judge_each_figure_against_its_target():
    from hcvae.training import QUALITY_TARGETS, missed_targets, target_figures

    at = _entry(
        "touch", position_m=QUALITY_TARGETS["position_m"], force_n=QUALITY_TARGETS["force_n"]
    )
    assert target_figures(at) == {k: QUALITY_TARGETS[k] for k in ("position_m", "force_n")}
    assert missed_targets(at) == {}  # a figure on its target meets it
    over = _entry("touch", position_m=5.2e-4, force_n=0.01)
    assert missed_targets(over) == {"position_m": 5.2e-4}
    assert set(missed_targets(_entry("touch", position_m=1e-4, force_n=float("nan")))) == {
        "force_n"
    }
    assert missed_targets(_entry("stroke_order", endpoint_m=2.5e-3)) == {"endpoint_m": 2.5e-3}
    assert missed_targets(_entry("stroke_order", endpoint_m=1e-3)) == {}
    assert target_figures(_entry("touch (promp)")) == {}  # a baseline has none of its own


def test_report_targets_warns_per_missed_figure_or_says_all_met(capsys):
    from hcvae_app.commands.train import report_targets

    met = [_entry("touch", position_m=2e-4, force_n=0.01), _entry("stroke_order", endpoint_m=1e-3)]
    assert report_targets(met + [_entry("touch (dmp)")]) == 0
    out = capsys.readouterr()
    assert out.err == ""
    assert out.out.startswith("all 2 model(s) meet the quality targets")
    missed = [_entry("touch", position_m=5.22e-4, force_n=0.057), *met]
    assert report_targets(missed) == 2
    out = capsys.readouterr()
    assert out.err.splitlines() == [
        "warning: t: held-out position 0.522 mm, over the target of 0.500 mm",
        "warning: t: held-out force 0.0570 N, over the target of 0.0500 N",
    ]
    assert "meet" not in out.out
    assert report_targets([_entry("touch (promp)")]) == 0  # nothing to judge, nothing said
    assert capsys.readouterr() == ("", "")


def test_hcvae_train_prints_each_models_figures_and_the_misses(dataset, tmp_path, capsys):
    """A run of one step misses the targets: the user is told which figure, by how much."""
    from hcvae_app.commands.train import main

    small = '{"hidden": 16, "layers": 1, "encoder_frames_per_step": 4}'
    argv = ["--data", str(dataset), "--model", "A", "pen-short", "--steps", "1", "--workers", "1"]
    assert main([*argv, "--touch-config", small, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr()
    summary = json.loads((tmp_path / "training_summary.json").read_text())
    by_name = {m["name"]: m for m in summary["models"]}
    touch = by_name["pen-short"]["heldout_rotations"]
    assert (
        f"held-out {touch['position_rmse_m'] * 1e3:.3f} mm / {touch['force_rmse_n']:.4f} N"
        in out.out
    )
    endpoint = by_name["A"]["zero_latent_max_endpoint_error_m"]
    assert f"endpoint {endpoint * 1e3:.3f} mm" in out.out
    warned = [line for line in out.err.splitlines() if "over the target" in line]
    assert any(line.startswith("warning: pen-short: held-out position") for line in warned)


def _snapshot(folder):
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def test_training_replaces_nothing_until_it_ends_and_keeps_a_good_model(
    dataset, tmp_path, monkeypatch
):
    """Models go into --out only when the whole training ends; one that misses its target
    does not replace the model already there unless forced; an interrupted training
    leaves the folder byte for byte as it was."""
    import hcvae.pipeline as pipeline

    out = tmp_path / "models"
    train_models(out_dir=out, data_dir=dataset, models=["I"], steps=300, progress=False)
    good = _snapshot(out)
    assert {"point_I.pt", "curves/loss_point_I.png", "training_summary.json"} <= set(good)
    assert not list(out.glob(".training-*"))
    # a model that misses its target (here a target no model meets): the good one is kept
    import hcvae.training as training

    monkeypatch.setitem(training.QUALITY_TARGETS, "endpoint_m", 1e-9)
    summary = train_models(out_dir=out, data_dir=dataset, models=["I"], steps=2, progress=False)
    assert [k["name"] for k in summary["kept"]] == ["I"]
    assert "endpoint_m" in summary["kept"][0]["missed"]
    assert (out / "point_I.pt").read_bytes() == good["point_I.pt"]
    assert summary["this_run_models"] == [] and summary["models"][0]["wall_time_s"] > 0
    # forced, it replaces it
    summary = train_models(
        out_dir=out, data_dir=dataset, models=["I"], steps=2, progress=False, force=True
    )
    assert summary["kept"] == [] and (out / "point_I.pt").read_bytes() != good["point_I.pt"]
    forced = _snapshot(out)
    # interrupted while training the second model: nothing of the first is in --out
    real = pipeline.train_one
    calls = []

    def interrupted(**job):
        calls.append(job["name"])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(**job)

    monkeypatch.setattr(pipeline, "train_one", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_models(
            out_dir=out, data_dir=dataset, models=["A", "I"], steps=300, workers=1, progress=False
        )
    assert calls == ["A", "I"] and _snapshot(out) == forced
    assert not list(out.glob(".training-*"))


def test_training_cut_at_any_of_its_writes_leaves_the_folder_as_it_was(
    dataset, tmp_path, monkeypatch
):
    """The models' folder is made anew beside the old one (its files linked, the new
    models and the summary written in) and swapped in whole: cut at each link, move and
    write, the folder is byte for byte the old one."""
    import os

    out = tmp_path / "models"
    train_models(out_dir=out, data_dir=dataset, models=["A", "I"], steps=2, progress=False)
    before = _snapshot(out)
    calls = []
    real_link, real_replace = os.link, os.replace

    def cut(real):
        def call(*args, **kwargs):
            if len(calls) >= limit:
                raise KeyboardInterrupt
            calls.append(real)
            return real(*args, **kwargs)

        return call

    monkeypatch.setattr(os, "link", cut(real_link))
    monkeypatch.setattr(os, "replace", cut(real_replace))
    total = None
    for limit in range(40):
        calls.clear()
        try:
            train_models(
                out_dir=out, data_dir=dataset, models=["I"], steps=3, progress=False, force=True
            )
        except KeyboardInterrupt:
            assert _snapshot(out) == before, limit
            assert sorted(p.name for p in tmp_path.iterdir()) == ["models"]
            continue
        total = limit
        break
    assert total is not None and total >= 4  # links, the model's two files, the summary
    assert _snapshot(out)["point_I.pt"] != before["point_I.pt"]
