"""A generated trajectory, the touch included, as single-line SVG paths: what a pen
plotter (vpype, AxiDraw) can draw of what the robot would (``hcvae-generate
--svg-out``).

One ``<path>`` per stroke (the tool down), in millimetres with y up as on the work
piece (the document flips it for SVG's y down), its points kept `SPACING_MM` apart along
the path. The pressure goes with each path twice: its ``stroke-width`` grows with the
stroke's mean force (`WIDTH_MM`, `WIDTH_MM_PER_N`), and ``data-force-n`` holds the
force at each of its points [N], for a plotter or a robot that can use it.
"""

from __future__ import annotations

import html

import numpy as np

from hcvae_common.runs import spaced, value_runs

SPACING_MM = 0.1
MARGIN_MM = 2.0
WIDTH_MM = 0.2  # a stroke's width at no force ...
WIDTH_MM_PER_N = 0.3  # ... and how much each newton of its mean force adds


def command_svg(command, *, title: str = "") -> str:
    """The SVG document of a `hcvae.robot_command.RobotCommand`: its strokes as paths."""
    xy_mm = command.position[:, :2] * 1e3
    stroke = np.asarray(command.stroke)
    runs = [(a, b) for a, b in value_runs(stroke) if stroke[a] >= 0]
    if not runs:
        raise ValueError("the command draws no stroke: nothing to write as SVG")
    drawn = np.vstack([xy_mm[a:b] for a, b in runs])
    lo, hi = drawn.min(axis=0) - MARGIN_MM, drawn.max(axis=0) + MARGIN_MM
    width, height = hi - lo
    paths = []
    for a, b in runs:
        keep = spaced(xy_mm[a:b], SPACING_MM) + a
        x = xy_mm[keep, 0] - lo[0]
        y = hi[1] - xy_mm[keep, 1]  # SVG's y points down
        d = "M " + " L ".join(f"{u:.3f},{v:.3f}" for u, v in zip(x, y, strict=True))
        force = command.force[keep]
        stroke_width = WIDTH_MM + WIDTH_MM_PER_N * float(np.mean(force))
        forces = " ".join(f"{f:.3f}" for f in force)
        paths.append(
            f'  <path id="stroke-{int(command.stroke[a])}" d="{d}" fill="none" stroke="black" '
            f'stroke-width="{stroke_width:.3f}" stroke-linecap="round" data-force-n="{forces}"/>'
        )
    head = (
        '<svg xmlns="http://www.w3.org/2000/svg" '
        f'width="{width:.2f}mm" height="{height:.2f}mm" viewBox="0 0 {width:.3f} {height:.3f}">'
    )
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', head]
    if title:
        lines.append(f"  <title>{html.escape(title)}</title>")
    return "\n".join([*lines, *paths, "</svg>", ""])
