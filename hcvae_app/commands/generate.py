"""Generate a letter with the hierarchical CVAE (no simulation) and plot it with its force.

Example:
    python tools/generate.py --char A --touch short --out runs/A-short.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--char", default="A")
    parser.add_argument("--touch", default="short")
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument(
        "--models",
        default=None,
        help="folder of checkpoints, searched before the shipped ones (default: the shipped ones)",
    )
    parser.add_argument(
        "--touch-method",
        default="cvae",
        help="the touch model's kind: cvae (CVAE_traj), or the baselines promp or dmp",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="figure path (default: runs/<char>-<touch>.png)"
    )
    args = parser.parse_args(argv)

    from hcvae.generate import generate_letter, to_robot_command
    from hcvae.plots import plot_letter
    from hcvae_common.cli import run_cli
    from hcvae_common.figures import save_figure

    def run():
        letter = generate_letter(
            args.char,
            args.touch,
            seed=args.seed,
            model_dir=args.models,
            touch_method=args.touch_method,
        )
        command = to_robot_command(letter.strokes)
        out = args.out or Path("runs") / f"{args.char}-{args.touch}.png"
        save_figure(plot_letter(letter, command), out)
        print(
            f"'{letter.char}' with {letter.touch}: {len(letter.strokes)} strokes, "
            f"{command.duration:.2f} s of command -> {out}"
        )

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
