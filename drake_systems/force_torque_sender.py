"""ForceTorqueSender: the simulated wrist sensor's wrench as the LCM message a real
sensor's bridge publishes (the stand-in robot's side)."""

from __future__ import annotations

from drake import lcmt_force_torque
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


class ForceTorqueSender(LeafSystem):
    """Writes the sensor wrench as ``lcmt_force_torque``.

    .. pydrake_system::

        name: ForceTorqueSender
        input_ports:
        - wrench
        output_ports:
        - lcmt_force_torque

    ``wrench`` (6) is (torque, force) in the sensor frame, `ForceTorqueReceiver`'s
    convention; the message's ``timestamp`` is the context's time in microseconds.
    """

    def __init__(self):
        super().__init__()
        self.wrench_input = self.DeclareVectorInputPort("wrench", 6)
        self.message_output = self.DeclareAbstractOutputPort(
            "lcmt_force_torque", lambda: AbstractValue.Make(lcmt_force_torque()), self._calc
        )

    def _calc(self, context, output):
        tx, ty, tz, fx, fy, fz = (float(v) for v in self.wrench_input.Eval(context))
        m = lcmt_force_torque()
        m.timestamp = int(round(context.get_time() * 1e6))
        m.fx, m.fy, m.fz, m.tx, m.ty, m.tz = fx, fy, fz, tx, ty, tz
        output.set_value(m)
