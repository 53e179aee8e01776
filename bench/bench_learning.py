"""Quality and speed of the shipped learned models.

Measures, on the shipped checkpoints and the seeded demonstrator that trained them:
- stroke order: each letter's z = 0 stroke endpoints against the demonstrations' mean;
- touch generalisation: end-point error for labels at angles and lengths never
  demonstrated, and reconstruction RMSE on held-out rotations (10 deg between the 20 deg
  training steps: the training demonstrations in directions never shown, which the
  rotation-invariant encoder reconstructs as well as the training set);
- touch generalisation to demonstrations never seen: reconstruction RMSE on fresh draws
  of the same seeded demonstrator (the seeds after the training seed), beside the same
  demonstrations decoded from the training encodings' mean;
- touch character: back-and-forth cycles of generated strokes against the demonstrations,
  and the swing drawn for each third of the demonstrations (by length) against theirs
  (`hcvae.adapters.swing_by_length`);
- what z carries (the held-out error with z at the training mean, from the checkpoint),
  and the force error no touch latent can remove: the demonstrator's random-walk drift;
- decoding time of a whole letter;
- training time, from the shipped models' training_summary.json.

Usage: .venv/bin/python bench/bench_learning.py [--models DIR] [--out bench/results/learning.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hcvae.adapters import swing_by_length
from hcvae.demonstrator import TOUCH_STYLES, TOUCHES, drifting_force, touch_draws, write_dataset
from hcvae.generate import generate_letter
from hcvae.letters import LETTERS
from hcvae.preprocess import count_cycles, letter_points, swing_amplitude, touch_demos
from hcvae.recording import load_folder
from hcvae.registry import PRETRAINED_DIR, stroke_order_model, touch_model
from hcvae.training import POSITION_SCALE_M, demonstration_errors
from hcvae_common.atomic import atomic_write_text


def stroke_order(data: Path, models: Path | None) -> dict:
    out = {}
    for char in LETTERS:
        demos = letter_points(load_folder(data / "letters" / char))
        gen = stroke_order_model(char, models).decode()
        err = np.linalg.norm((gen - demos.mean(axis=0)).reshape(-1, 2, 3)[..., :2], axis=-1)
        out[char] = {
            "max_endpoint_error_m": float(err.max()),
            "mean_endpoint_error_m": float(err.mean()),
        }
    return out


UNSEEN_SEEDS = 2  # fresh demonstrator draws: the seeds after the training seed


def unseen(tm, demos) -> dict:
    """The touch model's errors on demonstrations it was not trained on."""
    e = demonstration_errors(tm.net, demos.trajectories, tm.scale, tm.latent_mean)
    r, z = e["reconstruction"], e["z_mean"]
    return {
        "demonstrations": e["demonstrations"],
        "position_rmse_m": r["position_rmse_m"],
        "force_rmse_n": r["force_rmse_n"],
        "z_mean_position_rmse_m": z["position_rmse_m"],
        "z_mean_force_rmse_n": z["force_rmse_n"],
    }


def swing_at_shortest(tm, demos) -> dict:
    """The swing drawn at the shortest demonstrated length (8 directions, z at the mean),
    beside the shortest demonstration's own: a line shorter than that is drawn as this
    stroke made smaller (`TouchModel.shown_labels`), so it sets a small letter's marks."""
    shortest = int(np.argmin(demos.lengths_m))
    length = float(demos.lengths_m[shortest])
    angles = np.deg2rad(np.arange(10.0, 360.0, 45.0))
    labels = np.c_[length * np.cos(angles), length * np.sin(angles), np.zeros_like(angles)]
    return {
        "length_m": length,
        "drawn_swing_m": float(np.mean([swing_amplitude(t) for t in tm.decode(labels)])),
        "demonstrated_swing_m": swing_amplitude(demos.trajectories[shortest]),
    }


