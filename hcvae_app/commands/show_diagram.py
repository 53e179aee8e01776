"""Render the station diagram to SVG (or PNG) at a chosen depth, without simulating.

Example:
    python tools/show_diagram.py --char A --touch short --depth 2 --out runs/diagram.svg
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_systems.scenario import Scenario
from hcvae_app.graphviz import station_diagram_picture


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--char", default="A")
    parser.add_argument("--touch", default="short")
    parser.add_argument("--tool", default=None)
    parser.add_argument("--depth", type=int, default=1, help="GetGraphvizString max_depth")
    parser.add_argument("--out", type=Path, default=Path("runs/diagram.svg"), help=".svg or .png")
    args = parser.parse_args(argv)

    from hcvae_common.cli import run_cli

    def run():
        picture = station_diagram_picture(
            Scenario(char=args.char, touch=args.touch, tool=args.tool),
            args.out,
            max_depth=args.depth,
        )
        print(picture.note or f"wrote {picture.path}")

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
