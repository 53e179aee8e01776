"""PlateMarkMap: the drawn or ground result on the plate, the picture the paper photographs."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_systems.contact_force_reader import CONTACT_SIZE

MODES = ("ink", "wear")


class PlateMarkMap(LeafSystem):
    """Accumulates where and how hard the tool touched the plate, as an image.

    .. pydrake_system::

        name: PlateMarkMap
        input_ports:
        - contact

    ``contact`` is a ContactForceReader's output. Every `period`, for a contact patch of
    normal force f and area A (mean pressure p = f / A, radius sqrt(A / pi), at least half
    a pixel), the pixels under the patch are marked:

    - ``ink`` (the pen): coverage 1 where p exceeds `ink_pressure_pa`;
    - ``wear`` (the grinding tool): removed depth, by Archard's law,
      dh = k p ds, with ds the patch's sliding distance since the last update and
      k = `wear_coefficient_per_pa` (the wear coefficient over the hardness).

    The image (rows along +y of the plate, columns along +x) is discrete state in the
    Context; `image(context)` returns it in metres of depth (wear) or coverage (ink).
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
        self._p_WCenter = np.asarray(p_WCenter, dtype=float)
        self._ink_pressure = ink_pressure_pa
        self._k_wear = wear_coefficient_per_pa
        self.contact_input = self.DeclareVectorInputPort("contact", CONTACT_SIZE)
        self._image_index = self.DeclareDiscreteState(self.pixels * self.pixels)
        # the previous patch centroid (x, y) and whether it was in contact
        self._last_index = self.DeclareDiscreteState(3)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=0.0, update=self._update)
        coords = (np.arange(self.pixels) + 0.5) * self.pixel_m - self.size_m / 2
        self._coords = coords

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the image about the plate centre, in metres."""
        h = self.size_m / 2
        return (-h, h, -h, h)

    def image(self, context) -> np.ndarray:
        return context.get_discrete_state(self._image_index).get_value().reshape(self.pixels, self.pixels).copy()

    def _update(self, context, discrete_state):
        c = self.contact_input.Eval(context)
        last = discrete_state.get_mutable_vector(self._last_index)
        fn, area = c[2], c[6]
        if fn <= 0 or area <= 0:
            last.SetAtIndex(2, 0.0)
            return
        xy = c[3:5] - self._p_WCenter[:2]
        previous = last.get_value().copy()
        last.SetFromVector([xy[0], xy[1], 1.0])
        pressure = fn / area
        if self.mode == "ink":
            if pressure < self._ink_pressure:
                return
            amount = 1.0
        else:
            if previous[2] < 0.5:
                return
            amount = self._k_wear * pressure * float(np.linalg.norm(xy - previous[:2]))
        radius = max(np.sqrt(area / np.pi), 0.5 * self.pixel_m)
        lo = np.searchsorted(self._coords, xy - radius)
        hi = np.searchsorted(self._coords, xy + radius)
        if hi[0] <= lo[0] or hi[1] <= lo[1]:
            return
        cx, cy = self._coords[lo[0] : hi[0]], self._coords[lo[1] : hi[1]]
        inside = (cx[None, :] - xy[0]) ** 2 + (cy[:, None] - xy[1]) ** 2 <= radius**2
        image = discrete_state.get_mutable_vector(self._image_index).get_mutable_value()
        image = image.reshape(self.pixels, self.pixels)
        patch = image[lo[1] : hi[1], lo[0] : hi[0]]
        if self.mode == "ink":
            patch[inside] = np.maximum(patch[inside], amount)
        else:
            patch[inside] += amount
