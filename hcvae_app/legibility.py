"""Reading the glyphs back from the marks on the plate, without being told which they are.

For each character's cell (where the run placed it: the bounding box of its commanded
lines), every candidate glyph's reference strokes (`hcvae.letters`) are scaled to the
cell's height and centred on it, and compared with the marked pixels in the cell by a
symmetric chamfer distance: the mean distance from the marks to the glyph's strokes plus
the mean distance from the strokes to the marks. The glyph read is the nearest; a glyph
is legible when it is the one written, by a margin over the runner-up.

The marks are read by their centre-line, not as drawn. A touch moves back and forth across
its line by design (the paper's "reciprocal motion of line width"), and at small sizes that
swing is a large part of the letter: pen-short's verticals swing about 2 mm either side at
25 mm letters. Compared as drawn, much of every glyph's distance was that swing, and
similar glyphs ('H' and 'M', 'B' and '8') came near the margin of each other where a
person reads the letter at once. Each mark is therefore moved onto a quadratic fitted
through the marks around it (`centreline`) before the comparison; it moves at most a
tenth of the letter's height, so strokes stay where they were drawn. docs/DESIGN.md,
"The marks are read by their centre-line", has the margins measured before and after.

The chamfer distance grows with a missing stroke (the strokes far from any mark), an
extra one (marks far from the strokes) and a wrong shape of the same size ('O' against
'0'), which a share of marks within a band around the strokes does not see. It ranks
glyphs, though: a glyph missing a stroke that makes it no other glyph (an 'A' without its
bar) is still read as itself. Whether every line was drawn is the run's mark completeness
(`hcvae_app.metrics`), not its legibility.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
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
SHIFTS = np.array([(dx, dy) for dx in SHIFTS_M for dy in SHIFTS_M])  # (9, 2), x and y
# the cells the marks are gathered into for the lower bounds of `_nearest_two` [m]
BOUND_CELL_M = 0.001
# the marks around each mark that its centre-line is fitted through: this fraction of the
# cell's height (chosen on one text's marks: a smaller radius leaves a touch's swing in, a
# larger one cuts the bowls of 'B' and 'D')
CENTRELINE_RADIUS = 0.1
MIN_NEIGHBOURS = 6  # fewer than this within the radius: too few for the quadratic's fit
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

    @property
    def ratio(self) -> float:
        """The nearest glyph's distance over the runner-up's (<= 1: nearest first); two
        glyphs both at distance 0 are a tie, 1."""
        return self.distance_m / self.runner_up_m if self.runner_up_m > 0 else 1.0

    def legible_as(self, char: str) -> bool:
        return self.char == char and self.ratio <= LEGIBLE_RATIO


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


def centreline(points: np.ndarray, radius_m: float) -> np.ndarray:
    """(P, 2) `points` each moved onto the curve through its neighbours within `radius_m`.

    Moving least squares (Lee, "Curve reconstruction from unorganized points", 2000): the
    neighbours' principal direction gives a local frame, a quadratic across it is fitted
    through them, and the point goes to the quadratic at its own place along the
    direction. On a stroke drawn with a swing across it the points land on the stroke's
    middle; the quadratic keeps a curve's bend, which a straight line (plain local PCA)
    would cut by the sagitta. A point with fewer than `MIN_NEIGHBOURS` neighbours, or whose fit would
    move it further than `radius_m`, stays where it is.
    Written here because no library at hand has it: scipy has none, and a skeleton
    (scikit-image) thins a filled shape, while a swinging pen's mark is a thin zig-zag
    whose skeleton is the zig-zag itself. The neighbours come from scipy's k-d tree, the
    fit per point is one compiled loop (`_onto_local_quadratics`): written with numpy the
    padded (point, neighbour) arrays cost most of a run's legibility reading.
    """
    points = np.asarray(points, dtype=float)
    if len(points) < MIN_NEIGHBOURS:
        return points.copy()
    tree = cKDTree(points)
    pairs = tree.sparse_distance_matrix(tree, radius_m, output_type="ndarray")
    start, neighbours = _neighbours_of_each(
        *(np.ascontiguousarray(pairs[k]) for k in ("i", "j", "v")), len(points), radius_m
    )
    return _onto_local_quadratics(points, start, neighbours, radius_m)


@numba.njit(cache=True)
def _neighbours_of_each(i, j, distance, n, radius_m):
    """The pairs (i, j) nearer than the radius (the point itself included) grouped by i,
    in their order within each group: point p's are ``neighbours[start[p]:start[p + 1]]``
    (a counting sort: one pass to count, one to place, linear in the million pairs where
    a stable argsort is not)."""
    start = np.zeros(n + 1, dtype=np.int64)
    for k in range(len(i)):
        if distance[k] < radius_m:
            start[i[k] + 1] += 1
    for p in range(n):
        start[p + 1] += start[p]
    fill = start[:-1].copy()
    neighbours = np.empty(start[n], dtype=np.int64)
    for k in range(len(i)):
        if distance[k] < radius_m:
            neighbours[fill[i[k]]] = j[k]
            fill[i[k]] += 1
    return start, neighbours


@numba.njit(cache=True)
def _onto_local_quadratics(points, start, neighbours, radius_m):
    """`centreline`'s fit for every point: its neighbours are
    ``neighbours[start[i]:start[i + 1]]``; coordinates about the point in units of the
    radius, the frame of their principal direction, the quadratic across it by least
    squares, the point moved onto it (kept where it has too few neighbours or would move
    further than the radius)."""
    out = points.copy()
    for i in range(points.shape[0]):
        a, b = start[i], start[i + 1]
        count = b - a
        if count < MIN_NEIGHBOURS:
            continue
        qx = (points[neighbours[a:b], 0] - points[i, 0]) / radius_m
        qy = (points[neighbours[a:b], 1] - points[i, 1]) / radius_m
        cx, cy = qx.mean(), qy.mean()
        dx, dy = qx - cx, qy - cy
        sxx, sxy, syy = np.sum(dx * dx), np.sum(dx * dy), np.sum(dy * dy)
        # the principal direction of the 2 x 2 scatter (its larger eigenvalue's vector)
        half = 0.5 * (sxx - syy)
        big = 0.5 * (sxx + syy) + np.sqrt(half * half + sxy * sxy)
        if sxy != 0.0:
            ux, uy = big - syy, sxy
        elif sxx >= syy:
            ux, uy = 1.0, 0.0
        else:
            ux, uy = 0.0, 1.0
        norm = np.sqrt(ux * ux + uy * uy)
        ux, uy = ux / norm, uy / norm
        t = dx * ux + dy * uy  # along
        y = -dx * uy + dy * ux  # across
        normal = np.zeros((3, 3))
        rhs = np.zeros(3)
        for k in range(count):
            basis = (1.0, t[k], t[k] * t[k])
            for r in range(3):
                rhs[r] += basis[r] * y[k]
                for c in range(3):
                    normal[r, c] += basis[r] * basis[c]
        for r in range(3):
            normal[r, r] += 1e-9
        coef = np.linalg.solve(normal, rhs)
        t0 = -(cx * ux + cy * uy)  # the point itself is at q = 0
        y0 = coef[0] + coef[1] * t0 + coef[2] * t0 * t0
        sx = radius_m * (cx + t0 * ux - y0 * uy)
        sy = radius_m * (cy + t0 * uy + y0 * ux)
        if sx * sx + sy * sy <= radius_m * radius_m:  # strokes are not moved
            out[i, 0] = points[i, 0] + sx
            out[i, 1] = points[i, 1] + sy
    return out


def read_glyph(
    image: np.ndarray,
    spec: MarkImage,
    box_m: tuple[float, float, float, float],
    candidates: tuple[str, ...] = GLYPHS,
    centreline_radius: float = CENTRELINE_RADIUS,
) -> Reading | None:
    """Reads the marks of `image` (laid out by `spec`) in the cell `box_m` (x_min, x_max,
    y_min, y_max of the commanded lines, plate frame) as one of `candidates`. None where
    the cell holds no mark.

    `centreline_radius`: the centre-line's radius as a fraction of the cell's height; 0
    reads the marks as drawn (how they were read before the centre-line: for comparing
    the two, `bench/bench_legibility.py`)."""
    if centreline_radius < 0:
        raise ValueError(f"centreline_radius must be >= 0, got {centreline_radius}")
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
    if not inside.any():
        return None
    marks = p[inside]
    if centreline_radius > 0:
        marks = centreline(marks, centreline_radius * (y1 - y0))
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    refs = {c: _reference(c, y1 - y0) + centre for c in candidates}
    scores = _nearest_two(marks, refs)
    ranked = sorted(scores, key=lambda c: (scores[c], candidates.index(c)))
    second = ranked[1] if len(ranked) > 1 else ranked[0]
    return Reading(ranked[0], scores[ranked[0]], second, scores[second])


def _nearest_two(marks: np.ndarray, refs: dict[str, np.ndarray]) -> dict[str, float]:
    """The chamfer distance of the marks (P, 2) to each glyph's reference points, the
    lowest over the shifts `SHIFTS`: exact for the nearest two glyphs; the others'
    are higher than the second's (or left out).

    Branch and bound, because scoring every glyph at every shift takes 36 x 9 pairs of
    nearest-neighbour queries, the marks' half thousands of points each: the exact
    distances are taken in the order of their lower bounds (`_lower_bounds`) until the
    next bound exceeds the runner-up's exact distance. They are those of scoring every
    pair, to the last bit."""
    marks_tree, scores = cKDTree(marks), {}
    ref_trees = {c: cKDTree(ref) for c, ref in refs.items()}
    for bound, c, i in sorted(_lower_bounds(marks, ref_trees), key=lambda b: b[0]):
        known = sorted(scores.values())
        if len(known) >= 2 and bound > known[1]:
            break
        scores[c] = min(scores.get(c, np.inf), _chamfer(marks_tree, ref_trees[c], i))
    return scores


def _chamfer(marks_tree: cKDTree, ref_tree: cKDTree, shift: int) -> float:
    """The symmetric chamfer distance of the marks to a glyph's reference moved by
    `SHIFTS[shift]`."""
    to_marks = marks_tree.query(ref_tree.data + SHIFTS[shift])[0].mean()
    return float(to_marks + ref_tree.query(marks_tree.data - SHIFTS[shift])[0].mean())


def _lower_bounds(marks: np.ndarray, ref_trees: dict[str, cKDTree]) -> list[tuple]:
    """(bound, glyph, shift index) for each glyph (its reference points' tree) and shift:
    a lower bound on its `_chamfer`, from the marks gathered into cells of
    `BOUND_CELL_M`. A cell's centroid and its marks' furthest distance from it (its
    reach) stand for its marks: no mark is nearer to anything than its centroid less
    that reach. A few hundred centroids are queried instead of thousands of marks, every
    shift of a glyph in one query."""
    cell = np.floor(marks / BOUND_CELL_M).astype(np.int64)
    _, of_cell, count = np.unique(cell, axis=0, return_inverse=True, return_counts=True)
    of_cell = of_cell.ravel()
    centroid = np.c_[np.bincount(of_cell, marks[:, 0]), np.bincount(of_cell, marks[:, 1])]
    centroid /= count[:, None]
    reach = np.zeros(len(count))
    np.maximum.at(reach, of_cell, np.linalg.norm(marks - centroid[of_cell], axis=1))
    reach += 1e-12  # a picometre more, for the rounding of the centroids' own sums
    centroids, n, widest = cKDTree(centroid), len(SHIFTS), reach.max()
    bounds = []
    for c, ref_tree in ref_trees.items():
        moved = (ref_tree.data[None] + SHIFTS[:, None]).reshape(-1, 2)
        to_marks = np.maximum(centroids.query(moved)[0] - widest, 0.0).reshape(n, -1).mean(1)
        to_ref = ref_tree.query((centroid[None] - SHIFTS[:, None]).reshape(-1, 2))[0]
        to_ref = np.maximum(to_ref.reshape(n, -1) - reach, 0.0) @ count / len(marks)
        bounds += [(b, c, i) for i, b in enumerate(to_marks + to_ref)]
    return bounds


def glyph_boxes(stroke_points: np.ndarray, glyph_of_line: np.ndarray) -> dict[int, tuple]:
    """Each character's cell: the box of its commanded lines (plate frame)."""
    pts = np.asarray(stroke_points, dtype=float)
    out = {}
    for g in np.unique(glyph_of_line):
        xy = pts[glyph_of_line == g].reshape(-1, 2, 3)[..., :2].reshape(-1, 2)
        out[int(g)] = (xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max())
    return out


def read_glyphs(plan, glyph_of_line, mark_image, image: MarkImage) -> list[dict]:
    """The characters written, in order: the log's ``glyph`` index, the character, where
    it was placed (None for a single letter at its own size), and what its marks read as
    among the demonstrator's glyphs (`hcvae_app.legibility`)."""
    boxes = glyph_boxes(plan.stroke_points, glyph_of_line)
    placed = plan.placements or [None]
    out = []
    for model, p in zip(plan.letters, placed, strict=True):
        index = 0 if p is None else p.index
        reading = read_glyph(mark_image, image, boxes[index])
        out.append(
            {
                "index": index,
                "char": model.name,
                "centre_m": None if p is None else p.offset.tolist(),
                "scale": 1.0 if p is None else p.scale,
                "read_as": None if reading is None else reading.char,
                "chamfer_mm": None if reading is None else reading.distance_m * 1e3,
                "runner_up": None if reading is None else reading.runner_up,
                "runner_up_mm": None if reading is None else reading.runner_up_m * 1e3,
                "legible": reading is not None and reading.legible_as(model.name),
            }
        )
    return out
