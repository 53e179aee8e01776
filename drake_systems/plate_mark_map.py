"""The mark the tool leaves on the plate, the result the paper photographs: its model
(`MarkModel`) and the LeafSystem that computes it online (`PlateMarkMap`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from drake_systems.signals import Contact, Mark, index, size

MODES = ("ink", "wear")
_FZ, _CX, _CY, _AREA = (index(Contact, f) for f in ("fz", "cx", "cy", "area"))
_X, _Y, _RADIUS = (index(Mark, f) for f in ("x", "y", "radius"))


@dataclass(frozen=True)
class MarkModel:
    """The mark one contact sample leaves on the plate, in the plate frame centred at
    `p_WCenter`: the model both `PlateMarkMap` (online, every step) and the station's run
    (after the run, from the logged contact: `marks_of`) use.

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


class PlateMarkMap(LeafSystem):
    """Computes, every `period`, the mark the tool leaves on the plate (`MarkModel`),
    online: for a picture or a study that needs the mark during the run. The station
    computes its marks after the run from the logged contact instead, with the same
    model, which saves the per-step cost of a Python system (docs/DESIGN.md).

    .. pydrake_system::

        name: PlateMarkMap
        input_ports:
        - contact
        output_ports:
        - mark

    ``contact`` (`signals.Contact`) is a ContactForceReader's output. ``mark``
    (`signals.Mark`) is the discrete state: the previous step's mark gives the sliding
    distance. `AddToBuilder` logs it every step.
    """

    def __init__(
        self,
        *,
        p_WCenter: np.ndarray,
        mode: str = "ink",
        ink_pressure_pa: float = 5e4,
        wear_coefficient_per_pa: float = 1e-9,
        period: float = 1e-3,
    ):
        super().__init__()
        self.model = MarkModel(
            p_WCenter=p_WCenter,
            mode=mode,
            ink_pressure_pa=ink_pressure_pa,
            wear_coefficient_per_pa=wear_coefficient_per_pa,
        )
        self.mode = mode
        self.p_WCenter = self.model.p_WCenter
        self.contact_input = self.DeclareVectorInputPort("contact", size(Contact))
        # the mark of the latest update; a radius > 0 means the tool touched
        self._mark_index = self.DeclareDiscreteState(size(Mark))
        self.mark_output = self.DeclareStateOutputPort("mark", self._mark_index)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._update
        )
        self.sink: VectorLogSink | None = None

    def mark(self, contact, previous) -> list[float]:
        """The mark (`signals.Mark`) of one contact sample, given the previous mark."""
        return self.model.mark(contact, previous)

    def _update(self, context, discrete_state):
        previous = context.get_discrete_state(self._mark_index).get_value().tolist()
        mark = self.mark(self.contact_input.Eval(context).tolist(), previous)
        discrete_state.set_value(self._mark_index, mark)

    def marks(self, root_context) -> np.ndarray:
        """The marks (K, `signals.Mark`) logged in `root_context` (see AddToBuilder)."""
        if self.sink is None:
            raise RuntimeError("PlateMarkMap.AddToBuilder adds the log that the marks are kept in")
        return self.sink.FindLog(root_context).data().T

    @staticmethod
    def AddToBuilder(
        *, builder: DiagramBuilder, contact_port: OutputPort, period: float = 1e-3, **kwargs
    ) -> PlateMarkMap:
        """Adds the mark map fed by `contact_port`, and a VectorLogSink of its marks."""
        mark_map = builder.AddNamedSystem("plate_mark_map", PlateMarkMap(period=period, **kwargs))
        builder.Connect(contact_port, mark_map.contact_input)
        mark_map.sink = LogVectorOutput(mark_map.mark_output, builder, period)
        mark_map.sink.set_name("log_marks")
        return mark_map