def touch(data: Path, name: str, fresh, models: Path | None) -> dict:
    tm = touch_model(name, models)
    demos = touch_demos(load_folder(data / "touch" / name))
    lo, hi = tm.length_range_m
    # labels never demonstrated: angles between the training directions, lengths between
    angles = np.deg2rad(np.arange(2.5, 360, 15.0))
    lengths = np.linspace(lo, hi, 7)[1:-1]
    labels = np.array([[L * np.cos(a), L * np.sin(a), 0.0] for a in angles for L in lengths])
    gen = tm.decode(labels)
    end_err = np.linalg.norm(gen[:, -1, :2] - labels[:, :2], axis=1)
    recon = demonstration_errors(tm.net, demos.trajectories, tm.scale, tm.latent_mean)
    recon = recon["reconstruction"]  # the held-out rotations
    metrics = tm.checkpoint.provenance.get("metrics", {})
    z_mean = metrics.get("heldout_rotations_z_mean", {})
    demo_cycles = [count_cycles(t) for t in demos.trajectories]
    gen_cycles = [count_cycles(t) for t in gen]
    median_demo = float(np.median(demo_cycles))
    return {
        "unseen_labels": len(labels),
        "unseen_endpoint_error_mean_m": float(end_err.mean()),
        "unseen_endpoint_error_max_m": float(end_err.max()),
        "heldout_rotation_position_rmse_m": recon["position_rmse_m"],
        "heldout_rotation_force_rmse_n": recon["force_rmse_n"],
        "demo_cycles_median": median_demo,
        "generated_cycles_within_1": float(
            np.mean(np.abs(np.array(gen_cycles) - median_demo) <= 1)
        ),
        "generated_cycles_median": float(np.median(gen_cycles)),
        "swing_by_length": swing_by_length(tm, demos.trajectories),
        "swing_at_shortest": swing_at_shortest(tm, demos),
        "active_latent_dims": metrics.get("active_units"),
        "heldout_rotation_z_mean_position_rmse_m": z_mean.get("position_rmse_m"),
        "heldout_rotation_z_mean_force_rmse_n": z_mean.get("force_rmse_n"),
        "unseen_demonstrations": unseen(tm, fresh[name]),
        **force_drift_floor(name),
        "position_scale_m": POSITION_SCALE_M,
    }


def force_drift_floor(name: str, walks: int = 2000, n: int = 300) -> dict:
    """RMS [N] of the demonstrator's random-walk force drift for a touch, and what is left
    of it after removing each walk's own offset and linear trend (least squares): an
    error that a few latent dimensions, busy with tempo and force level, cannot remove."""
    level = TOUCH_STYLES[name].force_n
    rng = np.random.default_rng(0)
    tau = np.linspace(0, 1, n)
    basis = np.c_[np.ones(n), tau]
    drift = np.array([drifting_force(rng, n, level) - level for _ in range(walks)])
    residual = drift - (basis @ np.linalg.lstsq(basis, drift.T, rcond=None)[0]).T
    return {
        "force_drift_rms_n": float(np.sqrt(np.mean(drift**2))),
        "force_drift_after_offset_and_trend_rms_n": float(np.sqrt(np.mean(residual**2))),
    }


