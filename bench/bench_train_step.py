"""How much faster does a change of CVAE_traj's network train, on this machine?

Times short trainings of one touch (`train_touch`: the training loop, loss, precision and
batch that `hcvae-train` uses, with one held-out evaluation at the end) for Table I's
network and for each `--touch-config` change, in interleaved rounds so that a drift of the
machine's speed reaches every network alike. Reported per network: the median seconds a
step over the rounds, and its ratio to Table I's in the same run. Accuracy is not judged
here: a change's held-out figures over seeds and threads come from
`bench/bench_robustness.py --touch-config`.

Usage: .venv/bin/python bench/bench_train_step.py
       [--touch-config '{"encoder_frames_per_step": 10}' ...] [--steps 100] [--rounds 3]
       [--threads 1] [--touch pen-long] [--out bench/results/train_step.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from hcvae.demonstrator import TOUCH_STYLES, touch_draws
from hcvae.pipeline import cpu_model, touch_model_config
from hcvae.training import TOUCH_SCHEDULES, precision, train_touch
from hcvae_common.atomic import atomic_write_text

DEFAULT_CHANGE = {"encoder_frames_per_step": 10}


def step_times(
    demos, changes: list[dict], steps: int, rounds: int, base: dict | None = None
) -> tuple[list[list[float]], list]:
    """Seconds a step of each network, one list of rounds per network, and the networks:
    `base` (Table I's by default) first, then `base` with each of `changes`. The networks
    take turns within each round."""
    schedule = dataclasses.replace(TOUCH_SCHEDULES["fast"], steps=steps, epochs=0, eval_every=steps)
    n = demos.trajectories.shape[1]
    configs = [touch_model_config(n, {**(base or {}), **c}) for c in [{}, *changes]]
    times = [[] for _ in configs]
    for _ in range(rounds):
        for i, config in enumerate(configs):
            r = train_touch(demos, schedule=schedule, seed=0, config=config, progress=False)
            assert len(r.history["step"]) == steps
            times[i].append(r.wall_time_s / steps)
    return times, configs


def main() -> int:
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
    parser.add_argument("--touch", default="pen-long", help=", ".join(TOUCH_STYLES))
    parser.add_argument("--out", type=Path, default=Path("bench/results/train_step.json"))
    args = parser.parse_args()
    try:
        changes = [json.loads(c) for c in args.touch_config or [json.dumps(DEFAULT_CHANGE)]]
        for c in changes:
            if not isinstance(c, dict):
                raise ValueError(f"--touch-config must be a JSON object, got {c!r}")
            touch_model_config(100, c)
        for name in ("steps", "rounds", "threads"):
            if getattr(args, name) < 1:
                raise ValueError(f"--{name} must be at least 1")
        if args.touch not in TOUCH_STYLES:
            raise ValueError(f"unknown touch {args.touch!r}; available: {', '.join(TOUCH_STYLES)}")
    except ValueError as e:  # json.JSONDecodeError is one
        print(f"bench_train_step: {e}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    demos = touch_draws([0], (args.touch,))[args.touch]
    times, _ = step_times(demos, changes, args.steps, args.rounds)
    medians = [float(np.median(t)) for t in times]
    networks = [{"change": {}, "note": "Table I"}] + [{"change": c} for c in changes]
    for net, t, m in zip(networks, times, medians, strict=True):
        net.update(step_s_rounds=t, step_s_median=m, speedup_vs_table_one=medians[0] / m)
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()}, {cpu_model()}",
        "torch": str(torch.__version__),
        "threads": args.threads,
        "precision": precision(TOUCH_SCHEDULES["fast"]),
        "touch": args.touch,
        "steps": args.steps,
        "rounds": args.rounds,
        "batch": TOUCH_SCHEDULES["fast"].batch_size,
        "command": " ".join(["bench/bench_train_step.py", *sys.argv[1:]]),
        "networks": networks,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for net in networks:
        print(
            f"{json.dumps(net['change']) if net['change'] else 'Table I':>32}: "
            f"{net['step_s_median'] * 1e3:6.1f} ms a step, "
            f"{net['speedup_vs_table_one']:.2f}x Table I's"
        )
    print(f"({out['precision']}, {args.threads} thread(s), {out['machine']}) -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
