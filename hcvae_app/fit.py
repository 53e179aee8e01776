"""Before a run: does the touch fit the strokes it is asked to draw?

A touch model learned from data that is not a line drawn with a touch (wiping circles,
say) decodes that motion around every stroke, and a simulation of it would mark the plate
with something that is not the letter. `check_fit` finds that in the decoded command, in
milliseconds, and refuses the run with the reason; what only deserves a word goes into
the run's notes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_systems.signals import Command, StrokePoint, index, span
from drake_systems.station import EDGE_MARGIN_M
from hcvae.data_report import LINE_DEVIATION_LIMIT
from hcvae.tool import tool_spec
from hcvae_app.marks import distance_to_segment

_START, _END = span(StrokePoint, "x_s", "y_s"), span(StrokePoint, "x_e", "y_e")

_U, _V, _FZ, _STROKE = (index(Command, f) for f in ("u", "v", "fz", "stroke"))


# the shipped touches' shortest demonstrated lines are 10 mm (short) and 20 mm (long)
STRAY_FLOOR_CAP_M = 0.02


class FitError(ValueError):
    """The touch does not fit the strokes, the work piece or the tool; the run is refused."""


@dataclass(frozen=True)
class FitReport:
    """What `check_fit` measured.

    Attributes:
        stray_ratio: per stroke, how far the decoded command strays from the stroke's
            line, as a fraction of the stroke's length (at least the touch's shortest
            demonstrated line).
        max_force_n: the largest commanded force.
        extent_m: the largest |u|, |v| of the drawing in the surface's coordinates.
        notes: what is worth a word but does not stop the run.
    """

    stray_ratio: list[float]
    max_force_n: float
    extent_m: list[float]
    notes: list[str]


def check_fit(
    command: np.ndarray,
    stroke_points: np.ndarray,
    *,
    half_extent_m: np.ndarray,
    tool: str,
    safety_force_n: float,
    touch_name: str,
    touch_length_range_m: tuple[float, float],
) -> FitReport:
    """Checks the decoded command against the strokes, the work piece and the tool.

    Args:
        command: (`Command` fields, T) samples of the command trajectory.
        stroke_points: (M, 6) VAE_point's strokes, in the surface's coordinates (u, v).
        half_extent_m: |u|, |v| the work piece's surface reaches from its centre.

    Raises:
        FitError: the command strays from a stroke's line by more than
            `LINE_DEVIATION_LIMIT` of its length, or of the touch's shortest demonstrated
            line where the stroke is shorter (the data report's rule for a line),
            leaves the plate, or asks for more force than the tool's range or the safety
            limit. The message gives every reason.
    """
    xy = np.c_[command[_U], command[_V]]
    stroke = np.round(command[_STROKE]).astype(int)
    reasons, notes, strays, strayed = [], [], [], False
    # a touch's own motion does not shrink below its shortest demonstrated line: a line
    # shorter than that (a small letter's, a curve's) is judged at that length, but at no
    # more than `STRAY_FLOOR_CAP_M` (a touch shown only on long strokes gets no more room)
    floor = float(np.clip(touch_length_range_m[0], 1e-3, STRAY_FLOOR_CAP_M))
    for k, p in enumerate(stroke_points):
        on = stroke == k
        a, b = p[_START], p[_END]
        length = float(np.linalg.norm(b - a))
        stray = float(distance_to_segment(xy[on], a, b).max()) if on.any() else 0.0
        strays.append(stray / max(length, floor))
        if stray > LINE_DEVIATION_LIMIT * max(length, floor):
            strayed = True
            reasons.append(
                f"stroke {k + 1} ({length * 1e3:.0f} mm) is drawn up to {stray * 1e3:.0f} mm "
                "away from its line"
            )
    drawing = stroke >= 0
    extent = np.abs(xy[drawing]).max(axis=0) if drawing.any() else np.zeros(2)
    room = np.asarray(half_extent_m) - EDGE_MARGIN_M
    if np.any(extent > room):
        reasons.append(
            f"the drawing reaches {extent.max() * 1e3:.0f} mm from the work piece's centre, past "
            f"its usable half-size of {room.min() * 1e3:.0f} mm"
        )
    fz = command[_FZ]
    peak = float(fz.max()) if fz.size else 0.0
    hi = tool_spec(tool).force_range_n[1]
    if peak > hi:
        reasons.append(f"it commands up to {peak:.1f} N, over the {tool}'s range of {hi:g} N")
    if peak > safety_force_n:
        reasons.append(f"it commands {peak:.1f} N, over the safety limit of {safety_force_n:g} N")
    lengths = np.linalg.norm(stroke_points[:, _END] - stroke_points[:, _START], axis=1)
    lo = touch_length_range_m[0]
    too_short = [k + 1 for k, length in enumerate(lengths) if length < 0.5 * lo]
    if too_short:
        shown = ", ".join(map(str, too_short[:8]))
        if len(too_short) > 8:
            shown += f" and {len(too_short) - 8} more"
        notes.append(
            f"stroke(s) {shown} are shorter than half the touch's "
            f"shortest demonstrated line ({lo * 1e3:.0f} mm): the touch is drawn there as that "
            "line's, made smaller"
        )
    if reasons:
        hint = (
            " (its demonstrations are probably not lines drawn with a touch: see hcvae-inspect)"
            if strayed
            else ""
        )
        raise FitError(
            f"touch '{touch_name}' does not fit this letter: " + "; ".join(reasons) + hint
        )
    return FitReport(stray_ratio=strays, max_force_n=peak, extent_m=extent.tolist(), notes=notes)
