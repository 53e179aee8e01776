"""Generate a letter or a text with the hierarchical CVAE (no simulation) and plot it with
its force.

Examples:
    python tools/generate.py --char A --touch short --out runs/A-short.png
    python tools/generate.py --text "HELLO WORLD" --size-mm 30
    hcvae-generate --char A --touch short --svg-out runs/A.svg   # for a pen plotter
    hcvae-generate --svg logo.svg --size-mm 60 --touch short --svg-out runs/logo-touch.svg
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, run_and_exit


def _parser() -> ArgumentParser:
    """The command's arguments."""
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--char", default="A")
    parser.add_argument("--text", default=None, help='a text instead of --char, e.g. "HELLO"')
    parser.add_argument(
        "--size-mm",
        type=float,
        default=None,
        help="letter height [mm] (default: a letter at its model's size, a text at 40 mm "
        "or smaller to fit)",
    )
    parser.add_argument(
        "--svg",
        type=Path,
        default=None,
        metavar="FILE.svg",
        help="an SVG drawing instead of --char, fitted on the plate (--size-mm: its height)",
    )
    parser.add_argument(
        "--force-n", type=float, default=None, help="a drawing's force [N] (default: the tool's)"
    )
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
    parser.add_argument(
        "--svg-out",
        type=Path,
        default=None,
        metavar="FILE.svg",
        help="also write the trajectory, the touch included, as single-line SVG paths (for "
        "a pen plotter; each path's width and data-force-n attribute carry the force)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    from hcvae.generate import generate_letter, generate_text
    from hcvae.plots import plot_letter
    from hcvae.robot_command import to_robot_command
    from hcvae_common.cli import run_cli
    from hcvae_common.figures import save_figure

    def run():
        if args.size_mm is not None and not args.size_mm > 0:
            raise ValueError(f"--size-mm must be positive, got {args.size_mm}")
        if args.svg is not None:
            from drake_systems.station import text_half_extent_m
            from hcvae.drawing import svg_drawing
            from hcvae.generate import generate_drawing

            if args.force_n is not None and not args.force_n > 0:
                raise ValueError(f"--force-n must be positive, got {args.force_n}")
            drawing = svg_drawing(
                args.svg,
                half_extent_m=text_half_extent_m(),
                size_m=None if args.size_mm is None else args.size_mm * 1e-3,
            )
            written = generate_drawing(
                drawing,
                args.touch,
                seed=args.seed,
                force_n=args.force_n,
                model_dir=args.models,
                touch_method=args.touch_method,
            )
            command = to_robot_command(written.strokes, glyphs=written.glyphs)
            name = args.svg.stem
        elif args.text is None and args.size_mm is None:
            written = generate_letter(
                args.char,
                args.touch,
                seed=args.seed,
                model_dir=args.models,
                touch_method=args.touch_method,
            )
            command, name = to_robot_command(written.strokes), written.char
        else:
            from drake_systems.station import text_half_extent_m

            written = generate_text(
                args.char if args.text is None else args.text,
                args.touch,
                seed=args.seed,
                size_m=None if args.size_mm is None else args.size_mm * 1e-3,
                half_extent_m=text_half_extent_m(),
                model_dir=args.models,
                touch_method=args.touch_method,
            )
            command = to_robot_command(written.strokes, glyphs=written.glyphs)
            name = "_".join(written.text.split())
        out = args.out or Path("runs") / f"{name}-{args.touch}.png"
        if args.svg_out is not None:
            from hcvae_app.svg import command_svg
            from hcvae_common.atomic import atomic_write_text

            if args.svg_out.suffix.lower() != ".svg":
                raise ValueError(f"--svg-out: {args.svg_out} is not an .svg file")
            svg = command_svg(command, title=f"{name} with {written.touch}")
            atomic_write_text(args.svg_out, svg)
            print(f"-> {args.svg_out}")
        save_figure(plot_letter(written, command), out)
        print(
            f"'{getattr(written, 'text', name)}' with {written.touch}: {len(written.strokes)} "
            f"strokes, {command.duration:.2f} s of command -> {out}"
        )
        for note in drawing.notes if args.svg is not None else ():
            print(f"note: {note}")

    return run_cli(run)


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
