"""The force logger: Drake VectorLogSinks at 1 ms on every signal worth plotting, and the
table they make.

No Python runs per step: the sinks are C++ systems, and the derived columns (the tip
position, the contact force, the sensor's force estimate) are computed from the logged
joint positions after the run.

The command is not logged: it is a function of time, the touch source's trajectory
(`CommandSamples`), which the table evaluates at the sample times as the controller
evaluated it at each step.

The wrench and contact signals (computed by Python systems) reach their sinks through a
ZeroOrderHold that samples them at the discrete-update phase, where the controller
reads the wrench too; a sink on its own would evaluate them again at its publish phase,
a second Python call per step each. The held value that a sink records at t_k is the
signal at the state the state sink records at t_k (checked in tests/test_diagram.py).

The contact force is logged every 1 ms as the plant's generalized contact forces on the
arm, tau_c = J^T W (a C++ output, no Python per step), and recovered after the run as the
force of the wrench W on the tool (`contact_forces_W`). The contact patch's centre and
area, which only the marks need, are read by ContactForceReader every
`CONTACT_PATCH_PERIOD_S`: that reader cost more than the controller every 1 ms (a
hydroelastic ContactResults through Python; docs/DESIGN.md, "The controller"), and between
two of its samples the tool slides well under the pen's patch radius.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink, ZeroOrderHold

from drake_systems.chain_kinematics import SerialChain
from drake_systems.signals import Command, Contact, Wrench, index, span
from drake_systems.surfaces import Surface
from drake_systems.wrist_force_sensor import contact_force_W

HELD = ("wrench", "contact")  # logged through a ZeroOrderHold (see the module docstring)
CONTACT_PATCH_PERIOD_S = 5e-3  # ContactForceReader's sampling (the module docstring)
# The patch a real arm's mark is drawn with, where only its wrist sensor tells of the
# contact [m^2]: a circle of 0.5 mm radius, about the pen's hydroelastic patch at 1 N
SENSOR_PATCH_AREA_M2 = np.pi * 0.5e-3**2

# The table's columns after `t` that are a field of a logged signal: column -> (signal,
# field). The others are derived from the joints (x, y, z, fz_sensor) or are the raw
# wrench, joints and torques.
_FROM_SIGNALS = {
    "x_cmd": ("command", "x"),
    "y_cmd": ("command", "y"),
    "z_cmd": ("command", "z"),
    "u_cmd": ("command", "u"),
    "v_cmd": ("command", "v"),
    "vx_cmd": ("command", "vx"),
    "vy_cmd": ("command", "vy"),
    "fz_cmd": ("command", "fz"),
    "contact_area": ("contact", "area"),
    "stroke": ("command", "stroke"),
    "glyph": ("command", "glyph"),
}
_LAYOUTS = {"command": Command, "contact": Contact}
WRENCH_COLUMNS = ("sensor_tx", "sensor_ty", "sensor_tz", "sensor_fx", "sensor_fy", "sensor_fz")


def log_columns(num_joints: int) -> list[str]:
    """The columns of the log table after `t` (SI units; positions and velocities in the
    world frame, u and v in the surface's coordinates, forces in the surface frame)."""
    return (
        ["x", "y", "z", "x_cmd", "y_cmd", "z_cmd", "u", "v", "u_cmd", "v_cmd"]
        + ["vx_cmd", "vy_cmd", "fz", "fz_cmd"]
        + ["fz_sensor", "fx", "fy", "contact_area", "stroke", "glyph"]
        + list(WRENCH_COLUMNS)
        + [f"q{i + 1}" for i in range(num_joints)]
        + [f"tau{i + 1}" for i in range(num_joints)]
    )


@dataclass
class LogTable:
    """The run's log: one row per sample, `t` then `columns`; ``table["fz"]`` is a column."""

    data: np.ndarray  # (T, 1 + len(columns))
    columns: list[str]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.column_index(name)]

    def column_index(self, name: str) -> int:
        """The column of `name` in `data` (``t`` is 0)."""
        if name == "t":
            return 0
        return 1 + self.columns.index(name)

    def __len__(self) -> int:
        return len(self.data)

    def header(self) -> list[str]:
        return ["t", *self.columns]


