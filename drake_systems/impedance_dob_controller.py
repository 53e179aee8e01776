"""ImpedanceDobController: the paper's control system (Sec. III-E, Fig. 16, Table II)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.scenario import ControllerGains
from drake_systems.touch_trajectory_source import COMMAND_SIZE
from drake_systems.wrist_force_sensor import contact_force_W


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
        self._world = control_plant.world_frame()
        self._tool_mass = tool_mass_kg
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
        self._precompute()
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

    def _update(self, context, discrete_state):
        # written for speed: this runs every 1 ms in Python (numpy calls on 6-vectors cost
        # about 1 us each, so the constants are folded in __init__'s _precompute)
        n = self._n
        x = context.get_discrete_state(self._filter_index).get_value()
        q_prev, v_hat, v_dob, w = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        q = self.state_input.Eval(context)[:n]
        cmd = self.command_input.Eval(context)
        dq = q - q_prev
        # pseudo-derivative velocities: at g (Table II) for the impedance, at g_d for the DOB
        v_hat = self._cv0 * v_hat + self._cv1 * dq
        v_dob = self._cd0 * v_dob + self._cd1 * dq
        # kinematics through the plant: tip pose, Jacobian [w; v], bias acceleration
        plant, pc, world, tip = self._plant, self._plant_context, self._world, self._tip
        plant.SetPositionsAndVelocities(pc, np.concatenate((q, v_hat)))
        X_WT = plant.CalcRelativeTransform(pc, world, tip)
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, tip, self._origin, world, world
        )
        bias = plant.CalcBiasSpatialAcceleration(
            pc, JacobianWrtVariable.kV, tip, self._origin, world, world
        )
        V = J @ v_hat  # (w, v)
        R_WT = X_WT.rotation().matrix()
        # the rotation error as a small-angle vector: vee(R - R^T) / 2 of R = R_desired R_WT^T
        R_err = self._R_desired_m @ R_WT.T
        e_rot = 0.5 * np.array(
            [R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]]
        )
        # the reference acceleration [rotational; translational]
        e = np.concatenate((e_rot, cmd[0:3] - X_WT.translation()))
        de = np.concatenate((-V[:3], cmd[3:6] - V[3:]))
        a_ref = (
            self._kp_wv * e
            + self._kd_wv * de
            - np.concatenate((bias.rotational(), bias.translational()))
        )
        if self._acc_ff:
            a_ref[3:] += cmd[6:9]
        if self._kf_z:
            wrench = self.wrench_input.Eval(context)
            f_z = contact_force_W(R_WT @ self._R_TS_m, wrench[3:], self._tool_mass)[2]
            a_ref[5] -= self._kf_z * (cmd[9] - f_z)
        qdd_ref = np.linalg.solve(J, a_ref)
        # torque with disturbance compensation
        tau_gravity = plant.CalcGravityGeneralizedForces(pc) if self._gravity_ff else self._zeros
        g_i_v = self._g_d_inertia * v_dob
        tau = self._inertia * qdd_ref + (w - g_i_v) - tau_gravity
        tau = np.minimum(np.maximum(tau, -self._effort), self._effort)
        # DOB: w = g_d / (s + g_d) (tau_m + g_d I v^), tau^_dis = w - g_d I v^, where tau_m is
        # the torque less the model's gravity compensation (backward Euler)
        w = self._cd0 * (w + self._b * (tau + tau_gravity + g_i_v))
        discrete_state.get_mutable_vector(self._filter_index).SetFromVector(
            np.concatenate((q, v_hat, v_dob, w))
        )
        discrete_state.get_mutable_vector(self._torque_index).SetFromVector(tau)

    def _precompute(self):
        dt = self._period
        a, b = self._g_v * dt, self._g_d * dt
        self._cv0, self._cv1 = 1 / (1 + a), a / dt / (1 + a)
        self._cd0, self._cd1 = 1 / (1 + b), b / dt / (1 + b)
        self._b = b
        # Table II orders the gains (x, y, z, rx, ry, rz); Drake's spatial vectors are [w; v]
        self._kp_wv = np.concatenate((self._kp[3:], self._kp[:3]))
        self._kd_wv = np.concatenate((self._kd[3:], self._kd[:3]))
        self._g_d_inertia = self._g_d * self._inertia
        self._origin = np.zeros(3)
        self._zeros = np.zeros(self._n)
        self._acc_ff = self.gains.acceleration_feedforward
        self._gravity_ff = self.gains.gravity_feedforward
        self._R_desired_m = self._R_desired.matrix()
        self._R_TS_m = self._R_TS.matrix()
