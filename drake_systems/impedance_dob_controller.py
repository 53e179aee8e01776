"""ImpedanceDobController: the paper's control system (Sec. III-E, Fig. 16, Table II)."""

from __future__ import annotations

import numba
import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.scenario import ControllerGains
from drake_systems.touch_trajectory_source import COMMAND_SIZE
from drake_systems.wrist_force_sensor import GRAVITY_W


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
        if n != 6 or control_plant.num_velocities() != 6:
            raise ValueError(f"a 6-DOF arm is needed (its Jacobian is inverted), got {n} joints")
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
        self._warm_up_kernels(q0)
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
        # this runs every 1 ms in Python; numpy calls on 6-vectors cost 1-3 us each between
        # the plant's steps, so the arithmetic is the two compiled kernels below and only
        # the plant's kinematics and the ports are Python calls
        x = context.get_discrete_state(self._filter_index).get_value()
        filters = _filter_step(x, self.state_input.Eval(context), self._filter_coefficients)
        wrench = self.wrench_input.Eval(context) if self._kf_z else self._zero_wrench
        x_next, tau = _torque_step(
            x,
            filters,
            self.command_input.Eval(context),
            wrench,
            *self._kinematics(filters[: 2 * self._n]),
            self._torque_constants,
        )
        discrete_state.set_value(self._filter_index, x_next)
        discrete_state.set_value(self._torque_index, tau)

    def _kinematics(self, qv):
        """Through the plant at (q, v^): the tip's pose in the world, the Jacobian [w; v]
        and bias acceleration J' v of its origin, and the gravity torque."""
        plant, pc, world, tip = self._plant, self._plant_context, self._world, self._tip
        plant.SetPositionsAndVelocities(pc, qv)
        X_WT = plant.CalcRelativeTransform(pc, world, tip)
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, tip, self._origin, world, world
        )
        bias = plant.CalcBiasSpatialAcceleration(
            pc, JacobianWrtVariable.kV, tip, self._origin, world, world
        )
        tau_gravity = plant.CalcGravityGeneralizedForces(pc) if self._gravity_ff else self._zeros
        # [R_WT | p_WT] (3 x 4), J, [alpha; a] of the bias, gravity: one call each
        return X_WT.GetAsMatrix34(), J, bias.get_coeffs(), tau_gravity

    def _warm_up_kernels(self, q0):
        # a kernel's first call with new argument types loads (or compiles) its machine
        # code, 0.3 s or more: done here with the types the update passes, rather than in
        # the first simulated millisecond
        x = np.r_[q0, np.zeros(3 * self._n)]
        x.flags.writeable = False  # a context's state reads back read-only
        filters = _filter_step(x, np.r_[q0, np.zeros(self._n)], self._filter_coefficients)
        _torque_step(
            x,
            filters,
            np.zeros(COMMAND_SIZE),
            self._zero_wrench,
            *self._kinematics(filters[: 2 * self._n]),
            self._torque_constants,
        )

    def _precompute(self):
        dt = self._period
        a, b = self._g_v * dt, self._g_d * dt
        self._filter_coefficients = np.array(
            [1 / (1 + a), a / dt / (1 + a), 1 / (1 + b), b / dt / (1 + b)]
        )
        # Table II orders the gains (x, y, z, rx, ry, rz); Drake's spatial vectors are [w; v]
        self._torque_constants = np.concatenate(
            (
                self._kp[3:],
                self._kp[:3],
                self._kd[3:],
                self._kd[:3],
                self._R_desired.matrix().ravel(),
                self._R_TS.matrix().ravel(),
                self._inertia,
                self._effort,
                [
                    self._kf_z,
                    self._tool_mass,
                    float(self.gains.acceleration_feedforward),
                    1 / (1 + b),
                    b,
                    self._g_d,
                    GRAVITY_W[2],
                ],
            )
        )
        self._origin = np.zeros(3)
        self._zeros = np.zeros(self._n)
        self._zero_wrench = np.zeros(6)
        self._gravity_ff = self.gains.gravity_feedforward


