"""Strokes with shape: a pen-down stroke as the lines the models learn.

The paper models a stroke as one line (start, end). A handwritten stroke may curve (an
'O'), or turn corners without the pen lifting (a '1', an 'A' in one stroke). Such a
stroke is split into lines through via points:

1. corners: where the path turns by more than `CORNER_DEG` within a few millimetres;
2. between two corners, the fewest lines of equal arc length whose chords stay within
   `tolerance` of the path (a straight piece stays one line).

Recordings of one letter are given one structure (`consistent_via_points`): the most
common (corners, lines per piece) among them is taken, its via points are placed at the
same arc-length fractions in every recording (a corner snapped to that recording's own
corner), so every recording gives the same number of lines in the same order.

A straight stroke, with no corner, is exactly the paper's line.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

# The columns of a letter's (M, 6) stroke points, VAE_point's output: each line's start
# and end on the work piece [m] and the normal force there [N] (`drake_systems.signals`
# names them as the `StrokePoint` view)
STROKE_POINT_FIELDS = ("x_s", "y_s", "fz_s", "x_e", "y_e", "fz_e")
START_XY = slice(STROKE_POINT_FIELDS.index("x_s"), STROKE_POINT_FIELDS.index("y_s") + 1)
END_XY = slice(STROKE_POINT_FIELDS.index("x_e"), STROKE_POINT_FIELDS.index("y_e") + 1)

CORNER_DEG = 45.0  # a turn sharper than this within CORNER_WINDOW is a corner
CORNER_WINDOW = 0.06  # of the letter's height, each side of the corner (2.4 mm at 40 mm)
TOLERANCE = 0.025  # chord deviation allowed, of the letter's height (1 mm at 40 mm)
MIN_TOLERANCE_M = 3e-4
MAX_LINES_PER_PIECE = 12
_SNAP = 0.1  # a template corner snaps to a recording's corner this near (arc fraction)


def arc_length(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length of an (N, >=2) path over its x, y columns, from 0."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1))]


def at_fractions(path: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """The path's rows (all columns, linearly interpolated) at arc-length fractions."""
    s = arc_length(path)
    if s[-1] <= 0:
        return np.repeat(path[:1], len(fractions), axis=0)
    keep = np.r_[True, np.diff(s) > 0]  # np.interp needs increasing abscissae
    s, p = s[keep] / s[-1], path[keep]
    return np.stack([np.interp(fractions, s, p[:, c]) for c in range(p.shape[1])], axis=1)


def _corner_fractions(path: np.ndarray, window_m: float) -> list[float]:
    s = arc_length(path)
    length = s[-1]
    if length < 4 * window_m:
        return []
    grid = np.linspace(0, length, max(50, int(length / (window_m / 4))))
    xy = np.stack([np.interp(grid, s, path[:, c]) for c in range(2)], axis=1)
    step = max(1, int(round(window_m / (grid[1] - grid[0]))))
    back = xy[step:-step] - xy[: -2 * step]
    fwd = xy[2 * step :] - xy[step:-step]
    cos = np.sum(back * fwd, axis=1) / (
        np.linalg.norm(back, axis=1) * np.linalg.norm(fwd, axis=1) + 1e-12
    )
    turn = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    centres = grid[step:-step]
    found: list[float] = []
    order = np.argsort(-turn)
    for i in order:  # non-maximum suppression within two windows
        if turn[i] < CORNER_DEG:
            break
        if all(abs(centres[i] - c) > 2 * window_m for c in found):
            found.append(float(centres[i]))
    return sorted(f / length for f in found)


def _lines_for(
    path: np.ndarray, a: float, b: float, tolerance_m: float, max_lines: int = MAX_LINES_PER_PIECE
) -> int:
    """The fewest equal-arc-length lines from fraction a to b within tolerance (at most
    `max_lines`)."""
    s = arc_length(path)
    f = s / s[-1] if s[-1] > 0 else s
    inside = (f >= a) & (f <= b)
    pts = path[inside, :2]
    if len(pts) < 3:
        return 1
    fr = f[inside]
    for k in range(1, max_lines + 1):
        knots = np.linspace(a, b, k + 1)
        v = at_fractions(path[:, :2], knots)
        seg = np.clip(np.searchsorted(knots, fr, side="right") - 1, 0, k - 1)
        p0, p1 = v[seg], v[seg + 1]
        d = p1 - p0
        t = np.clip(np.sum((pts - p0) * d, 1) / np.maximum(np.sum(d * d, 1), 1e-18), 0, 1)
        dev = np.linalg.norm(pts - (p0 + t[:, None] * d), axis=1).max()
        if dev <= tolerance_m:
            return k
    return max_lines


