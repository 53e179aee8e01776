"""How much faster does a change of CVAE_traj's network train, on this machine?

Times short trainings of one touch (`train_touch`: the training loop, loss, precision and
batch that `hcvae-train` uses) for Table I's network and for each `--touch-config` change,
in interleaved rounds so that a drift of the machine's speed reaches every network alike.
Each round trains each network twice, for `--steps` and for a fifth of them: the
difference is the cost of the extra steps alone (a training also pays a fixed cost, about
as much as a hundred steps: the held-out evaluation, and the latent statistics and the
reported figures over the whole rotated training set). Reported per network: the median
over the rounds of the seconds a step and of the fixed cost, and their ratios to Table
I's in the same run. Accuracy is not judged here: a change's held-out figures over seeds
and threads come from `bench/bench_robustness.py --touch-config`.

Usage: .venv/bin/python bench/bench_train_step.py
       [--touch-config '{"encoder_frames_per_step": 10}' ...] [--steps 100] [--rounds 3]
       [--threads 1] [--fp32] [--touch pen-long] [--out bench/results/train_step.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from hcvae.demonstrator import TOUCH_STYLES, touch_draws
from hcvae.pipeline import (
    SHIPPED_TOUCH_CONFIG,
    machine_description,
    parse_touch_config,
    touch_model_config,
)
from hcvae.training import TOUCH_SCHEDULES, Schedule, precision, train_touch
from hcvae_common.atomic import atomic_write_text

DEFAULT_CHANGE = SHIPPED_TOUCH_CONFIG  # the shipped recipe's network against Table I's


def step_times(
    demos,
    changes: list[dict],
    steps: int,
    rounds: int,
    base: dict | None = None,
    schedule: Schedule = TOUCH_SCHEDULES["fast"],
) -> tuple[list[dict], list]:
    """Per network, its rounds' seconds a step and fixed seconds a training (lists), and
    the networks: `base` (Table I's by default) first, then `base` with each of
    `changes`, each trained with `schedule`'s loop and precision for the steps timed. The
    networks take turns within each round. `steps` >= 2."""
    n = demos.trajectories.shape[1]
    configs = [touch_model_config(n, {**(base or {}), **c}) for c in [{}, *changes]]
    short = max(1, steps // 5)
    times = [{"step_s": [], "fixed_s": []} for _ in configs]
    for _ in range(rounds):
        for i, config in enumerate(configs):
            wall = {}
            for k in (short, steps):
                timed = dataclasses.replace(schedule, steps=k, epochs=0, eval_every=k)
                r = train_touch(demos, schedule=timed, seed=0, config=config, progress=False)
                assert len(r.history["step"]) == k
                wall[k] = r.wall_time_s
            step_s = (wall[steps] - wall[short]) / (steps - short)
            times[i]["step_s"].append(step_s)
            times[i]["fixed_s"].append(wall[steps] - steps * step_s)
    return times, configs


def summarize(times: list[dict], changes: list[dict]) -> list[dict]:
    """`step_times`' rounds per network, with their medians and the ratios of Table I's
    medians to them (above 1: faster than Table I)."""
    networks = [{"change": {}, "note": "Table I"}] + [{"change": c} for c in changes]
    for net, t in zip(networks, times, strict=True):
        net.update(
            step_s_rounds=t["step_s"],
            step_s_median=float(np.median(t["step_s"])),
            fixed_s_rounds=t["fixed_s"],
            fixed_s_median=float(np.median(t["fixed_s"])),
        )
    for net in networks:
        net["step_speedup_vs_table_one"] = networks[0]["step_s_median"] / net["step_s_median"]
        net["fixed_speedup_vs_table_one"] = networks[0]["fixed_s_median"] / net["fixed_s_median"]
    return networks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--touch-config",
        action="append",
        default=None,
        help="a network change as JSON (TouchCVAEConfig fields); repeat for several "
        f"(default: {json.dumps(DEFAULT_CHANGE)})",
    )
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--fp32", action="store_true", help="fp32 even where the CPU has a bf16 LSTM"
    )
    parser.add_argument("--touch", default="pen-long", help=", ".join(TOUCH_STYLES))
    parser.add_argument("--out", type=Path, default=Path("bench/results/train_step.json"))
    args = parser.parse_args(argv)
    try:
        texts = args.touch_config or [json.dumps(DEFAULT_CHANGE)]
        changes = [parse_touch_config(c) for c in texts]
        for name, least in (("steps", 2), ("rounds", 1), ("threads", 1)):
            if getattr(args, name) < least:
                raise ValueError(f"--{name} must be at least {least}")
        if args.touch not in TOUCH_STYLES:
            raise ValueError(f"unknown touch {args.touch!r}; available: {', '.join(TOUCH_STYLES)}")
    except ValueError as e:  # json.JSONDecodeError is one
        print(f"bench_train_step: {e}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    demos = touch_draws([0], (args.touch,))[args.touch]
    schedule = dataclasses.replace(TOUCH_SCHEDULES["fast"], bf16=not args.fp32)
    times, _ = step_times(demos, changes, args.steps, args.rounds, schedule=schedule)
    networks = summarize(times, changes)
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "torch": str(torch.__version__),
        "threads": args.threads,
        "precision": precision(schedule),
        "touch": args.touch,
        "steps": args.steps,
        "rounds": args.rounds,
        "batch": TOUCH_SCHEDULES["fast"].batch_size,
        "command": " ".join(
            ["bench/bench_train_step.py", *(sys.argv[1:] if argv is None else argv)]
        ),
        "networks": networks,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for net in networks:
        print(
            f"{json.dumps(net['change']) if net['change'] else 'Table I':>32}: "
            f"{net['step_s_median'] * 1e3:6.1f} ms a step ({net['step_speedup_vs_table_one']:.2f}x "
            f"Table I's), {net['fixed_s_median']:5.1f} s fixed a training "
            f"({net['fixed_speedup_vs_table_one']:.2f}x)"
        )
    print(f"({out['precision']}, {args.threads} thread(s), {out['machine']}) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
