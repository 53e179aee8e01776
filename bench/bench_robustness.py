"""Training under several seeds and thread counts: do the shipped recipe's targets hold
in the worst case, not just in the shipped run? (issue: robust training)

For each seed and each thread count, `train_models` retrains the shipped models as
`hcvae-train --seed S` would (the seeded demonstrator writes the data with the seed, and
the shipped recipe trains on it): one worker per core at 1 thread, or one worker at 2
threads. Each model's held-out figures are reported per run and as mean, standard
deviation and worst case, against the targets:
- touches (held-out rotations, reconstruction): position <= 0.5 mm, force <= 0.05 N;
- letters (z = 0 against the demonstrations' mean): endpoints <= 2 mm.

Usage: .venv/bin/python bench/bench_robustness.py [--seeds 0,1,2] [--threads 1,2]
       [--models all|touches|letters] [--out bench/results/robustness.json]
       [--shipped hcvae/pretrained/training_summary.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from hcvae.pipeline import cpu_model, train_models
from hcvae_common.atomic import atomic_write_text

TARGETS = {"position_m": 5e-4, "force_n": 0.05, "endpoint_m": 2e-3}


def figures(model: dict) -> dict:
    if model["kind"] == "touch":
        h = model["heldout_rotations"]
        return {"position_m": h["position_rmse_m"], "force_n": h["force_rmse_n"]}
    return {"endpoint_m": model["zero_latent_max_endpoint_error_m"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--models", default="all")
    parser.add_argument(
        "--touch-schedule",
        type=json.loads,
        default=None,
        help='changes to the touch schedule, as JSON, e.g. \'{"lr": 0.001, "steps": 2000}\' '
        "(the recipe experiments of docs/DESIGN.md)",
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/robustness.json"))
    parser.add_argument(
        "--shipped",
        type=Path,
        default=None,
        help="a training_summary.json of a run of the shipped recipe (e.g. "
        "hcvae/pretrained/training_summary.json, made by `make train`), counted as its seed "
        "and thread count instead of training that case again",
    )
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    thread_counts = [int(t) for t in args.threads.split(",")]
    cores = os.cpu_count() or 1
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, {cores} cores, {cpu_model()}",
        "torch": str(torch.__version__),
        "command": f"bench/bench_robustness.py --seeds {args.seeds} --threads {args.threads} --models {args.models}"
        + (f" --touch-schedule '{json.dumps(args.touch_schedule)}'" if args.touch_schedule else ""),
        "runs": [],
    }
    if args.shipped is not None:
        shipped = json.loads(args.shipped.read_text())
        out["runs"].append(
            {
                "seed": shipped["seed"],
                "threads": shipped["threads"],
                "workers": shipped["workers"],
                # a full run's wall time only (make train may retrain some models apart)
                "wall_time_s": shipped.get("this_run_wall_time_s")
                if len(shipped.get("this_run_models", [])) == len(shipped["models"])
                else None,
                "models": {m["name"]: figures(m) for m in shipped["models"]},
                "source": str(args.shipped),
            }
        )
        out["command"] += f" --shipped {args.shipped}"
    done = {(r["seed"], r["threads"]) for r in out["runs"]}
    for threads in thread_counts:
        workers = max(1, cores // threads)
        for seed in seeds:
            if (seed, threads) in done:
                continue
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                summary = train_models(
                    out_dir=tmp,
                    models=args.models,
                    seed=seed,
                    workers=workers,
                    threads=threads,
                    progress=False,
                    touch_schedule=args.touch_schedule,
                )
                wall = time.perf_counter() - t0
            run = {
                "seed": seed,
                "threads": threads,
                "workers": workers,
                "wall_time_s": wall,
                "models": {m["name"]: figures(m) for m in summary["models"]},
                # bf16 autocast, or fp32 where this CPU has no bf16 LSTM
                "precision": {m["name"]: m.get("precision") for m in summary["models"]},
            }
            out["runs"].append(run)
            print(
                f"seed {seed}, {threads} thread(s) x {workers} worker(s): {wall:.0f} s", flush=True
            )
            atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")  # kept as it goes
    # the models every run trained (a shipped run may hold more than --models)
    names = [n for n in out["runs"][0]["models"] if all(n in r["models"] for r in out["runs"])]
    out["summary"] = {}
    for name in names:
        per = {}
        for key in out["runs"][0]["models"][name]:
            values = np.array([r["models"][name][key] for r in out["runs"]])
            per[key] = {
                "mean": float(values.mean()),
                "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
                "worst": float(values.max()),
                "target": TARGETS[key],
                "met_in_worst_case": bool(values.max() <= TARGETS[key]),
            }
        out["summary"][name] = per
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for name, per in out["summary"].items():
        print(
            f"{name:>15}: "
            + ", ".join(
                f"{k} mean {v['mean']:.4g} sd {v['std']:.2g} worst {v['worst']:.4g} "
                f"({'met' if v['met_in_worst_case'] else 'MISSED'})"
                for k, v in per.items()
            )
        )
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
