"""Drawings: vector paths written with a learned touch in place of a letter's stroke order.

The paper's hierarchy splits a drawing into a global motion (the stroke order) and a
local one (the touch). For a letter, VAE_point gives the first; for a drawing, the paths
are given. A drawing is named pen-down paths (polylines) in the work piece's surface
coordinates (u, v) [m], from one of:

- an SVG file (`read_svg`): every shape's outline, through svgelements (transforms
  applied; lines, Béziers and arcs flattened at `FLATTEN_FRACTION` of the drawing's
  size), each subpath one stroke, named by its element's id;
- polylines in (u, v), a seam or an edge on a part (`read_path_file`); a closed one
  (its last point on its first) can be filled with lines at a spacing (`hatch`).

`fit_drawing` then orders the strokes to shorten the pen-up travel (`order_strokes`:
vpype's greedy ``linesort``, each stroke taken from its nearer end), scales the drawing
to the height asked for keeping its aspect (or to the largest that fits), centres it, and
cuts each stroke into the lines the touch draws along, with the rule the curved glyphs
use (`hcvae.strokes.via_structure`). `Drawing.stroke_points` gives those lines as
VAE_point gives a letter's, (M, 6), each end pressed with the drawing's force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcvae.strokes import CORNER_WINDOW, TOLERANCE, arc_length, at_fractions, via_structure

FLATTEN_FRACTION = 1 / 500  # curves are sampled at this fraction of the drawing's size
MIN_STROKE_M = 5e-4  # a path shorter than this, once fitted, is a dot: left out, noted
DEFAULT_SIZE_M = 0.06  # a drawing's height when none is asked for and it fits
CLOSED_M = 1e-6  # a polyline whose last point is this near its first is closed
# Between two corners a drawing's path may need many more lines than a letter's stroke
# (a spiral, a long curve): the tolerance of the line rule holds up to this many
MAX_LINES_PER_PIECE = 200
# The line rule's tolerance is a letter's (`hcvae.strokes.TOLERANCE` of its size) but at
# most this: a drawing's details are not a letter's proportions, and at 60 mm the
# letters' 1.5 mm would cut a small circle to a triangle
TOLERANCE_M = 7.5e-4
CORNER_WINDOW_M = 1e-3  # and a corner is a turn within this, each side of it
SVG_PX_M = 0.0254 / 96  # CSS's px, the unit svgelements gives every length in
_SHAPES = ("Path", "Rect", "Circle", "Ellipse", "Line", "Polyline", "Polygon", "SimpleLine")


class DrawingError(ValueError):
    """A drawing that cannot be written: no paths, an unreadable file, or too big."""


@dataclass(frozen=True)
class RawPath:
    """One pen-down path as read, before fitting.

    Attributes:
        name: its element's id in the SVG, or the tag and the element's number
            ("circle3"); for a path file, "path1", "path2", ...
        part: which subpath of its element (0 for the first).
        points: (N, 2) along the path, in the source's units, y up.
        closed: the path ends where it starts.
    """

    name: str
    part: int
    points: np.ndarray
    closed: bool


@dataclass(frozen=True)
class DrawingStroke:
    """One stroke of a fitted drawing, in drawing order.

    Attributes:
        name, part: its path's (`RawPath`).
        path: (N, 2) the path on the surface (u, v) [m], in the direction drawn.
        via: (K + 1, 2) the via points the touch draws the K lines between.
    """

    name: str
    part: int
    path: np.ndarray
    via: np.ndarray

    @property
    def length_m(self) -> float:
        return float(arc_length(self.path)[-1])


@dataclass(frozen=True)
class Drawing:
    """A drawing fitted on a work piece (`fit_drawing`).

    Attributes:
        source: the file it came from.
        strokes: in drawing order.
        size_m: (width, height) of the fitted drawing.
        size_from: how its size was chosen: "asked" (the height given), "svg" (the
            SVG's own, in absolute units), "fit" (the largest that fits, at most
            `DEFAULT_SIZE_M` high) or "file" (a path file's own coordinates).
        pen_up_m: the pen-up travel between its strokes in this order, and in the
            source's order (``pen_up_source_m``).
        notes: what was left out or changed, for the run's notes.
    """

    source: str
    strokes: tuple[DrawingStroke, ...]
    size_m: tuple[float, float]
    size_from: str
    pen_up_m: float
    pen_up_source_m: float
    notes: tuple[str, ...] = ()

    @property
    def lines_per_stroke(self) -> tuple[int, ...]:
        return tuple(len(s.via) - 1 for s in self.strokes)

    @property
    def names(self) -> tuple[str, ...]:
        """The paths' names, each once, in the order their first stroke is drawn."""
        return tuple(dict.fromkeys(s.name for s in self.strokes))

    @property
    def path_of_stroke(self) -> tuple[int, ...]:
        """For each stroke, its path's index in `names` (the log's ``glyph`` column)."""
        index = {n: i for i, n in enumerate(self.names)}
        return tuple(index[s.name] for s in self.strokes)

    def stroke_points(self, force_n: float) -> np.ndarray:
        """(M, 6) the lines (x_s, y_s, fz_s, x_e, y_e, fz_e) [m, N], stroke after stroke,
        with the force `force_n` at their ends (the touch adds its own along a line:
        `hcvae.decode.line_end_force`)."""
        rows = [
            np.r_[a, force_n, b, force_n]
            for s in self.strokes
            for a, b in zip(s.via[:-1], s.via[1:], strict=True)
        ]
        return np.asarray(rows, dtype=float).reshape(-1, 6)

    def summary(self) -> dict:
        """What a run's summary.json records of the drawing: each stroke's path, and
        the lines it is drawn along as the log's ``stroke`` column numbers them
        (``log_strokes``, from the first to one past the last)."""
        first = np.r_[0, np.cumsum(self.lines_per_stroke)].astype(int)
        return {
            "source": self.source,
            "size_mm": [round(v * 1e3, 3) for v in self.size_m],
            "size_from": self.size_from,
            "paths": list(self.names),
            "strokes": [
                {
                    "stroke": k,
                    "path": s.name,
                    "part": s.part,
                    "lines": len(s.via) - 1,
                    "log_strokes": [int(first[k]), int(first[k + 1])],
                    "length_mm": round(s.length_m * 1e3, 2),
                }
                for k, s in enumerate(self.strokes)
            ],
            "pen_up_mm": round(self.pen_up_m * 1e3, 1),
            "pen_up_source_order_mm": round(self.pen_up_source_m * 1e3, 1),
            "notes": list(self.notes),
        }


def read_svg(path: str | Path) -> tuple[list[RawPath], dict]:
    """The pen-down paths of an SVG file, and what else was found.

    Every shape (path, rect, circle, ellipse, line, polyline, polygon) gives its
    outline, its transforms applied; each subpath is one path. Curves and arcs are
    sampled at `FLATTEN_FRACTION` of the drawing's larger extent. y is flipped to point
    up, so that the drawing reads as it is seen.

    Returns:
        (paths, info): info's ``scale_m`` is the metres per unit of the paths where
        the document's root gives its size in absolute units (mm, cm, in, pt, pc), its
        own size (else None); ``skipped`` counts the elements that are not shapes
        (text, images), which are not drawn.

    Raises:
        DrawingError: the file cannot be read as SVG, or it has no path to draw.
    """
    import svgelements as se

    path = Path(path)
    try:
        svg = se.SVG.parse(str(path), reify=True)
    except FileNotFoundError:
        raise DrawingError(f"{path}: no such file") from None
    except Exception as e:  # svgelements raises what its XML parser does
        raise DrawingError(f"{path}: not a readable SVG file ({e})") from None
    shapes, skipped, counts = [], {}, {}
    for e in svg.elements():
        kind = type(e).__name__
        if isinstance(e, se.Shape) and kind in _SHAPES:
            counts[kind] = counts.get(kind, 0) + 1
            shapes.append((e.id or f"{kind.lower()}{counts[kind]}", se.Path(e)))
        elif isinstance(e, se.Text | se.Image):
            skipped[kind.lower()] = skipped.get(kind.lower(), 0) + 1
    boxes = [s.bbox() for _, s in shapes]
    boxes = [b for b in boxes if b is not None]
    if not boxes:
        what = f" (only {', '.join(f'{n} {k}' for k, n in skipped.items())})" if skipped else ""
        raise DrawingError(f"{path}: the SVG has no path to draw{what}")
    b = np.asarray(boxes, dtype=float)
    extent = max(b[:, 2].max() - b[:, 0].min(), b[:, 3].max() - b[:, 1].min())
    step = max(extent * FLATTEN_FRACTION, 1e-9)
    out = []
    for name, shape in shapes:
        for part, sub in enumerate(shape.as_subpaths()):
            pts, closed = _flatten(se, sub, step)
            if len(pts) >= 2 and arc_length(pts)[-1] > 0:
                out.append(RawPath(name, part, pts * [1.0, -1.0], closed))
    if not out:
        raise DrawingError(f"{path}: the SVG's shapes have no length to draw")
    # svgelements gives every length in CSS px through the viewBox: the drawing's own
    # size where the root's width and height are in absolute units (its `values` keep
    # them as written)
    units = ("mm", "cm", "in", "pt", "pc")
    own = all(str(svg.values.get(k, "")).strip().endswith(units) for k in ("width", "height"))
    return out, {"scale_m": SVG_PX_M if own else None, "skipped": skipped}


def _flatten(se, subpath, step: float) -> tuple[np.ndarray, bool]:
    """(N, 2) points along one svgelements subpath, and whether it closes."""
    pts, closed = [], False
    for seg in subpath:
        if isinstance(seg, se.Move):
            if seg.end is not None:
                pts = [np.array([seg.end.x, seg.end.y], dtype=float)]
            continue
        if seg.start is None or seg.end is None:
            continue
        if isinstance(seg, se.Line | se.Close):
            ts = np.array([0.0, 1.0])
        else:
            # the length from a coarse polygon: svgelements' own integrates it with scipy
            coarse = np.asarray(seg.npoint(np.linspace(0.0, 1.0, 17)), dtype=float)
            length = float(np.linalg.norm(np.diff(coarse, axis=0), axis=1).sum())
            ts = np.linspace(0.0, 1.0, max(2, math.ceil(length / step) + 1))
        xy = np.asarray(seg.npoint(ts), dtype=float).reshape(-1, 2)
        pts.extend(xy[1:] if pts else xy)
        closed = closed or isinstance(seg, se.Close)
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(pts) >= 2:
        keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0]
        pts = pts[keep]
        closed = closed or np.linalg.norm(pts[-1] - pts[0]) <= CLOSED_M * max(
            1.0, float(np.ptp(pts, axis=0).max())
        )
    return pts, closed


