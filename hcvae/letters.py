"""Stroke order of the paper's 15 letters (Fig. 11), as a person writes them with a pen.

Each stroke is a straight line (start, end) in millimetres, in a 40 mm-high box whose
lower-left corner is the origin. The pen is lifted between strokes.
"""

from __future__ import annotations

import numpy as np

HEIGHT_MM = 40.0

# (x0, y0, x1, y1) per stroke, in drawing order.
GLYPHS_MM: dict[str, tuple[tuple[float, float, float, float], ...]] = {
    "A": ((15, 40, 0, 0), (15, 40, 30, 0), (5, 14, 25, 14)),
    "E": ((0, 40, 0, 0), (0, 40, 26, 40), (0, 20, 22, 20), (0, 0, 26, 0)),
    "F": ((0, 40, 0, 0), (0, 40, 26, 40), (0, 20, 22, 20)),
    "H": ((0, 40, 0, 0), (30, 40, 30, 0), (0, 20, 30, 20)),
    "I": ((15, 40, 15, 0),),
    "K": ((0, 40, 0, 0), (28, 40, 2, 16), (9, 23, 28, 0)),
    "L": ((0, 40, 0, 0), (0, 0, 26, 0)),
    "M": ((0, 0, 0, 40), (0, 40, 15, 12), (15, 12, 30, 40), (30, 40, 30, 0)),
    "N": ((0, 0, 0, 40), (0, 40, 30, 0), (30, 0, 30, 40)),
    "T": ((0, 40, 30, 40), (15, 40, 15, 0)),
    "V": ((0, 40, 15, 0), (15, 0, 30, 40)),
    "W": ((0, 40, 10, 0), (10, 0, 20, 32), (20, 32, 30, 0), (30, 0, 40, 40)),
    "X": ((0, 40, 30, 0), (30, 40, 0, 0)),
    "Y": ((0, 40, 15, 20), (30, 40, 15, 20), (15, 20, 15, 0)),
    "Z": ((0, 40, 30, 40), (30, 40, 0, 0), (0, 0, 30, 0)),
}
LETTERS: tuple[str, ...] = tuple(GLYPHS_MM)


def glyph(char: str) -> np.ndarray:
    """(M, 2, 2) stroke start/end points in metres, centred on the origin."""
    strokes = np.asarray(GLYPHS_MM[char], dtype=float).reshape(-1, 2, 2) * 1e-3
    lo = strokes.reshape(-1, 2).min(axis=0)
    hi = strokes.reshape(-1, 2).max(axis=0)
    return strokes - (lo + hi) / 2