def decode_time(models: Path | None, repeats: int = 20) -> dict:
    times = {}
    for char in ("A", "W", "I"):
        generate_letter(char, "pen-short", model_dir=models)  # load and warm up
        t = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            generate_letter(char, "pen-short", model_dir=models)
            t.append(time.perf_counter() - t0)
        times[char] = float(np.median(t))
    return times


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/learning.json"))
    parser.add_argument(
        "--models",
        type=Path,
        default=None,
        help="a folder of models to score, looked in before the shipped ones (default: "
        "the shipped models); its training_summary.json gives the training figures",
    )
    args = parser.parse_args()
    summary_path = (args.models or PRETRAINED_DIR) / "training_summary.json"
    training = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    seed = training.get("seed", 0)
    with tempfile.TemporaryDirectory() as tmp:
        data = write_dataset(tmp, seed=seed)
        fresh = touch_draws(range(seed + 1, seed + 1 + UNSEEN_SEEDS), TOUCHES)
        result = {
            "stroke_order": stroke_order(data, args.models),
            "touch": {name: touch(data, name, fresh, args.models) for name in TOUCHES},
            "unseen_seeds": list(range(seed + 1, seed + 1 + UNSEEN_SEEDS)),
        }
    result["models"] = str(args.models or "shipped")
    result["decode_time_s"] = decode_time(args.models)
    models = training.get("models", [])
    all_in_one_run = sorted(training.get("this_run_models", [])) == sorted(
        m["name"] for m in models
    )
    result["training"] = {
        # the wall time of the run that trained every shipped model (None when they come
        # from several runs), and the sum of the models' own times
        "all_models_wall_time_s": training.get("this_run_wall_time_s") if all_in_one_run else None,
        "sum_of_model_times_s": training.get("total_wall_time_s"),
        "workers": training.get("workers", 1),
        "threads": training.get("threads"),
        "per_model_s": {m["name"]: m["wall_time_s"] for m in models},
    }
    so = result["stroke_order"]
    print(
        f"stroke order: worst letter endpoint error {max(v['max_endpoint_error_m'] for v in so.values()) * 1e3:.2f} mm"
    )
    for name, t in result["touch"].items():
        print(
            f"{name:>15}: unseen end-point error mean {t['unseen_endpoint_error_mean_m'] * 1e3:.2f} mm "
            f"(max {t['unseen_endpoint_error_max_m'] * 1e3:.2f}), held-out RMSE "
            f"{t['heldout_rotation_position_rmse_m'] * 1e3:.2f} mm / {t['heldout_rotation_force_rmse_n']:.3f} N, "
            f"cycles {t['generated_cycles_median']:.0f} vs {t['demo_cycles_median']:.0f} "
            f"({t['generated_cycles_within_1']:.0%} within 1); z at the mean "
            f"{t['heldout_rotation_z_mean_position_rmse_m'] * 1e3:.2f} mm / "
            f"{t['heldout_rotation_z_mean_force_rmse_n']:.3f} N; force drift "
            f"{t['force_drift_rms_n']:.3f} N, {t['force_drift_after_offset_and_trend_rms_n']:.3f} N "
            f"after offset and trend"
        )
        swing = ", ".join(
            f"{p['lengths_m'][0] * 1e3:.0f}-{p['lengths_m'][1] * 1e3:.0f} mm "
            f"{p['drawn_swing_m'] * 1e3:.2f} vs {p['demonstrated_swing_m'] * 1e3:.2f} mm"
            for p in t["swing_by_length"]
        )
        at = t["swing_at_shortest"]
        swing += (
            f"; at the shortest, {at['length_m'] * 1e3:.1f} mm: {at['drawn_swing_m'] * 1e3:.2f} vs "
            f"{at['demonstrated_swing_m'] * 1e3:.2f} mm"
        )
        print(f"{'':>15}  swing drawn vs demonstrated: {swing}")
        u = t["unseen_demonstrations"]
        print(
            f"{'':>15}  {u['demonstrations']} demonstrations never seen: "
            f"{u['position_rmse_m'] * 1e3:.2f} mm / {u['force_rmse_n']:.3f} N reconstructed, "
            f"{u['z_mean_position_rmse_m'] * 1e3:.2f} mm / {u['z_mean_force_rmse_n']:.3f} N "
            "from z at the training mean"
        )
    print(
        "decode time per letter [ms]:",
        {k: round(v * 1e3, 2) for k, v in result["decode_time_s"].items()},
    )
    tr = result["training"]
    if tr["sum_of_model_times_s"] is None:
        print(f"training: no training_summary.json in {summary_path.parent}")
    else:
        print(
            f"training: all models in {tr['all_models_wall_time_s']} s wall "
            f"({tr['workers']} worker(s) x {tr['threads']} thread(s)); the models' own "
            f"times sum to {tr['sum_of_model_times_s']:.0f} s"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