@dataclass
class ForceLogger:
    """The sinks of one diagram, and how to turn their logs into one `LogTable`.

    Columns (`log_columns`): the tip position and its command in the world, and in the
    surface's coordinates (``u``, ``v``: on the plate, x and y of the plate frame), the
    measured contact force along the surface normal ``fz`` (from the contact results, at
    the patch's centre; positive when pressing) and its reference, the tangential
    contact force along the command's u tangent (``fx``) and v tangent (``fy``), the
    patch area, the stroke index, the normal force estimated from the wrist sensor (the
    tool's weight removed; along the commanded normal), the sensor's raw wrench (torque,
    force) in the sensor frame, and the joint positions and torques.
    """

    sinks: dict[str, VectorLogSink]
    control_plant: MultibodyPlant
    tip_frame: Frame
    sensor_frame: Frame
    tool_mass_kg: float
    surface: Surface
    command_samples: OutputPort | None = None  # the commands' trajectory (CommandSamples)

    @staticmethod
    def AddToBuilder(
        *,
        builder: DiagramBuilder,
        state_port: OutputPort,
        wrench_port: OutputPort,
        contact_forces_port: OutputPort | None,
        contact_port: OutputPort | None,
        command_samples_port: OutputPort,
        torque_port: OutputPort,
        control_plant: MultibodyPlant,
        tip_frame: Frame,
        sensor_frame: Frame,
        tool_mass_kg: float,
        surface: Surface,
        publish_period: float = 1e-3,
    ) -> ForceLogger:
        """Adds one VectorLogSink per signal, each recording every `publish_period`
        (`contact_forces_port`: the plant's generalized contact forces on the arm;
        `contact_port`: a ContactForceReader's, sampled every `CONTACT_PATCH_PERIOD_S`).
        The command is not logged: the table evaluates `command_samples_port`'s
        trajectory (a TouchTrajectorySource's) at the sample times, what the controller
        read at each of them. On a real arm there is no ground truth: the two contact
        ports are None, and the contact is the wrist sensor's (`sensor_contacts`)."""
        ports = {
            "state": state_port,
            "wrench": wrench_port,
            "contact_forces": contact_forces_port,
            "contact": contact_port,
            "torque": torque_port,
        }
        sinks = {}
        for name, port in ports.items():
            if port is None:
                continue
            if name in HELD:
                period = CONTACT_PATCH_PERIOD_S if name == "contact" else publish_period
                hold = builder.AddNamedSystem(f"hold_{name}", ZeroOrderHold(period, port.size()))
                builder.Connect(port, hold.get_input_port())
                port = hold.get_output_port()
            sinks[name] = LogVectorOutput(port, builder, publish_period)
            sinks[name].set_name(f"log_{name}")
        return ForceLogger(
            sinks,
            control_plant,
            tip_frame,
            sensor_frame,
            tool_mass_kg,
            surface,
            command_samples=command_samples_port,
        )

    @property
    def columns(self) -> list[str]:
        return log_columns(self.control_plant.num_positions())

    def logs(self, root_context, first: int = 0) -> dict[str, np.ndarray]:
        """The logged signals of `root_context` from sample `first` on, as (K, size)
        arrays of equal length, and their times ``t`` (K,)."""
        logs = {k: s.FindLog(root_context) for k, s in self.sinks.items()}
        n = min(log.num_samples() for log in logs.values())
        data = {k: log.data()[:, first:n].T for k, log in logs.items()}
        data["t"] = logs["state"].sample_times()[first:n]
        if self.command_samples is not None:
            system = self.command_samples.get_system()
            samples = self.command_samples.Eval(system.GetMyContextFromRoot(root_context))
            data["command"] = samples.at_times(data["t"])
        return data

    def table(self, root_context) -> LogTable:
        """The log of `root_context`, from the sinks."""
        data = self.logs(root_context)
        data["contact"] = self.contacts(data["state"], data.pop("contact_forces"), data["contact"])
        return self.assemble(data.pop("t"), **data)

    @functools.cached_property
    def chain(self) -> SerialChain:
        """The control plant's arm, for the logged samples' kinematics in one call."""
        return SerialChain.of(self.control_plant, self.tip_frame)

    def contact_forces_W(self, state: np.ndarray, contact_forces: np.ndarray) -> np.ndarray:
        """The contact force on the tool in the world frame (K, 3) from logged arm states
        (K, 2 n) and generalized contact forces on the arm (K, n): the force of the
        wrench W at the tip with J^T W = tau_c (J the tip's spatial Jacobian; on a 7-DOF
        arm the least-squares solution, which is still exact)."""
        out = np.zeros((len(state), 3))
        touching = np.flatnonzero(np.any(contact_forces != 0, axis=1))  # no contact: zero
        if touching.size:
            nq = self.control_plant.num_positions()
            _, J = self.chain.tip_kinematics(state[touching, :nq])
            tau = contact_forces[touching, :, None]
            if nq == 6:
                W = np.linalg.solve(J.transpose(0, 2, 1), tau)
            else:  # J^T's pseudo-inverse, (J J^T)^-1 J
                W = np.linalg.solve(J @ J.transpose(0, 2, 1), J @ tau)
            out[touching] = W[:, 3:, 0]
        return out

    def contacts(self, state: np.ndarray, contact_forces: np.ndarray, contact: np.ndarray):
        """The logged contact samples (K, `signals.Contact`) with their force (fx, fy,
        fz) every sample from the generalized contact forces (`contact_forces_W`), and
        the patch's centre, area and counts as ContactForceReader last read them."""
        out = np.array(contact, dtype=float, copy=True)
        out[:, index(Contact, "fx") : index(Contact, "fz") + 1] = self.contact_forces_W(
            state, contact_forces
        )
        return out

    def sensor_contacts(self, state: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Contact samples (K, `signals.Contact`) from the wrist sensor alone, a real arm's
        only evidence of its contact: the force on the tool with its weight removed, at
        the tip, with a nominal patch of `SENSOR_PATCH_AREA_M2` wherever the normal force
        exceeds the demonstrations' contact threshold (`CONTACT_THRESHOLD_N`)."""
        from hcvae.preprocess import CONTACT_THRESHOLD_N

        nq = self.control_plant.num_positions()
        X_WT, _ = self.chain.tip_kinematics(state[:, :nq])
        R_WS = X_WT[:, :, :3] @ self._R_TS
        out = np.zeros((len(state), len(Contact.get_fields())))
        force = contact_force_W(R_WS, wrench[:, span(Wrench, "fx", "fz")], self.tool_mass_kg)
        tip = X_WT[:, :, 3]
        out[:, index(Contact, "fx") : index(Contact, "fz") + 1] = force
        out[:, index(Contact, "cx") : index(Contact, "cz") + 1] = tip
        if len(state):
            pressing = self.surface.normal_force(force, tip) > CONTACT_THRESHOLD_N
            out[pressing, index(Contact, "area")] = SENSOR_PATCH_AREA_M2
        return out

    @functools.cached_property
    def _R_TS(self) -> np.ndarray:
        """The sensor frame's rotation in the tip frame (rigid)."""
        plant = self.control_plant
        return plant.CalcRelativeRotationMatrix(
            plant.CreateDefaultContext(), self.tip_frame, self.sensor_frame
        ).matrix()

    def assemble(self, t, *, state, wrench, contact, command, torque) -> LogTable:
        """The table from logged signals (rows are samples; `contact` with its force
        resolved, as `contacts` gives it)."""
        nq = self.control_plant.num_positions()
        X_WT, _ = self.chain.tip_kinematics(state[:, :nq])
        tip = X_WT[:, :, 3]
        R_WS = X_WT[:, :, :3] @ self._R_TS
        f_sensor = contact_force_W(R_WS, wrench[:, span(Wrench, "fx", "fz")], self.tool_mass_kg)
        # forces in the commanded surface frame; the contact's normal force at its patch
        t_cmd = command[:, index(Command, "tx") : index(Command, "tz") + 1]
        n_cmd = command[:, index(Command, "nx") : index(Command, "nz") + 1]
        b_cmd = np.cross(n_cmd, t_cmd)
        f_contact = contact[:, index(Contact, "fx") : index(Contact, "fz") + 1]
        f_normal = np.einsum("ki,ki->k", f_contact, n_cmd)
        touching = contact[:, index(Contact, "area")] > 0
        if touching.any():
            centroid = contact[touching, index(Contact, "cx") : index(Contact, "cz") + 1]
            f_normal[touching] = self.surface.normal_force(f_contact[touching], centroid)
        uvh = self.surface.coordinates(tip)
        signals = {"command": command, "contact": contact}
        values = {
            "x": tip[:, 0],
            "y": tip[:, 1],
            "z": tip[:, 2],
            "u": uvh[:, 0],
            "v": uvh[:, 1],
            "fz": f_normal,
            "fx": np.einsum("ki,ki->k", f_contact, t_cmd),
            "fy": np.einsum("ki,ki->k", f_contact, b_cmd),
            "fz_sensor": np.einsum("ki,ki->k", f_sensor, n_cmd),
        }
        for column, (signal, field) in _FROM_SIGNALS.items():
            values[column] = signals[signal][:, index(_LAYOUTS[signal], field)]
        values.update(zip(WRENCH_COLUMNS, wrench.T, strict=True))
        for i in range(nq):
            values[f"q{i + 1}"], values[f"tau{i + 1}"] = state[:, i], torque[:, i]
        data = np.column_stack([t, *(values[c] for c in self.columns)])
        return LogTable(data, self.columns)
