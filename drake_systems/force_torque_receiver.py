"""ForceTorqueReceiver: a wrist force/torque sensor's LCM message as the sensor wrench."""

from __future__ import annotations

from drake import lcmt_force_torque
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem


class ForceTorqueReceiver(LeafSystem):
    """Reads ``lcmt_force_torque`` as the station's wrist sensor wrench.

    .. pydrake_system::

        name: ForceTorqueReceiver
        input_ports:
        - lcmt_force_torque
        output_ports:
        - wrench
        - sensor_time

    ``wrench`` (6) is (torque, force), as `WristForceSensor` gives it in simulation: what
    the flange applies to the tool, at the sensor frame (the tool's ``tool_base``) and
    expressed in it [N m, N]. ``sensor_time`` is the message's ``timestamp`` [s] (the
    sensor's own clock, microseconds on the wire): the safety guard sees from it whether
    the sensor still speaks. Before any message both are zero.

    A Python system because Drake ships no C++ receiver for this message type.
    """

    def __init__(self):
        super().__init__()
        self.message_input = self.DeclareAbstractInputPort(
            "lcmt_force_torque", AbstractValue.Make(lcmt_force_torque())
        )
        # computed once a message (not once a time step): they depend on the input alone
        message = {self.input_port_ticket(self.message_input.get_index())}
        self.wrench_output = self.DeclareVectorOutputPort(
            "wrench", 6, self._calc_wrench, prerequisites_of_calc=message
        )
        self.time_output = self.DeclareVectorOutputPort(
            "sensor_time", 1, self._calc_time, prerequisites_of_calc=message
        )

    def _calc_wrench(self, context, output):
        m = self.message_input.Eval(context)
        output.SetFromVector([m.tx, m.ty, m.tz, m.fx, m.fy, m.fz])

    def _calc_time(self, context, output):
        output.SetFromVector([self.message_input.Eval(context).timestamp * 1e-6])
