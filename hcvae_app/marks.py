"""The plate's picture, mark completeness and mark precision, from the marks a run logged
(`drake_systems.plate_mark_map.MarkModel`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from drake_systems.signals import Mark, index

_X, _Y, _RADIUS, _AMOUNT = (index(Mark, f) for f in ("x", "y", "radius", "amount"))


@dataclass(frozen=True)
class MarkImage:
    """A square image of the plate about its centre.

    Args:
        size_m: the side of the image [m].
        pixels: pixels along each side.
    """

    size_m: float = 0.06
    pixels: int = 200

    @classmethod
    def covering(
        cls, marks: np.ndarray, *, min_size_m: float = 0.06, pixel_m: float = 3e-4, step_m=0.01
    ) -> MarkImage:
        """The image of at least `min_size_m` that holds every mark (grown in `step_m`
        steps), so that marks far off the letter show in the picture instead of falling
        off its edge."""
        on = marks[marks[:, _AMOUNT] > 0]
        reach = float(np.max(np.abs(on[:, [_X, _Y]]) + on[:, [_RADIUS]])) if len(on) else 0.0
        size = max(min_size_m, step_m * math.ceil(2 * reach / step_m))
        return cls(size_m=size, pixels=int(round(size / pixel_m)))

    @property
    def pixel_m(self) -> float:
        return self.size_m / self.pixels

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the image in the plate frame [m]."""
        h = self.size_m / 2
        return (-h, h, -h, h)

    def rasterize(self, marks: np.ndarray, mode: str) -> np.ndarray:
        """The image (rows along +y, columns along +x) of marks (K, `signals.Mark`):
        coverage for ``ink``, summed removed depth [m] for ``wear``. Each patch covers
        the pixels within its radius, at least the nearest pixel."""
        image = np.zeros((self.pixels, self.pixels))
        coords = (np.arange(self.pixels) + 0.5) * self.pixel_m - self.size_m / 2
        for mark in marks[marks[:, _AMOUNT] > 0]:
            x, y, amount = mark[_X], mark[_Y], mark[_AMOUNT]
            r = max(mark[_RADIUS], 0.5 * self.pixel_m)
            i0, i1 = np.searchsorted(coords, [x - r, x + r])
            j0, j1 = np.searchsorted(coords, [y - r, y + r])
            if i1 <= i0 or j1 <= j0:
                continue
            inside = (coords[None, i0:i1] - x) ** 2 + (coords[j0:j1, None] - y) ** 2 <= r * r
            patch = image[j0:j1, i0:i1]
            if mode == "ink":
                patch[inside] = np.maximum(patch[inside], amount)
            else:
                patch[inside] += amount
        return image


def completeness(marks: np.ndarray, path_xy: np.ndarray, tolerance_m: float = 1e-3) -> float:
    """The fraction of a commanded path's length that the marks cover: the paper's
    "complete" mark of Fig. 17, measured on the plate rather than in time.

    Args:
        marks: (K, `signals.Mark`) logged marks; those with amount > 0 count.
        path_xy: (P, 2) commanded tip positions in the plate frame, in order, one
            stroke's (or, where rows of NaN separate them, several strokes').
        tolerance_m: a path point is covered when a mark's centre lies this close.
    Returns 1.0 for a path of no length.
    """
    path = np.asarray(path_xy, dtype=float)
    ds = np.linalg.norm(np.diff(path, axis=0), axis=1)
    keep = ds > 0  # also drops the NaN steps across a stroke break
    ds, mid = ds[keep], 0.5 * (path[1:] + path[:-1])[keep]
    if not len(ds):
        return 1.0
    centres = marks[marks[:, _AMOUNT] > 0][:, [_X, _Y]]
    if not len(centres):
        return 0.0
    dist, _ = cKDTree(centres).query(mid)
    return min(1.0, float(ds[dist <= tolerance_m].sum() / ds.sum()))


# The band around the commanded letter's strokes within which a mark counts as the
# letter's [m]: the touches' own motion about the line (up to ~4 mm for the shipped
# ones, docs/DESIGN.md) plus the tool's mark radius and the tracking error.
MARK_BAND_M = 0.005


def precision(
    image: np.ndarray, spec: MarkImage, stroke_points: np.ndarray, band_m: float = MARK_BAND_M
) -> float | None:
    """The share of the marked area (pixels of `image` > 0, laid out by `spec`) within
    `band_m` of the letter's strokes, the (M, 6) stroke points' start-end segments in the
    plate frame. None where nothing is marked.

    Completeness asks whether the letter was drawn; precision asks whether what was drawn
    is the letter. A touch that draws circles around every stroke covers the letter (100 %
    complete) and much else (low precision).
    """
    rows, cols = np.nonzero(image > 0)
    if not rows.size:
        return None
    coords = (np.arange(spec.pixels) + 0.5) * spec.pixel_m - spec.size_m / 2
    p = np.c_[coords[cols], coords[rows]]
    nearest = np.full(len(p), np.inf)
    for s in stroke_points:
        a, b = s[:2], s[3:5]
        d = b - a
        length2 = float(d @ d)
        u = np.clip(((p - a) @ d) / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(p))
        nearest = np.minimum(nearest, np.linalg.norm(p - (a + u[:, None] * d), axis=1))
    return float(np.mean(nearest <= band_m))
