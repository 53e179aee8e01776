"""ForceLogger: one row of everything worth plotting, logged every 1 ms by a VectorLogSink."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_systems.contact_force_reader import CONTACT_SIZE
from drake_systems.touch_trajectory_source import COMMAND_SIZE

_GRAVITY_W = np.array([0.0, 0.0, -9.81])


def log_columns(num_joints: int) -> list[str]:
    return (
        ["x", "y", "z", "x_cmd", "y_cmd", "z_cmd", "vx_cmd", "vy_cmd", "fz", "fz_cmd",
         "fz_sensor", "fx", "fy", "contact_area", "stroke",
         "sensor_tx", "sensor_ty", "sensor_tz", "sensor_fx", "sensor_fy", "sensor_fz"]
        + [f"q{i + 1}" for i in range(num_joints)]
        + [f"tau{i + 1}" for i in range(num_joints)]
    )  # fmt: skip


class ForceLogger(LeafSystem):
    """Assembles the log row; `AddToBuilder` attaches a VectorLogSink at 1 ms.

    .. pydrake_system::

        name: ForceLogger
        input_ports:
        - estimated_state
        - sensor_wrench
        - contact
        - command
        - stroke_index
        - joint_torque
        output_ports:
        - row

    The row's columns are `log_columns` (SI units, world frame): the tip position and its
    command, the measured normal contact force ``fz`` (from the contact results, positive
    when pressing) and its reference, the force estimated from the sensor (weight
    removed), the sensor's raw wrench in the sensor frame, the joint positions and torques.
    """

    def __init__(self, *, control_plant, tip_frame, sensor_frame, tool_mass_kg: float):
        super().__init__()
        self._plant = control_plant
        self._pc = control_plant.CreateDefaultContext()
        self._tip = tip_frame
        self._sensor = sensor_frame
        self._world = control_plant.world_frame()
        self._tool_weight = tool_mass_kg * _GRAVITY_W
        # the tip is rigid in the sensor frame: one forward-kinematics call per row
        self._p_STip = control_plant.CalcRelativeTransform(self._pc, sensor_frame, tip_frame).translation()
        n = control_plant.num_positions()
        self._n = n
        self.columns = log_columns(n)
        self.state_input = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.wrench_input = self.DeclareVectorInputPort("sensor_wrench", 6)
        self.contact_input = self.DeclareVectorInputPort("contact", CONTACT_SIZE)
        self.command_input = self.DeclareVectorInputPort("command", COMMAND_SIZE)
        self.stroke_input = self.DeclareVectorInputPort("stroke_index", 1)
        self.torque_input = self.DeclareVectorInputPort("joint_torque", n)
        self.row_output = self.DeclareVectorOutputPort("row", len(self.columns), self._calc_row)

    def _calc_row(self, context, output):
        n = self._n
        q = self.state_input.Eval(context)[:n]
        wrench = self.wrench_input.Eval(context)
        contact = self.contact_input.Eval(context)
        cmd = self.command_input.Eval(context)
        self._plant.SetPositions(self._pc, q)
        X_WS = self._plant.CalcRelativeTransform(self._pc, self._world, self._sensor)
        p_WTip = X_WS.multiply(self._p_STip)
        R_WS = X_WS.rotation()
        f_sensor = -(R_WS.multiply(wrench[3:])) - self._tool_weight
        output.SetFromVector(np.r_[
            p_WTip, cmd[0:3], cmd[3:5], contact[2], cmd[9], f_sensor[2], contact[0:2],
            contact[6], self.stroke_input.Eval(context)[0], wrench, q, self.torque_input.Eval(context),
        ])  # fmt: skip

    @staticmethod
    def AddToBuilder(*, builder, logger: ForceLogger, publish_period: float = 1e-3):
        """Adds a VectorLogSink that records `logger`'s row every `publish_period`."""
        return LogVectorOutput(logger.row_output, builder, publish_period)
