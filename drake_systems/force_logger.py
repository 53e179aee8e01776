"""The force logger: Drake VectorLogSinks at 1 ms on every signal worth plotting, and the
table they make.

No Python runs per step: the sinks are C++ systems, and the derived columns (the tip
position, the sensor's force estimate) are computed from the logged joint positions
after the run.

The wrench and contact signals (computed by Python systems) reach their sinks through a
ZeroOrderHold that samples them at the discrete-update phase, where the controller and
the mark map read them too; a sink on its own would evaluate them again at its publish
phase, a second Python call per step each. The held value that a sink records at t_k is
the signal at the state the state sink records at t_k (checked in tests/test_diagram.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import LogVectorOutput, ZeroOrderHold

from drake_systems.wrist_force_sensor import contact_force_W

HELD = ("wrench", "contact")  # logged through a ZeroOrderHold (see the module docstring)


def log_columns(num_joints: int) -> list[str]:
    """The columns of the log table after `t` (SI units, world frame)."""
    return (
        [
            "x",
            "y",
            "z",
            "x_cmd",
            "y_cmd",
            "z_cmd",
            "vx_cmd",
            "vy_cmd",
            "fz",
            "fz_cmd",
            "fz_sensor",
            "fx",
            "fy",
            "contact_area",
            "stroke",
            "sensor_tx",
            "sensor_ty",
            "sensor_tz",
            "sensor_fx",
            "sensor_fy",
            "sensor_fz",
        ]
        + [f"q{i + 1}" for i in range(num_joints)]
        + [f"tau{i + 1}" for i in range(num_joints)]
    )


@dataclass
class ForceLogger:
    """The sinks of one diagram, and how to turn their logs into one table.

    Columns (`log_columns`): the tip position and its command, the measured normal
    contact force ``fz`` (from the contact results, positive when pressing) and its
    reference, the force estimated from the wrist sensor (the tool's weight removed), the
    tangential contact force, the patch area, the stroke index, the sensor's raw wrench
    (torque, force) in the sensor frame, and the joint positions and torques.
    """

    sinks: dict
    control_plant: object
    tip_frame: object
    sensor_frame: object
    tool_mass_kg: float

    @staticmethod
    def AddToBuilder(
        *,
        builder,
        state_port,
        wrench_port,
        contact_port,
        command_port,
        torque_port,
        control_plant,
        tip_frame,
        sensor_frame,
        tool_mass_kg: float,
        publish_period: float = 1e-3,
    ) -> ForceLogger:
        """Adds one VectorLogSink per signal, each recording every `publish_period`."""
        ports = {
            "state": state_port,
            "wrench": wrench_port,
            "contact": contact_port,
            "command": command_port,
            "torque": torque_port,
        }
        sinks = {}
        for name, port in ports.items():
            if name in HELD:
                hold = builder.AddNamedSystem(
                    f"hold_{name}", ZeroOrderHold(publish_period, port.size())
                )
                builder.Connect(port, hold.get_input_port())
                port = hold.get_output_port()
            sinks[name] = LogVectorOutput(port, builder, publish_period)
            sinks[name].set_name(f"log_{name}")
        return ForceLogger(sinks, control_plant, tip_frame, sensor_frame, tool_mass_kg)

    @property
    def columns(self) -> list[str]:
        return log_columns(self.control_plant.num_positions())

    def table(self, root_context) -> np.ndarray:
        """(T, 1 + columns): t then `columns`, from the sinks' logs in `root_context`."""
        logs = {k: s.FindLog(root_context) for k, s in self.sinks.items()}
        t = logs["state"].sample_times()
        n = min(len(log.sample_times()) for log in logs.values())
        data = {k: log.data()[:, :n].T for k, log in logs.items()}
        return self.assemble(t[:n], **data)

    def assemble(self, t, *, state, wrench, contact, command, torque) -> np.ndarray:
        """The table from logged signals (rows are samples)."""
        plant, nq = self.control_plant, self.control_plant.num_positions()
        ctx = plant.CreateDefaultContext()
        world = plant.world_frame()
        p_STip = plant.CalcRelativeTransform(ctx, self.sensor_frame, self.tip_frame).translation()
        tip = np.empty((len(t), 3))
        f_sensor = np.empty(len(t))
        for k, q in enumerate(state[:, :nq]):
            plant.SetPositions(ctx, q)
            X_WS = plant.CalcRelativeTransform(ctx, world, self.sensor_frame)
            tip[k] = X_WS.multiply(p_STip)
            f_sensor[k] = contact_force_W(
                X_WS.rotation().matrix(), wrench[k, 3:], self.tool_mass_kg
            )[2]
        return np.column_stack(
            [
                t,
                tip,
                command[:, 0:3],
                command[:, 3:5],
                contact[:, 2],
                command[:, 9],
                f_sensor,
                contact[:, 0:2],
                contact[:, 6],
                command[:, 10],
                wrench,
                state[:, :nq],
                torque,
            ]
        )
