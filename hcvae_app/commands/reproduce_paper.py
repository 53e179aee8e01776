"""Regenerate the paper's figures from this project's code, with measured numbers.

Writes docs/reproduction/*.png, docs/reproduction/metrics.json and docs/REPRODUCTION.md.

Examples:
    python tools/reproduce_paper.py              # the full report (under an hour on 2 cores)
    python tools/reproduce_paper.py --quick      # a subset, a few minutes
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, run_and_exit


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="draw a subset")
    parser.add_argument(
        "--jobs", type=int, default=None, help="worker processes (default: the number of cores)"
    )
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder of REPRODUCTION.md")
    args = parser.parse_args(argv)

    from hcvae_app.reproduce import reproduce
    from hcvae_common.cli import run_cli

    def run():
        if args.jobs is not None and args.jobs < 1:
            raise ValueError("--jobs must be at least 1")
        m = reproduce(out_dir=args.out, quick=args.quick, n_jobs=args.jobs)
        failed = m["failed_runs"]
        print(
            f"wrote {args.out / 'REPRODUCTION.md'} in {m['wall_time_s'] / 60:.1f} min"
            + (f"; {len(failed)} run(s) failed: {', '.join(failed)}" if failed else "")
        )

    return run_cli(run)


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