def read_path_file(path: str | Path) -> list[np.ndarray]:
    """The polylines of a path file: rows of 2 numbers (u, v) on the work piece's
    surface, or 3 (x, y, z) near it in the work piece's own frame, in metres; commas or
    spaces between them, ``#`` comments; a blank line starts another polyline.

    Raises:
        DrawingError: an unreadable file, a row that is not 2 or 3 numbers, mixed
            column counts, or no polyline of two points.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise DrawingError(f"{path}: {e.strerror or e}") from None
    blocks, rows, width = [], [], None
    for k, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            if rows:
                blocks.append(np.asarray(rows))
                rows = []
            continue
        fields = line.replace(",", " ").split()
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if not rows and not blocks and width is None:  # a header row: u,v or x,y,z
                continue
            raise DrawingError(f"{path}: line {k}: {line!r} is not numbers") from None
        if len(values) not in (2, 3) or not all(map(math.isfinite, values)):
            raise DrawingError(
                f"{path}: line {k}: {len(values)} values; a point is u, v (2) or x, y, z (3) [m]"
            )
        if width is not None and len(values) != width:
            raise DrawingError(f"{path}: line {k}: {len(values)} values after rows of {width}")
        width = len(values)
        rows.append(values)
    if rows:
        blocks.append(np.asarray(rows))
    blocks = [b for b in blocks if len(b) >= 2]
    if not blocks:
        raise DrawingError(f"{path}: no polyline of two points or more")
    return blocks


def polylines_as_paths(polylines: list[np.ndarray]) -> list[RawPath]:
    """(u, v) polylines [m] as drawing paths, "path1", "path2", ..."""
    out = []
    for k, p in enumerate(polylines, start=1):
        p = np.asarray(p, dtype=float)[:, :2]
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 0]
        p = p[keep]
        if len(p) < 2:
            continue
        closed = len(p) > 2 and np.linalg.norm(p[-1] - p[0]) <= CLOSED_M
        out.append(RawPath(f"path{k}", 0, p, bool(closed)))
    if not out:
        raise DrawingError("the path has no two distinct points")
    return out


def hatch(rings: list[np.ndarray], spacing_m: float) -> list[np.ndarray]:
    """Lines `spacing_m` apart filling the region inside the closed outlines `rings`
    (each (N, 2); a ring inside another is a hole, SVG's even-odd rule), along the
    region's longer axis, alternating in direction. A scanline fill: each line's
    crossings with the outlines taken in pairs, so a concave region or one with a hole
    gives several lines where it is cut."""
    closed = [np.vstack([r, r[:1]]) for r in map(np.asarray, rings)]
    pts = np.vstack([np.asarray(r) for r in rings])
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)  # the principal axis
    along, across = vt[0], np.array([-vt[0][1], vt[0][0]])
    edges = [
        ((r[:-1] - c) @ along, (r[:-1] - c) @ across, (r[1:] - c) @ along, (r[1:] - c) @ across)
        for r in closed
    ]
    a0, b0, a1, b1 = (np.concatenate(e) for e in zip(*edges, strict=True))
    lo, hi = b0.min(), b0.max()
    count = max(1, int(np.floor((hi - lo) / spacing_m)))  # centred, none on the outline
    lines = []
    for k, y in enumerate(
        lo + (hi - lo - (count - 1) * spacing_m) / 2 + spacing_m * np.arange(count)
    ):
        crosses = (b0 - y) * (b1 - y) < 0
        t = (y - b0[crosses]) / (b1[crosses] - b0[crosses])
        xs = np.sort(a0[crosses] + t * (a1[crosses] - a0[crosses]))
        pairs = list(zip(xs[0::2], xs[1::2], strict=False))
        for x0, x1 in pairs if k % 2 == 0 else pairs[::-1]:
            ends = np.array([[x0, y], [x1, y]]) if k % 2 == 0 else np.array([[x1, y], [x0, y]])
            lines.append(c + ends[:, :1] * along + ends[:, 1:] * across)
    return lines


def order_strokes(paths: list[np.ndarray]) -> tuple[list[int], list[bool]]:
    """The drawing order that shortens the pen-up travel, as vpype's ``linesort``: from
    the first path, always the path whose nearer end is nearest to where the pen lifts,
    reversed where its end is the nearer. Returns the order and, for each path in it,
    whether it is reversed. (Greedy, O(N^2) in numpy: a drawing has hundreds of paths,
    not the millions a spatial index would pay for.)"""
    n = len(paths)
    if n == 0:
        return [], []
    starts = np.array([p[0] for p in paths])
    ends = np.array([p[-1] for p in paths])
    left = np.ones(n, dtype=bool)
    left[0] = False
    order, flipped, at = [0], [False], ends[0]
    for _ in range(n - 1):
        d_start = np.where(left, np.linalg.norm(starts - at, axis=1), np.inf)
        d_end = np.where(left, np.linalg.norm(ends - at, axis=1), np.inf)
        i, j = int(np.argmin(d_start)), int(np.argmin(d_end))
        k, flip = (j, True) if d_end[j] < d_start[i] else (i, False)
        left[k] = False
        order.append(k)
        flipped.append(flip)
        at = starts[k] if flip else ends[k]
    return order, flipped


def svg_drawing(
    path: str | Path,
    *,
    half_extent_m: np.ndarray,
    size_m: float | None = None,
    hatch_m: float | None = None,
) -> Drawing:
    """An SVG file's drawing (`read_svg`) fitted on a work piece (`fit_drawing`), at its
    own size where it has one; the elements not drawn (text, images) are in its notes.

    Raises:
        DrawingError: as `read_svg` and `fit_drawing`.
    """
    paths, info = read_svg(path)
    notes = tuple(
        f"{n} {kind} element(s) not drawn (only shapes are: convert text to paths)"
        for kind, n in info["skipped"].items()
    )
    return fit_drawing(
        paths,
        source=str(path),
        half_extent_m=half_extent_m,
        size_m=size_m,
        own_scale_m=info["scale_m"],
        hatch_m=hatch_m,
        notes=notes,
    )


def _scale(paths, source, half, size_m, own_scale_m, units_m) -> tuple[float, np.ndarray, str]:
    """`fit_drawing`'s scale [m per unit of the paths], the centre it scales about and
    how the size was chosen (`Drawing.size_from`)."""
    pts = np.vstack([p.points for p in paths])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    w, h = hi - lo
    if max(w, h) <= 0:
        raise DrawingError(f"{source}: the drawing has no extent")
    # the largest scale at which the drawing fits the area, keeping its aspect
    fit_scale = min(2 * half[0] / w if w > 0 else np.inf, 2 * half[1] / h if h > 0 else np.inf)
    if units_m is not None:
        return units_m, np.zeros(2), "file"
    if size_m is not None:
        if h <= 0:
            raise DrawingError(f"{source}: the drawing has no height to scale to (--size-mm)")
        if size_m / h > fit_scale * (1 + 1e-9):
            raise DrawingError(
                f"{source}: the drawing ({w / h:.2f}:1) does not fit the work piece at "
                f"{size_m * 1e3:g} mm high; it fits at up to "
                f"{math.floor(fit_scale * h * 1e4) / 10:g} mm (--size-mm)"
            )
        return size_m / h, (lo + hi) / 2, "asked"
    if own_scale_m is not None and own_scale_m <= fit_scale:
        return own_scale_m, (lo + hi) / 2, "svg"
    return min(fit_scale, DEFAULT_SIZE_M / h if h > 0 else np.inf), (lo + hi) / 2, "fit"


def _lines(xy: np.ndarray, size: float) -> np.ndarray:
    """(K + 1, 2) the via points of one stroke of a drawing `size` big: the glyphs' line
    rule at the drawing's scale (`TOLERANCE_M`, `CORNER_WINDOW_M`), on the path densified."""
    tolerance = min(TOLERANCE * size, TOLERANCE_M)
    dense = _densified(xy, tolerance / 4)
    fractions = via_structure(
        dense,
        size,
        tolerance_m=tolerance,
        corner_window_m=min(CORNER_WINDOW * size, CORNER_WINDOW_M),
        max_lines=MAX_LINES_PER_PIECE,
    ).fractions
    return at_fractions(dense, np.asarray(fractions))


def _densified(path: np.ndarray, step_m: float) -> np.ndarray:
    """`path` with points added along its segments, at most `step_m` apart: the line
    rule judges a path at its samples, and a polygon's few vertices would hide a cut
    corner."""
    s = arc_length(path)
    n = max(2, int(np.ceil(s[-1] / step_m)) + 1)
    grid = np.union1d(np.linspace(0.0, s[-1], n), s)
    return np.stack([np.interp(grid, s, path[:, c]) for c in range(2)], axis=1)


def pen_up_travel(paths: list[np.ndarray]) -> float:
    """The pen-up travel [in the paths' units] from each path's end to the next's start."""
    return float(
        sum(np.linalg.norm(b[0] - a[-1]) for a, b in zip(paths[:-1], paths[1:], strict=True))
    )


def fit_drawing(
    paths: list[RawPath],
    *,
    source: str,
    half_extent_m: np.ndarray,
    size_m: float | None = None,
    own_scale_m: float | None = None,
    units_m: float | None = None,
    hatch_m: float | None = None,
    notes: tuple[str, ...] = (),
) -> Drawing:
    """Orders, scales, centres and cuts `paths` into a `Drawing` on a work piece whose
    drawing area reaches `half_extent_m` (|u|, |v|) from its centre.

    Args:
        size_m: the drawing's height; None: at `own_scale_m` [m per unit of the
            paths] (an SVG's own size) where that fits, else the largest that fits, at
            most `DEFAULT_SIZE_M` high.
        units_m: the paths are already in metres on the surface, at this scale (a
            path file: 1.0); they are then neither scaled nor centred, and `size_m` must
            be None.
        hatch_m: closed paths are filled with lines this far apart (`hatch`), besides
            their outline; None: the outline alone.

    Raises:
        DrawingError: a drawing that does not fit at `size_m` (the message gives the
            height that fits), or one with nothing left to draw.
    """
    notes = list(notes)
    half = np.asarray(half_extent_m, dtype=float)
    scale, centre, size_from = _scale(paths, source, half, size_m, own_scale_m, units_m)
    placed = [(p, (p.points - centre) * scale) for p in paths]
    if hatch_m is not None:  # each path's closed outlines filled together (even-odd)
        for name in dict.fromkeys(p.name for p, _ in placed):
            rings = [xy for p, xy in placed if p.name == name and p.closed]
            last = max(p.part for p, _ in placed if p.name == name)
            if rings:
                placed += [
                    (RawPath(name, last + 1 + k, line, False), line)
                    for k, line in enumerate(hatch(rings, hatch_m))
                ]
    short = [p for p, xy in placed if arc_length(xy)[-1] < MIN_STROKE_M]
    if short:
        notes.append(
            f"{len(short)} path(s) shorter than {MIN_STROKE_M * 1e3:g} mm left out (dots): "
            + ", ".join(sorted({p.name for p in short})[:5])
        )
    placed = [(p, xy) for p, xy in placed if arc_length(xy)[-1] >= MIN_STROKE_M]
    if not placed:
        raise DrawingError(f"{source}: nothing left to draw at this size")
    all_xy = np.vstack([xy for _, xy in placed])
    reach = np.abs(all_xy).max(axis=0)
    if units_m is not None and np.any(reach > half + 1e-9):
        raise DrawingError(
            f"{source}: the path reaches u, v = {reach[0] * 1e3:.0f}, {reach[1] * 1e3:.0f} mm "
            f"from the work piece's centre, past its drawing area of +-{half[0] * 1e3:.0f}, "
            f"+-{half[1] * 1e3:.0f} mm"
        )
    size = float(max(np.ptp(all_xy[:, 0]), np.ptp(all_xy[:, 1]), 1e-3))
    source_order = [xy for _, xy in placed]
    order, flipped = order_strokes(source_order)
    strokes = []
    for k, flip in zip(order, flipped, strict=True):
        p, xy = placed[k]
        xy = xy[::-1] if flip else xy
        strokes.append(DrawingStroke(p.name, p.part, xy, _lines(xy, size)))
    return Drawing(
        source=source,
        strokes=tuple(strokes),
        size_m=(float(np.ptp(all_xy[:, 0])), float(np.ptp(all_xy[:, 1]))),
        size_from=size_from,
        pen_up_m=pen_up_travel([s.path for s in strokes]),
        pen_up_source_m=pen_up_travel(source_order),
        notes=tuple(notes),
    )
