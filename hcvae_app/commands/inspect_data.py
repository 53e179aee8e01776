"""The data report of a folder of recordings: what training will see, and where the data
does not fit the method (the same checks `hcvae-train` runs before training).

DIR is a data folder (DIR/letters/<letter>/*.csv, DIR/touch/<touch>/*.csv) or one model's
folder in it. Per file: the contact segments, the strokes per letter, line lengths, the
touch's amplitudes across and along its line and its cycles, the force levels and the
sample period. Writes data_report.json and a figure per model to --out.

Exits with status 2 only where training cannot work; otherwise it warns.

Examples:
    hcvae-inspect my_data
    hcvae-inspect my_data/touch/wipe --tool grinder --out runs/inspect
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, UsageError, run_and_exit, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("data", type=Path, help="a data folder, or one model's folder in it")
    parser.add_argument(
        "--out", type=Path, default=None, help="report folder (default: runs/inspect/<DIR name>)"
    )
    parser.add_argument("--tool", default=None, help="pen or grinder, for touches with none known")
    args = parser.parse_args(argv)
    return run_cli(lambda: run(args))


def run(args: argparse.Namespace) -> None:
    from hcvae.data_report import summary_rows
    from hcvae.pipeline import inspect_data

    out = args.out or Path("runs") / "inspect" / args.data.resolve().name
    reports = inspect_data(args.data, out_dir=out, tool=args.tool)
    for r in reports:
        kind = "letter" if r.group == "letters" else "touch"
        extra = f", {r.stroke_count} strokes" if r.stroke_count else ""
        extra += f", tool {r.tool}" if r.tool else ""
        print(f"{kind} {r.name}: {len(r.usable)} of {len(r.files)} recordings usable{extra}")
        for row in summary_rows(r):
            print(row)
        for w in r.warnings:
            print(f"  warning: {w}")
        for e in r.errors:
            print(f"  error: {e}")
    print(f"report -> {out}")
    failed = [r for r in reports if r.errors]
    if failed:
        raise UsageError(f"{failed[0].group}/{failed[0].name}: {failed[0].errors[0]}")


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
