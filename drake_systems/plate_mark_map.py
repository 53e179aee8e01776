"""PlateMarkMap: the drawn or ground result on the plate, the picture the paper photographs."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem
from scipy.spatial import cKDTree

from drake_systems.contact_force_reader import CONTACT_SIZE

MODES = ("ink", "wear")
MARK_SIZE = 4  # x, y on the plate [m], patch radius [m], amount (ink 1/0, or depth [m])


class PlateMarkMap(LeafSystem):
    """Computes, every `period`, the mark the tool leaves on the plate.

    .. pydrake_system::

        name: PlateMarkMap
        input_ports:
        - contact
        output_ports:
        - mark

    ``contact`` is a ContactForceReader's output. For a patch of normal force f and area
    A (mean pressure p = f / A, radius sqrt(A / pi)), the mark is

    - ``ink`` (the pen): 1 where p exceeds `ink_pressure_pa`, else 0;
    - ``wear`` (the grinding tool): removed depth by Archard's law, dh = k p ds, with ds
      the patch's sliding distance since the previous update and k =
      `wear_coefficient_per_pa` (the wear coefficient over the hardness).

    ``mark`` (4) is (x, y) of the patch centre in the plate frame, its radius and that
    amount. It is the discrete state: the previous step's mark gives the sliding distance.
    Logged every step (see `AddToBuilder` and `marks`), the marks accumulate into the
    image that `rasterize` draws. (A whole image in discrete state cost a quarter of the
    1 ms step budget in copies.)
    """

    def __init__(
        self,
        *,
        p_WCenter: np.ndarray,
        size_m: float = 0.06,
        pixels: int = 200,
        mode: str = "ink",
        ink_pressure_pa: float = 5e4,
        wear_coefficient_per_pa: float = 1e-9,
        period: float = 1e-3,
    ):
        super().__init__()
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; available: {', '.join(MODES)}")
        self.mode = mode
        self.size_m = float(size_m)
        self.pixels = int(pixels)
        self.pixel_m = self.size_m / self.pixels
        self._p_WCenter = [float(v) for v in p_WCenter]
        self._ink_pressure = ink_pressure_pa
        self._k_wear = wear_coefficient_per_pa
        self.contact_input = self.DeclareVectorInputPort("contact", CONTACT_SIZE)
        # the mark of the latest update; a radius > 0 means the tool touched
        self._mark_index = self.DeclareDiscreteState(MARK_SIZE)
        self.mark_output = self.DeclareStateOutputPort("mark", self._mark_index)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._update
        )
        self.sink = None

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the image about the plate centre, in metres."""
        h = self.size_m / 2
        return (-h, h, -h, h)

    def mark(self, contact, previous) -> list[float]:
        """The mark (x, y, radius, amount) of one contact sample, given the previous mark."""
        # plain floats: this runs every 1 ms, and numpy calls on 2-vectors cost more than
        # the arithmetic
        _, _, fn, cx, cy, _, area, _, _ = contact
        if fn <= 0 or area <= 0:
            return [0.0] * MARK_SIZE
        x, y = cx - self._p_WCenter[0], cy - self._p_WCenter[1]
        pressure = fn / area
        if self.mode == "ink":
            amount = 1.0 if pressure >= self._ink_pressure else 0.0
        elif previous[2] > 0:
            amount = self._k_wear * pressure * math.hypot(x - previous[0], y - previous[1])
        else:
            amount = 0.0
        return [x, y, math.sqrt(area / math.pi), amount]

    def _update(self, context, discrete_state):
        previous = context.get_discrete_state(self._mark_index).get_value().tolist()
        mark = self.mark(self.contact_input.Eval(context).tolist(), previous)
        discrete_state.set_value(self._mark_index, mark)

    def rasterize(self, marks: np.ndarray) -> np.ndarray:
        """The image (rows along +y, columns along +x) of a sequence of marks (K, 4):
        coverage for ink, summed removed depth [m] for wear. Each patch covers the pixels
        within its radius, at least the nearest pixel."""
        image = np.zeros((self.pixels, self.pixels))
        coords = (np.arange(self.pixels) + 0.5) * self.pixel_m - self.size_m / 2
        for x, y, r, amount in marks[marks[:, 3] > 0]:
            r = max(r, 0.5 * self.pixel_m)
            i0, i1 = np.searchsorted(coords, [x - r, x + r])
            j0, j1 = np.searchsorted(coords, [y - r, y + r])
            if i1 <= i0 or j1 <= j0:
                continue
            inside = (coords[None, i0:i1] - x) ** 2 + (coords[j0:j1, None] - y) ** 2 <= r * r
            patch = image[j0:j1, i0:i1]
            if self.mode == "ink":
                patch[inside] = np.maximum(patch[inside], amount)
            else:
                patch[inside] += amount
        return image

    def completeness(
        self, marks: np.ndarray, path_xy_W: np.ndarray, tolerance_m: float = 1e-3
    ) -> float:
        """The fraction of a commanded path's length that the marks cover: the paper's
        "complete" mark of Fig. 17, measured on the plate rather than in time.

        Args:
            marks: (K, 4) logged marks; those with amount > 0 count.
            path_xy_W: (P, 2) commanded tip positions in the world, in order, one
                stroke's (or, where rows of NaN separate them, several strokes').
            tolerance_m: a path point is covered when a mark's centre lies this close.
        Returns 1.0 for a path of no length.
        """
        path = np.asarray(path_xy_W, dtype=float) - self._p_WCenter[:2]
        ds = np.linalg.norm(np.diff(path, axis=0), axis=1)
        keep = ds > 0  # also drops the NaN steps across a stroke break
        ds, mid = ds[keep], 0.5 * (path[1:] + path[:-1])[keep]
        if not len(ds):
            return 1.0
        centres = marks[marks[:, 3] > 0, :2]
        if not len(centres):
            return 0.0
        dist, _ = cKDTree(centres).query(mid)
        return min(1.0, float(ds[dist <= tolerance_m].sum() / ds.sum()))

    def marks(self, root_context) -> np.ndarray:
        """The marks (K, 4) logged in `root_context` (see AddToBuilder)."""
        if self.sink is None:
            raise RuntimeError("PlateMarkMap.AddToBuilder adds the log that the marks are kept in")
        return self.sink.FindLog(root_context).data().T

    @staticmethod
    def AddToBuilder(*, builder, contact_port, period: float = 1e-3, **kwargs) -> PlateMarkMap:
        """Adds the mark map fed by `contact_port`, and a VectorLogSink of its marks."""
        from pydrake.systems.primitives import LogVectorOutput

        mark_map = builder.AddNamedSystem("plate_mark_map", PlateMarkMap(period=period, **kwargs))
        builder.Connect(contact_port, mark_map.contact_input)
        mark_map.sink = LogVectorOutput(mark_map.mark_output, builder, period)
        mark_map.sink.set_name("log_marks")
        return mark_map
