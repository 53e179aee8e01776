"""ImpedanceDobController: the paper's control system (Sec. III-E, Fig. 16, Table II)."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.scenario import ControllerGains
from drake_systems.touch_trajectory_source import COMMAND_SIZE

_GRAVITY_W = np.array([0.0, 0.0, -9.81])


class ImpedanceDobController(LeafSystem):
    """Acceleration-based task-space impedance control with force feedback and a DOB.

    .. pydrake_system::

        name: ImpedanceDobController
        input_ports:
        - estimated_state
        - sensor_wrench
        - command
        output_ports:
        - joint_torque

    Every `period` (Table II's Ts = 1 ms) it computes, in the world frame:

    - the tip's pose and velocity, from the joint positions and the pseudo-derivative
      velocity v^ = g s / (s + g) q (g of Table II);
    - the reference acceleration, translational part
      x''_ref = Kp (x_cmd - x) + Kd (x'_cmd - x') - Kf (f_cmd - f) n + x''_cmd,
      with n = +z the surface normal out of the plate (so a force deficit accelerates the
      tool into the plate), and a rotational part holding the initial tool orientation;
    - the joint acceleration q''_ref = J^-1 (x''_ref - J' q'), and the torque
      tau = I q''_ref + tau^_dis (+ gravity), clamped to the effort limits;
    - the disturbance torque estimate tau^_dis = g_d / (s + g_d) (tau - I s q), whose
      own low-pass makes its velocity a pseudo-derivative at g_d.

    Inputs:
    - ``estimated_state`` (12): q, v of the arm (only q is used, as from encoders).
    - ``sensor_wrench`` (6): the wrench the flange applies to the tool, at and in the
      sensor frame, (torque, force), as from a WristForceSensor.
    - ``command`` (10): position, velocity, acceleration of the tip, then fz [N].

    The filter states, the DOB estimate and the torque are discrete state in the Context.
    """

    def __init__(
        self,
        *,
        control_plant,
        tip_frame,
        sensor_frame,
        tool_mass_kg: float,
        gains: ControllerGains,
        q0: np.ndarray,
        R_WTool_desired: RotationMatrix | None = None,
        period: float = 1e-3,
    ):
        super().__init__()
        self._plant = control_plant
        self._plant_context = control_plant.CreateDefaultContext()
        self._tip = tip_frame
        self._sensor = sensor_frame
        self._world = control_plant.world_frame()
        self._tool_weight = tool_mass_kg * _GRAVITY_W
        self.gains = gains
        self._period = period
        n = control_plant.num_positions()
        self._n = n
        self._kp = np.asarray(gains.kp)
        self._kd = np.asarray(gains.kd)
        self._kf_z = gains.kf[2]
        self._inertia = np.asarray(gains.nominal_inertia)
        self._g_v = 2 * np.pi * gains.velocity_filter_hz
        self._g_d = 2 * np.pi * gains.dob_cutoff_hz
        self._effort = np.array(
            [
                control_plant.get_joint_actuator(i).effort_limit()
                for i in control_plant.GetJointActuatorIndices()
            ]
        )
        q0 = np.asarray(q0, dtype=float)
        self._plant.SetPositions(self._plant_context, q0)
        if R_WTool_desired is None:
            R_WTool_desired = self._plant.CalcRelativeTransform(
                self._plant_context, self._world, tip_frame
            ).rotation()
        self._R_desired = R_WTool_desired
        # the sensor is rigid in the tip frame
        self._R_TS = self._plant.CalcRelativeTransform(
            self._plant_context, tip_frame, sensor_frame
        ).rotation()
        # input ports, in data-flow order
        self.state_input = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.wrench_input = self.DeclareVectorInputPort("sensor_wrench", 6)
        self.command_input = self.DeclareVectorInputPort("command", COMMAND_SIZE)
        # discrete state: filters (q_prev, v_hat, dob) and the torque
        gravity0 = self._gravity(q0) if gains.gravity_feedforward else np.zeros(n)
        # (q_prev, v^ at g, v^ at g_d, w of the DOB)
        self._filter_index = self.DeclareDiscreteState(np.r_[q0, np.zeros(3 * n)])
        self._torque_index = self.DeclareDiscreteState(
            BasicVector(np.clip(gravity0, -self._effort, self._effort))
        )
        self.torque_output = self.DeclareStateOutputPort("joint_torque", self._torque_index)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=0.0, update=self._update
        )

    def disturbance_estimate(self, context) -> np.ndarray:
        """The DOB's current estimate of the disturbance torque, tau^_dis [N m]."""
        n = self._n
        x = context.get_discrete_state(self._filter_index).get_value()
        return x[3 * n :] - self._g_d * self._inertia * x[2 * n : 3 * n]

    def _gravity(self, q):
        self._plant.SetPositions(self._plant_context, q)
        return -self._plant.CalcGravityGeneralizedForces(self._plant_context)

    def measured_force(self, R_WS: RotationMatrix, wrench_S: np.ndarray) -> np.ndarray:
        """The contact force on the tool in the world frame, from the sensor wrench:
        f = -R_WS f_S - m_tool g (the tool's weight removed)."""
        return -(R_WS.multiply(wrench_S[3:])) - self._tool_weight

    def _update(self, context, discrete_state):
        n = self._n
        x = context.get_discrete_state(self._filter_index).get_value()
        q_prev, v_hat, v_dob, w = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        q = self.state_input.Eval(context)[:n]
        wrench = self.wrench_input.Eval(context)
        cmd = self.command_input.Eval(context)
        dt = self._period
        # pseudo-derivative velocity (g of Table II), backward Euler
        a = self._g_v * dt
        v_hat = (v_hat + a * (q - q_prev) / dt) / (1 + a)
        b = self._g_d * dt
        v_dob = (v_dob + b * (q - q_prev) / dt) / (1 + b)
        # kinematics through the plant: tip pose, Jacobian [w; v], bias acceleration
        plant, pc = self._plant, self._plant_context
        plant.SetPositionsAndVelocities(pc, np.concatenate((q, v_hat)))
        X_WT = plant.CalcRelativeTransform(pc, self._world, self._tip)
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._tip, [0, 0, 0], self._world, self._world
        )
        bias = plant.CalcBiasSpatialAcceleration(
            pc, JacobianWrtVariable.kV, self._tip, [0, 0, 0], self._world, self._world
        )
        V = J @ v_hat  # (w, v)
        # task-space reference acceleration
        p_err = cmd[0:3] - X_WT.translation()
        v_err = cmd[3:6] - V[3:]
        a_trans = self._kp[:3] * p_err + self._kd[:3] * v_err
        if self.gains.acceleration_feedforward:
            a_trans = a_trans + cmd[6:9]
        if self._kf_z:
            R_WS = X_WT.rotation() @ self._R_TS
            f_z = self.measured_force(R_WS, wrench)[2]
            a_trans[2] -= self._kf_z * (cmd[9] - f_z)
        rot_err = AngleAxis((self._R_desired @ X_WT.rotation().inverse()).matrix())
        e_rot = rot_err.axis() * rot_err.angle()
        a_rot = self._kp[3:] * e_rot - self._kd[3:] * V[:3]
        a_ref = np.concatenate((a_rot - bias.rotational(), a_trans - bias.translational()))
        qdd_ref = np.linalg.solve(J, a_ref)
        # torque with disturbance compensation
        tau_gravity = (
            plant.CalcGravityGeneralizedForces(pc) if self.gains.gravity_feedforward else 0.0
        )
        tau = self._inertia * qdd_ref + (w - self._g_d * self._inertia * v_dob) - tau_gravity
        tau = np.clip(tau, -self._effort, self._effort)
        # DOB: w = g_d / (s + g_d) (tau_m + g_d I v^), tau^_dis = w - g_d I v^, where tau_m is
        # the torque less the model's gravity compensation (backward Euler)
        tau_model = tau + tau_gravity
        w = (w + b * (tau_model + self._g_d * self._inertia * v_dob)) / (1 + b)
        discrete_state.get_mutable_vector(self._filter_index).SetFromVector(
            np.concatenate((q, v_hat, v_dob, w))
        )
        discrete_state.get_mutable_vector(self._torque_index).SetFromVector(tau)
