"""Train VAE_point (stroke order) and CVAE_traj (touch) models.

Without --data, the seeded synthetic demonstrator writes the recordings first, and the
result is the shipped models. With --data DIR, every letters/<name>/ and touch/<name>/
folder of recordings in DIR is a model that can be trained (the touches with Table I's
network; the shipped recipe's network is `--touch-config shipped` away).

Examples:
    python tools/train.py --model all --out hcvae/pretrained
    python tools/train.py --data my_recordings --model pen-short --out my_models
    python tools/train.py --model A --schedule paper --out runs/paper_A
    python tools/train.py --data my_data --model wipe --tool grinder --steps 300 --out runs/try
    python tools/train.py --model touches --method promp --out runs/baselines
    python tools/train.py --data my_data --model wipe --touch-config shipped
    python tools/train.py --model touches --touch-config table-1
    python tools/train.py --data my_data --model wipe --touch-config '{"hidden": 192}'

Before training, the data report (hcvae-inspect) checks every model's recordings: its
warnings are printed, and a model trains on the recordings it calls usable (e.g. a
letter's recordings with the most common number of strokes); where training cannot work
it stops with the reason. After training, each model's figures are printed (a touch's
held-out position and force RMSE, a letter's worst stroke endpoint) and judged against the
quality targets: a warning names each figure over its target.
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, run_and_exit, run_cli

_TARGET_NAMES = {
    "position_m": "held-out position",
    "force_n": "held-out force",
    "endpoint_m": "worst stroke endpoint at z = 0",
}


def _shown(key: str, value: float) -> str:
    return f"{value:.4f} N" if key == "force_n" else f"{value * 1e3:.3f} mm"


def report_targets(models: list[dict]) -> int:
    """Prints, for the models just trained, whether their figures meet the quality targets
    (`hcvae.training.QUALITY_TARGETS`): a warning on stderr for each figure over its
    target, else one line that all meet them. A miss is not an error (the model is
    saved); it says that this run did not reproduce the demonstrations as well as the
    shipped recipe is measured to (docs/BENCHMARKS.md). Returns the number of misses."""
    from hcvae.training import QUALITY_TARGETS, missed_targets, target_figures

    judged = [m for m in models if target_figures(m)]
    misses = 0
    for m in judged:
        for key, value in missed_targets(m).items():
            misses += 1
            print(
                f"warning: {m['name']}: {_TARGET_NAMES[key]} {_shown(key, value)}, over the "
                f"target of {_shown(key, QUALITY_TARGETS[key])}",
                file=sys.stderr,
                flush=True,
            )
    if judged and not misses:
        print(
            f"all {len(judged)} model(s) meet the quality targets (touches held out: "
            f"{_shown('position_m', QUALITY_TARGETS['position_m'])} and "
            f"{_shown('force_n', QUALITY_TARGETS['force_n'])}; letters' endpoints "
            f"{_shown('endpoint_m', QUALITY_TARGETS['endpoint_m'])})"
        )
    return misses


def _parser() -> ArgumentParser:
    """The command's arguments."""
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--model",
        nargs="+",
        default=["all"],
        help="all, letters, touches, or model names (A, pen-short, ...)",
    )
    parser.add_argument("--data", type=Path, default=None, help="folder of recordings")
    parser.add_argument("--out", type=Path, default=Path("runs/models"), help="output folder")
    parser.add_argument("--schedule", default="fast", help="fast (minutes) or paper (Table I)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fp32", action="store_true", help="store weights in fp32, not fp16")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="processes training models side by side (default: one per core, at most one per model)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="torch threads per process (default: cores / workers)",
    )
    parser.add_argument(
        "--steps",
        type=int,
        default=None,
        help="optimiser steps per model, instead of the schedule's (a quick try)",
    )
    parser.add_argument(
        "--tool",
        default=None,
        help="pen or grinder: the tool the touches were demonstrated with (default: the "
        "import record's, else the name's prefix pen-/grinding-)",
    )
    parser.add_argument(
        "--method",
        default="cvae",
        help="touch models: cvae (CVAE_traj), or the movement-primitive baselines promp or dmp",
    )
    parser.add_argument(
        "--touch-config",
        default=None,
        help="changes to CVAE_traj's network as JSON (TouchCVAEConfig fields), on top of "
        "the default: Table I's with --data, the shipped network without (the decoder in "
        "the stroke's frame, 128 LSTM units: a touch trains several times faster, "
        "bench/bench_train_step.py). 'shipped' asks for the shipped network on your data, "
        "'table-1' for Table I's on the demonstrator (docs/DESIGN.md, 'Models')",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="let a model that misses its quality target replace one already in --out "
        "(default: the earlier model is kept, and a warning says so)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    def run():
        from hcvae.pipeline import parse_touch_config, train_models
        from hcvae.training import target_figures

        touch_config = parse_touch_config(args.touch_config)
        summary = train_models(
            out_dir=args.out,
            data_dir=args.data,
            models=args.model,
            schedule=args.schedule,
            seed=args.seed,
            half=not args.fp32,
            workers=args.workers,
            threads=args.threads,
            steps=args.steps,
            tool=args.tool,
            method=args.method,
            touch_config=touch_config,
            on_warning=lambda w: print(f"warning: {w}", file=sys.stderr, flush=True),
            force=args.force,
        )
        for m in summary["models"]:
            latent = (
                f"  active latent dims {m['active_units']}/{m['latent_dim']}"
                if "active_units" in m
                else ""
            )
            figures = target_figures(m)
            shown = " / ".join(_shown(k, v) for k, v in figures.items())
            if shown:
                shown = f"  {'endpoint' if 'endpoint_m' in figures else 'held-out'} {shown}"
            print(f"{m['kind']:>14} {m['name']:<16} {m['wall_time_s']:7.1f} s{shown}{latent}")
        print(
            f"trained {len(summary['this_run_models'])} model(s) in {summary['this_run_wall_time_s']:.0f} s "
            f"({summary['workers']} worker(s) x {summary['threads']} thread(s)) -> {args.out}"
        )
        report_targets([m for m in summary["models"] if m["name"] in summary["this_run_models"]])
        for k in summary["kept"]:
            missed = ", ".join(
                f"{_TARGET_NAMES[key]} {_shown(key, v)}" for key, v in k["missed"].items()
            )
            print(
                f"warning: {k['name']}: not saved, it missed its target ({missed}); the "
                f"earlier {k['name']} in {args.out} is kept (--force replaces it)",
                file=sys.stderr,
                flush=True,
            )

    return run_cli(run)


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
