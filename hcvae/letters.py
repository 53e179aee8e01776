"""The glyphs the demonstrator writes: the 26 capitals and the 10 digits, with their
stroke order as a person writes them with a pen.

The paper's 15 letters (Fig. 11) are made only of straight lines: each stroke there is a
line (start, end). The other glyphs have curved strokes and strokes that turn a corner
without lifting the pen. Every stroke here is a polyline in millimetres, in a 40 mm-high
box whose lower-left corner is the origin (a curve as a dense polyline); the pen is lifted
between strokes. `hcvae.strokes.via_points` turns a stroke into the lines the models
learn (a straight stroke stays one line).
"""

from __future__ import annotations

import numpy as np

HEIGHT_MM = 40.0

# The paper's letters: (x0, y0, x1, y1) per stroke, in drawing order.
_LINES_MM: dict[str, tuple[tuple[float, float, float, float], ...]] = {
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
PAPER_LETTERS: tuple[str, ...] = tuple(_LINES_MM)


def _arc(cx, cy, rx, ry, a0_deg, a1_deg, step_deg: float = 3.0) -> np.ndarray:
    """Points of an elliptic arc from angle a0 to a1 (counter-clockwise when a1 > a0)."""
    n = max(2, int(np.ceil(abs(a1_deg - a0_deg) / step_deg)) + 1)
    a = np.deg2rad(np.linspace(a0_deg, a1_deg, n))
    return np.c_[cx + rx * np.cos(a), cy + ry * np.sin(a)]


def _path(*parts) -> np.ndarray:
    """One pen-down stroke from points and arcs, in order (repeated joints dropped)."""
    pts = np.concatenate([np.atleast_2d(np.asarray(p, dtype=float)) for p in parts])
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9]
    return pts[keep]


_CURVED_MM: dict[str, tuple[np.ndarray, ...]] = {
    "B": (
        _path((0, 40), (0, 0)),
        _path(
            (0, 40),
            (14, 40),
            _arc(14, 30, 11, 10, 90, -90),
            (0, 20),
            (16, 20),
            _arc(16, 10, 12, 10, 90, -90),
            (0, 0),
        ),
    ),
    "C": (_path(_arc(16, 20, 16, 20, 40, 320)),),
    "D": (
        _path((0, 40), (0, 0)),
        _path((0, 40), (10, 40), _arc(10, 20, 20, 20, 90, -90), (0, 0)),
    ),
    "G": (_path(_arc(16, 20, 16, 20, 40, 360), (18, 20)),),
    "J": (_path((24, 40), (24, 12), _arc(12, 12, 12, 12, 0, -180)),),
    "O": (_path(_arc(15, 20, 15, 20, 90, 450)),),
    "P": (
        _path((0, 40), (0, 0)),
        _path((0, 40), (16, 40), _arc(16, 30, 12, 10, 90, -90), (0, 20)),
    ),
    "Q": (_path(_arc(15, 20, 15, 20, 90, 450)), _path((18, 10), (32, -2))),
    "R": (
        _path((0, 40), (0, 0)),
        _path((0, 40), (16, 40), _arc(16, 30, 12, 10, 90, -90), (0, 20)),
        _path((12, 20), (28, 0)),
    ),
    "S": (_path(_arc(15, 30, 14, 10, 30, 270), _arc(15, 10, 14, 10, 90, -150)),),
    "U": (_path((0, 40), (0, 15), _arc(15, 15, 15, 15, 180, 360), (30, 40)),),
    "0": (_path(_arc(10, 20, 10, 20, 90, 450)),),  # narrower than an O
    "1": (_path((4, 31), (14, 40), (14, 0)),),
    "2": (_path(_arc(14, 28, 13, 12, 160, -40), (0, 0), (28, 0)),),
    "3": (_path(_arc(14, 30, 12, 10, 150, -90), _arc(14, 10, 13, 10, 90, -150)),),
    "4": (_path((22, 40), (0, 12), (30, 12)), _path((22, 28), (22, 0))),
    "5": (_path((26, 40), (4, 40), (2, 23), _arc(14, 13, 14, 13, 140, -150)),),
    "6": (_path(_arc(15, 20, 15, 20, 60, 270), _arc(15, 11, 13, 11, -90, 270)),),
    "7": (_path((0, 40), (30, 40), (10, 0)),),
    "8": (
        _path(
            _arc(15, 30, 11, 10, 90, 270),
            _arc(15, 10, 13, 10, 90, -270),
            _arc(15, 30, 11, 10, -90, 90),
        ),
    ),
    "9": (_path(_arc(15, 29, 12, 11, 0, 360), (27, 0)),),
}

GLYPH_STROKES_MM: dict[str, tuple[np.ndarray, ...]] = {
    **{c: tuple(np.array(s, float).reshape(2, 2) for s in v) for c, v in _LINES_MM.items()},
    **_CURVED_MM,
}
# every glyph the demonstrator writes, and so the shipped stroke-order models
GLYPHS: tuple[str, ...] = tuple(sorted(GLYPH_STROKES_MM, key=lambda c: (c.isdigit(), c)))
LETTERS = GLYPHS  # the name the rest of the code base has always used


def glyph_strokes(char: str) -> list[np.ndarray]:
    """The pen-down strokes of `char`, each a (K, 2) polyline in metres, the glyph's
    bounding box centred on the origin."""
    strokes = [np.asarray(s, dtype=float) * 1e-3 for s in GLYPH_STROKES_MM[char]]
    pts = np.concatenate(strokes)
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    return [s - centre for s in strokes]


def glyph(char: str) -> np.ndarray:
    """(M, 2, 2) start and end points of the lines of `char` in metres, centred on the
    origin: each stroke split at its corners into lines (`hcvae.strokes.via_points`),
    as the stroke-order model learns it."""
    from hcvae.strokes import scale_of, via_points

    strokes = glyph_strokes(char)
    height = scale_of(strokes)
    lines = []
    for s in strokes:
        v = via_points(s, height)
        lines.extend(zip(v[:-1], v[1:], strict=True))
    return np.asarray(lines)


def lines_per_stroke(char: str) -> tuple[int, ...]:
    """How many lines each stroke of `char` is split into (`glyph`)."""
    from hcvae.strokes import scale_of, via_structure

    strokes = glyph_strokes(char)
    height = scale_of(strokes)
    return tuple(via_structure(s, height).lines for s in strokes)
