"""What does a retrain reproduce bit for bit?

- **Threads** (always): one touch's shipped network (`hcvae.pipeline.SHIPPED_TOUCH_CONFIG`)
  and schedule, trained for `--steps` on the demonstrator's seed-0 data at each of
  `--threads` torch threads in this process, in this CPU's precision (bf16 autocast
  where its torch has a bf16 LSTM, `hcvae.training.precision`) and in fp32: are the
  weights equal (`torch.equal` on every tensor), and by how much do they differ.
- **Two model folders** (`--compare A B`, e.g. the shipped models and a retrain on
  another machine): for each checkpoint in both, whether the weights are equal, the
  largest difference in a weight, the CPU and precision each records, and the figures
  the targets judge (`hcvae.training.target_figures`) from each folder's
  training_summary.json.

Usage: .venv/bin/python bench/bench_reproducibility.py [--touch pen-short] [--steps 60]
       [--threads 1,2] [--compare A B] [--out bench/results/reproducibility.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import torch

from hcvae.checkpoint import load_checkpoint
from hcvae.demonstrator import TOUCH_STYLES, touch_draws
from hcvae.pipeline import (
    SHIPPED_TOUCH_CONFIG,
    job_recipe,
    machine_description,
    model_schedule,
    touch_model_config,
)
from hcvae.training import precision, target_figures, train_touch
from hcvae_common.atomic import atomic_write_text


def weight_difference(a: dict, b: dict) -> dict:
    """Whether two state dicts are equal tensor by tensor, and their largest difference."""
    equal = all(torch.equal(a[k], b[k]) for k in a)
    largest = max(float((a[k].double() - b[k].double()).abs().max()) for k in a)
    return {"equal": equal, "max_abs_difference": largest}


def _verdict(difference: dict) -> str:
    if difference["equal"]:
        return "equal"
    return f"differ by up to {difference['max_abs_difference']:.3g}"


def thread_check(touch: str, steps: int, thread_counts: list[int]) -> dict:
    """The same training at each thread count, per precision ("bf16" only where it runs)."""
    demos = touch_draws([0], (touch,))[touch]
    config = touch_model_config(demos.trajectories.shape[1], SHIPPED_TOUCH_CONFIG)
    base = dataclasses.replace(
        model_schedule("touch", "fast", None, job_recipe(touch, True)),
        steps=steps,
        epochs=0,
        eval_every=max(1, steps // 2),
    )
    previous = torch.get_num_threads()
    out = {}
    try:
        for name in ("bf16", "fp32"):
            schedule = dataclasses.replace(base, bf16=name == "bf16")
            if precision(schedule) != name:
                out[name] = {"skipped": "this CPU's torch has no bf16 LSTM"}
                continue
            states, figures = {}, {}
            for threads in thread_counts:
                torch.set_num_threads(threads)
                result = train_touch(
                    demos, schedule=schedule, seed=0, config=config, progress=False
                )
                states[threads] = {k: v.clone() for k, v in result.model.state_dict().items()}
                figures[threads] = result.metrics["heldout_rotations"]
            first = thread_counts[0]
            out[name] = {
                "figures": {str(t): figures[t] for t in thread_counts},
                "against_first": {
                    str(t): weight_difference(states[first], states[t]) for t in thread_counts[1:]
                },
            }
    finally:
        torch.set_num_threads(previous)
    return out


def _summary_figures(folder: Path) -> dict:
    path = folder / "training_summary.json"
    if not path.exists():
        return {}
    return {m["name"]: target_figures(m) for m in json.loads(path.read_text())["models"]}


def compare_folders(a: Path, b: Path) -> dict:
    """Per checkpoint name in both folders: `weight_difference`, what each records of its
    training (CPU, precision, threads), and each folder's target figures for it."""
    figures_a, figures_b = _summary_figures(a), _summary_figures(b)
    out = {}
    for path_b in sorted(b.glob("*.pt")):
        path_a = a / path_b.name
        if not path_a.exists():
            continue
        ca, cb = load_checkpoint(path_a), load_checkpoint(path_b)
        row = weight_difference(ca.model.state_dict(), cb.model.state_dict())
        for label, ckpt in (("a", ca), ("b", cb)):
            prov = ckpt.provenance
            row[f"{label}_trained_on"] = {
                "cpu": prov.get("cpu"),
                "threads": prov.get("threads"),
                "precision": prov.get("metrics", {}).get("precision"),
                "torch": prov.get("torch"),
            }
        row["a_figures"] = figures_a.get(ca.name, {})
        row["b_figures"] = figures_b.get(cb.name, {})
        out[path_b.stem] = row
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--touch", default="pen-short", choices=sorted(TOUCH_STYLES))
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"), default=None)
    parser.add_argument("--out", type=Path, default=Path("bench/results/reproducibility.json"))
    args = parser.parse_args(argv)
    try:
        thread_counts = [int(t) for t in args.threads.split(",")]
        if len(thread_counts) < 2 or min(thread_counts) < 1 or args.steps < 1:
            raise ValueError("--threads needs two or more counts >= 1, and --steps >= 1")
        for folder in args.compare or ():
            if not folder.is_dir():
                raise ValueError(f"--compare: no such folder {folder}")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "torch": str(torch.__version__),
        "command": "bench/bench_reproducibility.py "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "threads": {
            "touch": args.touch,
            "steps": args.steps,
            **thread_check(args.touch, args.steps, thread_counts),
        },
    }
    if args.compare:
        a, b = args.compare
        result["compare"] = {"a": str(a), "b": str(b), "models": compare_folders(a, b)}
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    for name in ("bf16", "fp32"):
        row = result["threads"][name]
        if "skipped" in row:
            print(f"{name}: skipped ({row['skipped']})")
            continue
        for t, d in row["against_first"].items():
            print(
                f"{name}: {args.touch}, {args.steps} steps, {t} threads against "
                f"{thread_counts[0]}: {_verdict(d)}"
            )
    for stem, row in result.get("compare", {}).get("models", {}).items():
        print(
            f"{stem}: {_verdict(row)} ({row['a_trained_on']['cpu']}, {row['a_trained_on']['precision']} "
            f"against {row['b_trained_on']['cpu']}, {row['b_trained_on']['precision']})"
        )
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
