"""Render the station diagram to SVG (or PNG) at a chosen depth, without simulating.

Example:
    python tools/show_diagram.py --char A --touch short --depth 2 --out runs/diagram.svg
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from hcvae_app.graphviz import station_diagram_picture
from hcvae_app.scenario_cli import add_scenario_arguments, scenario_from_args
from hcvae_common.cli import ArgumentParser, run_and_exit

MAX_DEPTH = 20  # deeper than the station's diagrams go


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--depth", type=int, default=1, help=f"GetGraphvizString max_depth, 0 to {MAX_DEPTH}"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/diagram.svg"), help=".svg or .png")
    args = parser.parse_args(argv)

    from hcvae_common.cli import run_cli

    def run():
        from drake_systems.plan import make_plan
        from hcvae_app.graphviz import picture_format

        if not 0 <= args.depth <= MAX_DEPTH:
            raise ValueError(f"--depth: expected 0 to {MAX_DEPTH}, got {args.depth}")
        picture_format(args.out)  # a bad --out before the plan's work

        plan = make_plan(scenario_from_args(args))
        picture = station_diagram_picture(plan, args.out, max_depth=args.depth)
        print(picture.note or f"wrote {picture.path}")

    return run_cli(run)


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