# The arithmetic of one update, compiled: written out element by element because numpy
# calls on 6-vectors cost 1-3 us each when interleaved with the plant's step, and an update
# took ~40 of them (docs/BENCHMARKS.md). The order of operations is that of the class
# docstring.


@numba.njit(cache=True)
def _filter_step(x, state, c):
    """(q, v^, v^_d) of this step, from the filter state x = (q_prev, v^, v^_d, w) and the
    measured state (q, v): the pseudo-derivative velocities at g and g_d, backward Euler
    (c = their coefficients on the previous value and on the position difference)."""
    n = x.shape[0] // 4
    out = np.empty(3 * n)
    for i in range(n):
        dq = state[i] - x[i]
        out[i] = state[i]
        out[n + i] = c[0] * x[n + i] + c[1] * dq
        out[2 * n + i] = c[2] * x[2 * n + i] + c[3] * dq
    return out


@numba.njit(cache=True)
def _torque_step(x, filters, cmd, wrench, X_WT, J, bias, tau_gravity, k):
    """The next filter state and the clamped torque (see `_precompute` for k's layout)."""
    n = J.shape[1]
    R_WT, p_WT = X_WT[:, :3], X_WT[:, 3]
    v_hat = filters[n : 2 * n]
    v_dob = filters[2 * n : 3 * n]
    w = x[3 * n :]
    kp, kd = k[0:6], k[6:12]
    R_des, R_TS = k[12:21].reshape(3, 3), k[21:30].reshape(3, 3)
    inertia, effort = k[30 : 30 + n], k[30 + n : 30 + 2 * n]
    o = 30 + 2 * n
    kf_z, tool_mass, acc_ff, cd0, b, g_d, gravity_z = (
        k[o],
        k[o + 1],
        k[o + 2],
        k[o + 3],
        k[o + 4],
        k[o + 5],
        k[o + 6],
    )
    # the tip's spatial velocity V = J v^, [w; v]
    V = np.zeros(6)
    for i in range(6):
        for j in range(n):
            V[i] += J[i, j] * v_hat[j]
    # the rotation error, vee(R - R^T) / 2 of R = R_desired R_WT^T
    R = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for m in range(3):
                R[i, j] += R_des[i, m] * R_WT[j, m]
    e_rot = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    # the reference acceleration [rotational; translational]
    a_ref = np.empty(6)
    for i in range(3):
        a_ref[i] = kp[i] * e_rot[i] - kd[i] * V[i] - bias[i]
        a_ref[3 + i] = (
            kp[3 + i] * (cmd[i] - p_WT[i])
            + kd[3 + i] * (cmd[3 + i] - V[3 + i])
            - bias[3 + i]
            + acc_ff * cmd[6 + i]
        )
    if kf_z != 0.0:
        # the contact force's z from the sensor's force f_S: -(R_WT R_TS f_S)_z - m g_z
        f_z = -tool_mass * gravity_z
        for j in range(3):
            r = 0.0
            for m in range(3):
                r += R_WT[2, m] * R_TS[m, j]
            f_z -= r * wrench[3 + j]
        a_ref[5] -= kf_z * (cmd[9] - f_z)
    qdd_ref = np.linalg.solve(J, a_ref)
    # the torque with disturbance compensation, clamped; then the DOB's low-pass state:
    # w = g_d / (s + g_d) (tau_m + g_d I v^_d), tau^_dis = w - g_d I v^_d, with tau_m the
    # torque less the model's gravity compensation (backward Euler)
    x_next = np.empty(4 * n)
    x_next[: 3 * n] = filters
    tau = np.empty(n)
    for i in range(n):
        g_i_v = g_d * inertia[i] * v_dob[i]
        t = inertia[i] * qdd_ref[i] + w[i] - g_i_v - tau_gravity[i]
        t = min(max(t, -effort[i]), effort[i])
        tau[i] = t
        x_next[3 * n + i] = cd0 * (w[i] + b * (t + tau_gravity[i] + g_i_v))
    return x_next, tau
