"""How well does a touch generalise to demonstrations it never saw? K-fold cross-validation
of CVAE_traj on a folder of touch demonstrations.

The held-out figure a training reports is its demonstrations rotated between the training
directions; the encoder is rotation-invariant, so that figure equals the training set's
error and says nothing about a demonstration the model was not shown. Here each touch's
demonstrations are shuffled (seeded) and cut into K folds; for each fold CVAE_traj is
trained, as `hcvae-train` trains it, on the other folds, and scored on the fold's own
demonstrations: reconstructed through the encoder, and decoded from the training
encodings' mean (a latent that knows nothing of the demonstration). Reported per fold and
pooled over every demonstration, beside the training's own figures and the targets the
training is judged on (0.5 mm, 0.05 N).

Without --data the built-in demonstrator's data for --seed is used (`--repetitions` of
each touch at each of its directions; its own default is 10), trained with the shipped
recipe (its schedules and its network, `SHIPPED_TOUCH_CONFIG`); a user's folder
(``DIR/touch/<name>/*.csv``, as `hcvae-train` reads it) trains with the fast schedule and
Table I's network. `--touch-config` changes the network on top of either. Each fold
trains one model, so a run costs K trainings of each touch, one per core at one thread
(Ray: `--address` runs them on a cluster).

With the demonstrator, `--fresh K` replaces the folds: each touch is trained once on all
of the seed's demonstrations and scored on K fresh draws (seeds --seed + 1 .. + K, at the
demonstrator's default repetitions), which is how the shipped models are scored by
bench/bench_learning.py; with `--repetitions` it asks how many demonstrations a touch
needs.

Usage: .venv/bin/python bench/bench_unseen.py [--data DIR] [--touches all|NAME,...]
       [--folds 5 | --fresh K] [--repetitions R] [--seed 0] [--steps N] [--address RAY]
       [--touch-config JSON] [--out bench/results/unseen.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from hcvae.training import QUALITY_TARGETS


def _fold_job(job: dict) -> dict:
    import torch

    from hcvae.training import train_and_score, train_without_fold

    torch.set_num_threads(1)
    common = {"schedule": job["schedule"], "seed": job["seed"], "config": job["config"]}
    if "unseen" in job:  # --fresh: all the demonstrations, scored on fresh draws
        out = train_and_score(job["demos"], job["unseen"], **common)
        return {"touch": job["touch"], "fold": 0, **out}
    out = train_without_fold(job["demos"], job["fold"], job["folds"], **common)
    return {"touch": job["touch"], **out}


def load_touches(data: Path, names: str = "all") -> dict:
    """{name: TouchDemos} of the touches named (comma-separated, or "all") in `data`."""
    from hcvae.pipeline import discover
    from hcvae.preprocess import touch_demos
    from hcvae.recording import load_folder

    found = discover(data)["touch"]
    if not found:
        raise ValueError(f"{data}: no touch demonstrations (expected {data}/touch/<name>/*.csv)")
    wanted = list(found) if names == "all" else [n for n in names.split(",") if n]
    for name in wanted:
        if name not in found:
            raise ValueError(f"unknown touch {name!r}; available: all, {', '.join(found)}")
    return {name: touch_demos(load_folder(found[name])) for name in wanted}


def summarize(name: str, folds: list[dict], schedule: dict, model: dict | None = None) -> dict:
    """One touch's folds pooled; `model`: its changes to Table I's network."""
    from hcvae.training import pool_folds

    pooled = pool_folds(folds)
    return {
        "touch": name,
        "schedule": schedule,
        "model": dict(model or {}),
        **pooled,
        "trained_on_mean": float(np.mean([f["trained_on"] for f in folds])),
        "unseen_meets_targets": pooled["reconstruction_position_rmse_m"]
        <= QUALITY_TARGETS["position_m"]
        and pooled["reconstruction_force_rmse_n"] <= QUALITY_TARGETS["force_n"],
        "folds": sorted(folds, key=lambda f: f["fold"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None, help="default: the demonstrator's")
    parser.add_argument("--touches", default="all", help="all, or names, comma-separated")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--fresh", type=int, default=0, help="demonstrator: fresh draws, no folds")
    parser.add_argument("--repetitions", type=int, default=None, help="demonstrator's, a direction")
    parser.add_argument("--seed", type=int, default=0, help="the folds' shuffle and training")
    parser.add_argument("--steps", type=int, default=None, help="replace the schedule's steps")
    parser.add_argument("--address", default=None, help="a Ray cluster to run the folds on")
    parser.add_argument(
        "--touch-config",
        default=None,
        help="changes to the touch network (JSON TouchCVAEConfig fields) on top of the "
        "default ('shipped' or 'table-1' name the two networks)",
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/unseen.json"))
    args = parser.parse_args(argv)
    from hcvae.demonstrator import touch_draws, write_dataset
    from hcvae.pipeline import (
        job_recipe,
        job_touch_config,
        machine_description,
        model_schedule,
        parse_touch_config,
        touch_model_config,
    )
    from hcvae.recording import RecordingError
    from hcvae.training import fold_split, schedule_dict

    try:
        if args.steps is not None and args.steps < 1:
            raise ValueError(f"--steps must be at least 1, got {args.steps}")
        if args.data is not None and (args.fresh or args.repetitions is not None):
            raise ValueError(
                "--fresh and --repetitions draw the demonstrator's data: not with --data"
            )
        if args.fresh < 0 or (args.repetitions is not None and args.repetitions < 1):
            raise ValueError("--fresh must be >= 0 and --repetitions >= 1")
        reps = {} if args.repetitions is None else {"touch_repetitions": args.repetitions}
        with tempfile.TemporaryDirectory() as tmp:
            data = args.data or write_dataset(tmp, seed=args.seed, letters=(), **reps)
            touches = load_touches(data, args.touches)
        fresh = (
            touch_draws(range(args.seed + 1, args.seed + 1 + args.fresh), tuple(touches))
            if args.fresh
            else None
        )
        schedules = {
            # the shipped recipe for the demonstrator's touches, as `hcvae-train` has it
            name: model_schedule("touch", "fast", args.steps, job_recipe(name, args.data is None))
            for name in touches
        }
        # the shipped recipe's network for the demonstrator's touches, as for the schedules
        network = job_touch_config(args.data is None, parse_touch_config(args.touch_config))
        configs = {
            name: touch_model_config(d.trajectories.shape[1], network)
            for name, d in touches.items()
        }
        for name, demos in touches.items():
            try:
                if fresh is None:
                    fold_split(len(demos.trajectories), args.folds, args.seed)
            except ValueError as e:
                raise ValueError(f"touch {name!r}: {e}") from None
    except (ValueError, RecordingError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    from hcvae_app.sweep import map_on_ray

    base = {
        name: {
            "touch": name,
            "demos": d,
            "schedule": schedules[name],
            "config": configs[name],
            "seed": args.seed,
        }
        for name, d in touches.items()
    }
    if fresh is None:
        jobs = [
            {**base[name], "fold": k, "folds": args.folds}
            for name in touches
            for k in range(args.folds)
        ]
    else:
        jobs = [{**base[name], "unseen": fresh[name]} for name in touches]
    runs = map_on_ray(_fold_job, jobs, address=args.address, desc="folds")
    results = [
        summarize(
            name, [r for r in runs if r["touch"] == name], schedule_dict(schedules[name]), network
        )
        for name in touches
    ]
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_unseen.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "data": str(args.data)
        if args.data
        else f"demonstrator, seed {args.seed}, repetitions {args.repetitions or 'default'}",
        "unseen": f"fresh draws, seeds {args.seed + 1}..{args.seed + args.fresh}"
        if fresh
        else f"{args.folds} folds",
        "folds": 1 if fresh else args.folds,
        "seed": args.seed,
        "targets": {k: QUALITY_TARGETS[k] for k in ("position_m", "force_n")},
        "touches": results,
    }
    from hcvae_common.atomic import atomic_write_text

    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for r in results:
        print(
            f"{r['touch']:>15}: trained on {r['trained_on_mean']:.0f}, "
            f"{r['demonstrations']} unseen demonstrations, "
            f"{r['reconstruction_position_rmse_m'] * 1e3:.3f} mm / "
            f"{r['reconstruction_force_rmse_n']:.4f} N reconstructed (worst fold "
            f"{r['reconstruction_position_rmse_m_worst_fold'] * 1e3:.3f} mm / "
            f"{r['reconstruction_force_rmse_n_worst_fold']:.4f} N), "
            f"{r['z_mean_position_rmse_m'] * 1e3:.3f} mm / {r['z_mean_force_rmse_n']:.4f} N "
            f"from z at the mean; the training's held-out rotations "
            f"{r['heldout_rotations_position_rmse_m_mean'] * 1e3:.3f} mm / "
            f"{r['heldout_rotations_force_rmse_n_mean']:.4f} N"
            + ("" if r["unseen_meets_targets"] else "  [over the targets on unseen data]")
        )
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
