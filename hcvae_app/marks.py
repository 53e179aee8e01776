"""The marks a run leaves on the plate, computed after the run from its logged contact
(`MarkModel`), and what is made of them: the plate's picture, mark completeness and mark
precision."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial import cKDTree

from drake_systems.signals import Contact, Mark, StrokePoint, index, size, span

_START, _END = span(StrokePoint, "x_s", "y_s"), span(StrokePoint, "x_e", "y_e")
MODES = ("ink", "wear")  # `hcvae.tool.ToolSpec.mark_mode`
_FZ, _CX, _CY, _AREA = (index(Contact, f) for f in ("fz", "cx", "cy", "area"))
_X, _Y, _RADIUS, _AMOUNT = (index(Mark, f) for f in ("x", "y", "radius", "amount"))


@dataclass(frozen=True)
class MarkModel:
    """The mark one contact sample leaves on the plate, in the plate frame centred at
    `p_WCenter`. A run computes its marks after the run from the logged contact
    (`marks_of`): they feed nothing back, and a Python system every 1 ms cost 38 us of a
    ~200 us step (docs/DESIGN.md).

    For a patch of normal force f and area A (mean pressure p = f / A, radius
    sqrt(A / pi)), the mark is
    - ``ink`` (the pen): 1 where p exceeds `ink_pressure_pa`, else 0;
    - ``wear`` (the grinding tool): removed depth by Archard's law, dh = k p ds, with ds
      the patch's sliding distance since the previous sample and k =
      `wear_coefficient_per_pa` (the wear coefficient over the hardness).
    """

    p_WCenter: np.ndarray
    mode: str = "ink"
    ink_pressure_pa: float = 5e4
    wear_coefficient_per_pa: float = 1e-9

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"unknown mode {self.mode!r}; available: {', '.join(MODES)}")
        object.__setattr__(self, "p_WCenter", np.asarray(self.p_WCenter, dtype=float))
        object.__setattr__(self, "_center", [float(v) for v in self.p_WCenter])

    def mark(self, contact, previous) -> list[float]:
        """The mark (`signals.Mark`) of one contact sample, given the previous mark."""
        # plain floats: numpy calls on 2-vectors cost more than this arithmetic
        fn, area = contact[_FZ], contact[_AREA]
        if fn <= 0 or area <= 0:
            return [0.0] * size(Mark)
        x, y = contact[_CX] - self._center[0], contact[_CY] - self._center[1]
        pressure = fn / area
        if self.mode == "ink":
            amount = 1.0 if pressure >= self.ink_pressure_pa else 0.0
        elif previous[_RADIUS] > 0:
            amount = (
                self.wear_coefficient_per_pa
                * pressure
                * math.hypot(x - previous[_X], y - previous[_Y])
            )
        else:
            amount = 0.0
        return [x, y, math.sqrt(area / math.pi), amount]

    def marks_of(self, contacts: np.ndarray) -> np.ndarray:
        """The marks (K, `signals.Mark`) of K contact samples (`signals.Contact`) in
        order, as the samples of a run's log."""
        out = np.zeros((len(contacts), size(Mark)))
        previous = [0.0] * size(Mark)
        for k, row in enumerate(contacts.tolist()):
            previous = self.mark(row, previous)
            out[k] = previous
        return out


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
    def centres_m(self) -> np.ndarray:
        """The pixels' centres along either side, in the plate frame [m]."""
        return (np.arange(self.pixels) + 0.5) * self.pixel_m - self.size_m / 2

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the image in the plate frame [m]."""
        h = self.size_m / 2
        return (-h, h, -h, h)

    def rasterize(self, marks: np.ndarray, mode: str) -> np.ndarray:
        """The image (rows along +y, columns along +x) of marks (K, `signals.Mark`):
        coverage for ``ink``, summed removed depth [m] for ``wear``. Each patch covers
        the pixels within its radius, at least the nearest pixel."""
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; available: {', '.join(MODES)}")
        image = np.zeros((self.pixels, self.pixels))
        columns = np.asarray(marks, dtype=float)[:, [_X, _Y, _RADIUS, _AMOUNT]]  # a copy
        _rasterize(image, self.centres_m, columns, 0.5 * self.pixel_m, mode == "ink")
        return image


@numba.njit(cache=True)
def _rasterize(image, coords, marks, min_radius_m, ink):
    """`MarkImage.rasterize`'s loop, compiled: a text leaves a hundred thousand marks,
    each a few pixels, too many for a Python iteration each. `marks` (K, 4): x, y,
    radius, amount; each with an amount covers the pixels whose centres are within its
    radius (at least `min_radius_m`), taking the larger amount (``ink``) or adding it
    (wear)."""
    for k in range(marks.shape[0]):
        x, y, radius, amount = marks[k, 0], marks[k, 1], marks[k, 2], marks[k, 3]
        if not amount > 0:
            continue
        r = max(radius, min_radius_m)
        i0, i1 = np.searchsorted(coords, x - r), np.searchsorted(coords, x + r)
        j0, j1 = np.searchsorted(coords, y - r), np.searchsorted(coords, y + r)
        for j in range(j0, j1):
            dy2 = (coords[j] - y) ** 2
            for i in range(i0, i1):
                if (coords[i] - x) ** 2 + dy2 <= r * r:
                    image[j, i] = max(image[j, i], amount) if ink else image[j, i] + amount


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
    coords = spec.centres_m
    p = np.c_[coords[cols], coords[rows]]
    nearest = np.min([distance_to_segment(p, s[_START], s[_END]) for s in stroke_points], axis=0)
    return float(np.mean(nearest <= band_m))


def distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The distance of (P, 2) points from the segment a-b."""
    d = b - a
    length = float(np.linalg.norm(d))
    if length < 1e-12:
        return np.linalg.norm(p - a, axis=1)
    u = d / length
    s = np.clip((p - a) @ u, 0.0, length)
    return np.linalg.norm(p - (a + s[:, None] * u), axis=1)


def make_marks(contacts_uv: np.ndarray, mode: str):
    """The marks of a run's contact samples in the surface's coordinates
    (`surfaces.surface_contacts`): (the marks (K, `signals.Mark`), the image that
    covers them, and its raster of ink or wear)."""
    marks = MarkModel(p_WCenter=np.zeros(3), mode=mode).marks_of(contacts_uv)
    image = MarkImage.covering(marks)
    return marks, image, image.rasterize(marks, mode)
