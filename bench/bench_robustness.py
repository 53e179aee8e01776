"""Training under several seeds and thread counts: do the shipped recipe's targets hold
in the worst case, not just in the shipped run?

For each seed and each thread count, `train_models` retrains the shipped models as
`hcvae-train --seed S` would (the seeded demonstrator writes the data with the seed, and
the shipped recipe trains on it): one worker per core at 1 thread, or one worker at 2
threads. Each model's held-out figures are reported per run and as mean, standard
deviation and worst case, against the targets:
- touches (held-out rotations, reconstruction): position <= 0.5 mm, force <= 0.05 N;
- letters (z = 0 against the demonstrations' mean): endpoints <= 2 mm.

A cell of the matrix is one model under one seed and thread count on one CPU model. Every
cell records the schedule it was trained with, so with `--resume` a run adds the missing
cells to `--out` (a matrix of hours can be filled over several runs, or on several
machines) and refuses to mix cells of another recipe. A worst case is reported as met only
when every cell of the matrix is there: seeds 0, 1, 2 × 1 and 2 threads, and any other
seeds and thread counts asked for. Cells of every CPU count towards it, and towards the
worst case (the target is a worst case over seeds and machines); a cell is keyed by its
CPU (model name, x86 family and model), so two machines never fill the same cell.

Usage: .venv/bin/python bench/bench_robustness.py [--seeds 0,1,2] [--threads 1,2]
       [--models all|touches|letters|NAME ...] [--out bench/results/robustness.json]
       [--resume] [--shipped hcvae/pretrained/training_summary.json] [--keep-models DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from hcvae.demonstrator import LETTERS, TOUCH_STYLES
from hcvae.pipeline import (
    cpu_model,
    job_recipe,
    job_touch_config,
    machine_description,
    model_schedule,
    parse_touch_config,
    select,
    train_models,
)
from hcvae.training import QUALITY_TARGETS, schedule_dict, target_figures
from hcvae_common.atomic import atomic_write_text

# the matrix the targets are judged on, whatever one run of the bench trains
MATRIX_SEEDS, MATRIX_THREADS = (0, 1, 2), (1, 2)
# the built-in demonstrator's models, by group (as `hcvae.pipeline.discover` finds them)
DEMONSTRATOR_MODELS = {"letters": dict.fromkeys(LETTERS), "touch": dict.fromkeys(TOUCH_STYLES)}


def recipe(
    group: str, name: str, touch_schedule: dict | None, touch_config: dict | None = None
) -> dict:
    """The schedule `name` trains with in this bench (the shipped recipe, with the
    bench's `--touch-schedule` changes), as saved in each cell; a touch's changes to
    Table I's network (the shipped recipe's, with `--touch-config`'s) beside it, under
    "model"."""
    out = schedule_dict(model_schedule(group, "fast", None, job_recipe(name, True, touch_schedule)))
    model = job_touch_config(True, touch_config)
    return {**out, "model": model} if model and group != "letters" else out


def cell_dir(root: Path, seed: int, threads: int, cpu: str) -> Path:
    """Where `--keep-models` keeps a cell's models: one folder per (seed, threads, CPU),
    which `hcvae-run --models` reads."""
    slug = re.sub(r"[^a-z0-9]+", "-", cpu.lower()).strip("-") or "cpu"
    return Path(root) / f"seed{seed}_threads{threads}_{slug}"


def cell_key(run: dict) -> tuple:
    return run["seed"], run["threads"], run.get("cpu")


def summarize(runs: list[dict], seeds: list[int], thread_counts: list[int]) -> dict:
    """Per model: mean, standard deviation and worst case of each figure over every cell
    there is, on every CPU; `complete` when each (seed, threads) asked for has a cell on
    some CPU, and `met_in_worst_case` only then.

    Cells of several CPUs are pooled rather than kept as one matrix per CPU: the target is
    a worst case over seeds and machines, so a cell of another machine can only make the
    worst case worse, and a matrix of hours may be filled by machines that differ between
    sessions."""
    names = list(dict.fromkeys(n for r in runs for n in r["models"]))
    out = {}
    for name in names:
        have = [r for r in runs if name in r["models"]]
        cells = {(r["seed"], r["threads"]) for r in have}
        complete = all((s, t) in cells for s in seeds for t in thread_counts)
        per = {
            "cells": len(have),
            "complete": complete,
            "missing": [[s, t] for s in seeds for t in thread_counts if (s, t) not in cells],
            "cpus": sorted({r.get("cpu") or "unknown" for r in have}),
        }
        for key in have[0]["models"][name]:
            values = np.array([r["models"][name][key] for r in have])
            per[key] = {
                "mean": float(values.mean()),
                "std": float(values.std(ddof=1)) if len(values) > 1 else 0.0,
                "worst": float(values.max()),
                "target": QUALITY_TARGETS[key],
                "met_so_far": bool(values.max() <= QUALITY_TARGETS[key]),
                "met_in_worst_case": bool(complete and values.max() <= QUALITY_TARGETS[key]),
            }
        out[name] = per
    return out


def check_recipes(runs: list[dict], wanted: dict[str, dict], source: Path) -> None:
    """Raises ValueError where a cell of `runs` was trained with another schedule than
    this run's for the same model (the matrix holds one recipe)."""
    for r in runs:
        for name, sched in r.get("schedules", {}).items():
            if name in wanted and sched != wanted[name]:
                changed = sorted(
                    k for k in {*wanted[name], *sched} if sched.get(k) != wanted[name].get(k)
                )
                raise ValueError(
                    f"{source}: {name} (seed {r['seed']}, {r['threads']} thread(s)) was trained "
                    f"with another recipe ({', '.join(changed)} differ); use another --out"
                )
        if "schedules" not in r and any(n in wanted for n in r["models"]):
            raise ValueError(
                f"{source}: its runs do not record their schedules (made before --resume); "
                "use another --out"
            )


def _fail(message: str) -> None:
    """A user's mistake: one line, exit 2 (as every CLI of the project)."""
    print(f"bench_robustness: {message}", file=sys.stderr)
    sys.exit(2)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--models", nargs="+", default=["all"])
    parser.add_argument(
        "--touch-schedule",
        type=json.loads,
        default=None,
        help='changes to the touch schedule, as JSON, e.g. \'{"lr": 0.001, "steps": 2000}\' '
        "(the recipe experiments of docs/DESIGN.md)",
    )
    parser.add_argument(
        "--touch-config",
        default=None,
        help="changes to CVAE_traj's network (TouchCVAEConfig fields), as JSON, e.g. "
        "'{\"hidden\": 192}', or a network's name: shipped, table-1",
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/robustness.json"))
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep the cells already in --out (trained with this recipe) and train only the "
        "missing ones",
    )
    parser.add_argument(
        "--keep-models",
        type=Path,
        default=None,
        help="keep each cell's trained models under this folder (one subfolder per seed, "
        "thread count and CPU), to look at or score later; by default they are discarded",
    )
    parser.add_argument(
        "--shipped",
        type=Path,
        default=None,
        help="a training_summary.json of a run of the shipped recipe (e.g. "
        "hcvae/pretrained/training_summary.json, made by `make train`), counted as its seed "
        "and thread count instead of training that case again",
    )
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
        thread_counts = [int(t) for t in args.threads.split(",")]
        selected = select(DEMONSTRATOR_MODELS, args.models)
        args.touch_config = parse_touch_config(args.touch_config)
    except ValueError as e:
        _fail(str(e))
    wanted = {
        name: recipe(group, name, args.touch_schedule, args.touch_config)
        for group, name in selected
    }
    cores = os.cpu_count() or 1
    cpu = cpu_model()
    out = {
        "machine": machine_description(),
        "torch": str(torch.__version__),
        "runs": [],
    }
    if args.resume and args.out.exists():
        out = json.loads(args.out.read_text())
        try:
            check_recipes(out["runs"], wanted, args.out)
        except ValueError as e:
            _fail(str(e))
    out["date"] = datetime.now(UTC).isoformat(timespec="seconds")
    out.setdefault("commands", [])
    out["commands"].append(
        " ".join(["bench/bench_robustness.py", *(sys.argv[1:] if argv is None else argv)])
        + f"  # {out['date']}, {cpu}"
    )
    if args.shipped is not None and (args.touch_schedule or args.touch_config):
        _fail(
            "--shipped is a run of the shipped recipe; not with --touch-schedule or --touch-config"
        )
    if args.shipped is not None:
        shipped = json.loads(args.shipped.read_text())
        # the models this run of hcvae-train trained, under the summary's seed and threads
        this_run = set(shipped.get("this_run_models", []))
        models = [m for m in shipped["models"] if m["name"] in wanted and m["name"] in this_run]
        key = (shipped["seed"], shipped["threads"], cpu)
        if any(cell_key(r) == key for r in out["runs"]):
            _fail(f"{args.out} has seed {key[0]} at {key[1]} thread(s) already")
        out["runs"].append(
            {
                "seed": shipped["seed"],
                "threads": shipped["threads"],
                "workers": shipped["workers"],
                "cpu": cpu,  # the summary's machine: a shipped run is taken as this one's
                # a full run's wall time only (make train may retrain some models apart)
                "wall_time_s": shipped.get("this_run_wall_time_s")
                if len(shipped.get("this_run_models", [])) == len(shipped["models"])
                else None,
                "models": {m["name"]: target_figures(m) for m in models},
                "precision": {m["name"]: m.get("precision") for m in models},
                "schedules": {m["name"]: wanted[m["name"]] for m in models},
                "source": str(args.shipped),
            }
        )
    for threads in thread_counts:
        workers = max(1, cores // threads)
        for seed in seeds:
            run = next((r for r in out["runs"] if cell_key(r) == (seed, threads, cpu)), None)
            missing = [n for n in wanted if run is None or n not in run["models"]]
            if not missing:
                continue
            if run is None:
                run = {"seed": seed, "threads": threads, "workers": workers, "cpu": cpu}
                run.update(wall_time_s=0.0, models={}, precision={}, schedules={})
                out["runs"].append(run)
            with contextlib.ExitStack() as stack:
                if args.keep_models is None:
                    models_dir = Path(stack.enter_context(tempfile.TemporaryDirectory()))
                else:
                    models_dir = cell_dir(args.keep_models, seed, threads, cpu)
                    run["models_dir"] = str(models_dir)
                t0 = time.perf_counter()
                summary = train_models(
                    out_dir=models_dir,
                    models=missing,
                    seed=seed,
                    workers=workers,
                    threads=threads,
                    progress=False,
                    touch_schedule=args.touch_schedule,
                    touch_config=args.touch_config,
                )
                wall = time.perf_counter() - t0
            run["wall_time_s"] += wall
            for m in summary["models"]:
                run["models"][m["name"]] = target_figures(m)
                # bf16 autocast, or fp32 where this CPU has no bf16 LSTM
                run["precision"][m["name"]] = m.get("precision")
                run["schedules"][m["name"]] = wanted[m["name"]]
            print(
                f"seed {seed}, {threads} thread(s) x {workers} worker(s), "
                f"{', '.join(missing)}: {wall:.0f} s",
                flush=True,
            )
            atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")  # kept as it goes
    out["summary"] = summarize(
        out["runs"],
        sorted(set(MATRIX_SEEDS) | set(seeds)),
        sorted(set(MATRIX_THREADS) | set(thread_counts)),
    )
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for name, per in out["summary"].items():
        verdicts = []
        for k, v in per.items():
            if not isinstance(v, dict):
                continue
            verdict = (
                "met"
                if v["met_in_worst_case"]
                else "MISSED"
                if not v["met_so_far"]
                else ("met so far")
            )
            verdicts.append(
                f"{k} mean {v['mean']:.4g} sd {v['std']:.2g} worst {v['worst']:.4g} ({verdict})"
            )
        missing = f", missing (seed, threads): {per['missing']}" if per["missing"] else ""
        print(f"{name:>15} ({per['cells']} cells{missing}): " + ", ".join(verdicts))
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
