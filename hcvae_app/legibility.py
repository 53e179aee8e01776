"""Reading the glyphs back from the marks on the plate, without being told which they are.

For each character's cell (where the run placed it: the bounding box of its commanded
lines), every candidate glyph's reference strokes (`hcvae.letters`) are scaled to the
cell's height and centred on it, and compared with the marked pixels in the cell by a
symmetric chamfer distance: the mean distance from the marks to the glyph's strokes plus
the mean distance from the strokes to the marks. The glyph read is the nearest; a glyph
is legible when it is the one written, by a margin over the runner-up.

The chamfer distance sees a missing stroke (the strokes far from any mark), an extra
one (marks far from the strokes) and a wrong shape of the same size ('O' against '0'),
which a share of marks within a band around the strokes does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from hcvae.letters import GLYPHS, glyph_strokes
from hcvae.strokes import arc_length, at_fractions
from hcvae_app.marks import MarkImage

SAMPLE_M = 5e-4  # the reference strokes are sampled this finely [m]
# the cell's marks are searched this far around the commanded lines' box [m]
CELL_PAD_M = 0.004
# shifts of the reference tried, to absorb where the decoded letter sits in its box [m]
SHIFTS_M = (-0.0015, 0.0, 0.0015)
# legible: the glyph written is read, and its distance is at most this fraction of the
# runner-up's
LEGIBLE_RATIO = 0.85


@dataclass(frozen=True)
class Reading:
    """What a cell's marks read as.

    Attributes:
        char: the nearest glyph; distance_m: its chamfer distance.
        runner_up: the next nearest glyph; runner_up_m: its distance.
    """

    char: str
    distance_m: float
    runner_up: str
    runner_up_m: float

    def legible_as(self, char: str) -> bool:
        return self.char == char and self.distance_m <= LEGIBLE_RATIO * self.runner_up_m


def _reference(char: str, height_m: float) -> np.ndarray:
    """(P, 2) points along the glyph's strokes, its box centred on 0, `height_m` high."""
    strokes = glyph_strokes(char)
    scale = height_m / max(np.ptp(np.concatenate(strokes)[:, 1]), 1e-9)
    return np.concatenate(
        [
            at_fractions(
                s * scale, np.linspace(0, 1, max(2, int(arc_length(s)[-1] * scale / SAMPLE_M)))
            )
            for s in strokes
        ]
    )


def read_glyph(
    image: np.ndarray,
    spec: MarkImage,
    box_m: tuple[float, float, float, float],
    candidates: tuple[str, ...] = GLYPHS,
) -> Reading | None:
    """Reads the marks of `image` (laid out by `spec`) in the cell `box_m` (x_min, x_max,
    y_min, y_max of the commanded lines, plate frame) as one of `candidates`. None where
    the cell holds no mark."""
    x0, x1, y0, y1 = box_m
    coords = spec.centres_m
    rows, cols = np.nonzero(image > 0)
    p = np.c_[coords[cols], coords[rows]]
    inside = (
        (p[:, 0] >= x0 - CELL_PAD_M)
        & (p[:, 0] <= x1 + CELL_PAD_M)
        & (p[:, 1] >= y0 - CELL_PAD_M)
        & (p[:, 1] <= y1 + CELL_PAD_M)
    )
    marks = p[inside]
    if not len(marks):
        return None
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    marks_tree = cKDTree(marks)
    scores = {}
    for c in candidates:
        ref = _reference(c, y1 - y0) + centre
        ref_tree = cKDTree(ref)
        best = np.inf
        for shift in np.array([(dx, dy) for dx in SHIFTS_M for dy in SHIFTS_M]):
            to_marks = marks_tree.query(ref + shift)[0].mean()
            to_ref = ref_tree.query(marks - shift)[0].mean()  # the same pairs, shifted back
            best = min(best, float(to_marks + to_ref))
        scores[c] = best
    ranked = sorted(scores, key=scores.get)
    second = ranked[1] if len(ranked) > 1 else ranked[0]
    return Reading(ranked[0], scores[ranked[0]], second, scores[second])


def glyph_boxes(stroke_points: np.ndarray, glyph_of_line: np.ndarray) -> dict[int, tuple]:
    """Each character's cell: the box of its commanded lines (plate frame)."""
    pts = np.asarray(stroke_points, dtype=float)
    out = {}
    for g in np.unique(glyph_of_line):
        xy = pts[glyph_of_line == g].reshape(-1, 2, 3)[..., :2].reshape(-1, 2)
        out[int(g)] = (xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max())
    return out