@dataclass(frozen=True)
class ViaStructure:
    """Where one stroke's via points sit: arc-length fractions from 0 to 1, and whether
    each is a corner (the ends are not)."""

    fractions: tuple[float, ...]
    corner: tuple[bool, ...]

    @property
    def lines(self) -> int:
        return len(self.fractions) - 1

    @property
    def signature(self) -> tuple:
        """What two recordings must share to have the same structure: the lines between
        consecutive corners."""
        cuts = [i for i, c in enumerate(self.corner) if c]
        bounds = [0, *cuts, len(self.fractions) - 1]
        return tuple(b - a for a, b in zip(bounds[:-1], bounds[1:], strict=True))


def scale_of(paths: list[np.ndarray]) -> float:
    """The letter's size [m] that the tolerances are relative to: the larger extent of
    all its strokes (its height, for a capital or a digit)."""
    pts = np.concatenate([p[:, :2] for p in paths])
    return float(max(np.ptp(pts[:, 1]), np.ptp(pts[:, 0]), 1e-3))


def via_structure(
    path: np.ndarray,
    height_m: float,
    *,
    tolerance_m: float | None = None,
    corner_window_m: float | None = None,
    max_lines: int = MAX_LINES_PER_PIECE,
) -> ViaStructure:
    """The via points of one stroke (an (N, >=2) path, sampled densely: its lines are
    judged at its samples) of a letter `height_m` high: its corners found within
    `corner_window_m` (None: `CORNER_WINDOW` of the height), its lines within
    `tolerance_m` of it (None: `TOLERANCE` of the height), at most `max_lines` between
    two corners."""
    tol = max(TOLERANCE * height_m if tolerance_m is None else tolerance_m, MIN_TOLERANCE_M)
    window = CORNER_WINDOW * height_m if corner_window_m is None else corner_window_m
    corners = _corner_fractions(path, window)
    bounds = [0.0, *corners, 1.0]
    fractions, corner = [0.0], [False]
    for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        k = _lines_for(path, a, b, tol, max_lines)
        fractions.extend(np.linspace(a, b, k + 1)[1:].tolist())
        corner.extend([False] * (k - 1) + [i < len(bounds) - 2])
    return ViaStructure(tuple(fractions), tuple(corner))


def via_points(path: np.ndarray, height_m: float | None = None) -> np.ndarray:
    """(K + 1, C) via points of one stroke: its start, corners, the points between that
    keep its lines within tolerance, and its end. `height_m` defaults to the stroke's own
    extent (give the letter's height when the stroke is one of several)."""
    h = scale_of([path]) if height_m is None else height_m
    return at_fractions(path, np.asarray(via_structure(path, h).fractions))


def consistent_via_points(
    paths: list[np.ndarray], height_m: list[float]
) -> tuple[list[np.ndarray], list[bool]]:
    """Via points of one stroke in R recordings, with one structure for all (see the
    module's docstring): a list of R (K + 1, C) arrays with the same K, and for each
    recording whether it has the common structure's corners."""
    structures = [via_structure(p, h) for p, h in zip(paths, height_m, strict=True)]
    common = Counter(s.signature for s in structures).most_common(1)[0][0]
    members = [s for s in structures if s.signature == common]
    template = np.mean([s.fractions for s in members], axis=0)
    is_corner = members[0].corner
    anchors = [0, *[i for i, c in enumerate(is_corner) if c], len(template) - 1]
    out = []
    for p, st in zip(paths, structures, strict=True):
        snapped = template.copy()
        own = [f for f, c in zip(st.fractions, st.corner, strict=True) if c]
        for i in anchors[1:-1]:
            if own:
                nearest = min(own, key=lambda x: abs(x - template[i]))
                if abs(nearest - template[i]) < _SNAP:
                    snapped[i] = nearest
        # the via points between two corners keep their share of the arc between them
        fr = snapped.copy()
        for i0, i1 in zip(anchors[:-1], anchors[1:], strict=True):
            t0, t1, n0, n1 = template[i0], template[i1], snapped[i0], snapped[i1]
            for j in range(i0 + 1, i1):
                fr[j] = n0 + (template[j] - t0) / max(t1 - t0, 1e-12) * (n1 - n0)
        out.append(at_fractions(p, np.maximum.accumulate(fr)))
    # only another set of corners is another structure: one line more or less along a
    # curve is the tolerance's rounding, and the common fractions fit it as well
    return out, [len(s.signature) == len(common) for s in structures]
