"""ImpedanceDobController: the paper's control system (Sec. III-E, Fig. 16, Table II)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem

from drake_systems.chain_kinematics import SerialChain
from drake_systems.command_samples import CommandSamples
from drake_systems.controller_steps import (
    DOB_W,
    GAINS,
    JOINT_BLOCKS,
    POSTURE,
    Q_PREV,
    STATE,
    V_DOB,
    V_HAT,
    control_step,
)
from drake_systems.scenario import ControllerGains
from drake_systems.signals import Command, index, size, span
from drake_systems.wrist_force_sensor import GRAVITY_W
from hcvae.preprocess import CONTACT_THRESHOLD_N

# The surface estimate (`ControllerGains.surface_estimation`): its prior variance of a
# slope over the observation noise's (2 mm/s of the tip's normal velocity), i.e. 0.1
# (6 deg) a priori; the travel speed over which it learns [m/s]; how long it remembers
# [s]; the largest slope it takes (tan 15 deg)
SURFACE_NOISE = 2e-3
SURFACE_PRIOR = 0.1**2 / SURFACE_NOISE**2
SURFACE_SHRINK_SD = 3.0
SURFACE_MIN_SPEED = 2e-3
SURFACE_MEMORY_S = 5.0
SLOPE_MAX = float(np.tan(np.radians(15.0)))


class ImpedanceDobController(LeafSystem):
    """Acceleration-based task-space impedance control with force feedback and a DOB.

    .. pydrake_system::

        name: ImpedanceDobController
        input_ports:
        - estimated_state
        - sensor_wrench
        - command_samples
        output_ports:
        - joint_torque

    Every `period` (Table II's Ts = 1 ms) it computes, in the world frame:

    - the tip's pose and velocity, from the joint positions and the pseudo-derivative
      velocity v^ = g s / (s + g) q (g of Table II);
    - the surface frame F the command carries, R_WF = [t, n x t, n] (its u tangent t
      and outward normal n; on the flat plate the identity);
    - the reference acceleration, translational part
      x''_ref = R_WF (Kp R_WF^T (x_cmd - x) + Kd R_WF^T (x'_cmd - x')) - Kf (f_cmd - f) n
      + x''_cmd, Table II's diagonal gains applied in the surface frame (its z along the
      normal), so that a force deficit accelerates the tool into the surface; f is the
      contact force along n from the sensor, less its zero, the mean it read over the
      first `sensor_tare_s` (the tool hovering in the air), as a real cell tares it;
    - the rotational part, towards R_WF R_FT: the tool's orientation in the surface frame
      that it had at initialization, held as the frame turns along the surface;
    - the joint acceleration q''_ref = J^-1 (x''_ref - J' q') for a 6-DOF arm; for a
      7-DOF arm J^+ (x''_ref - J' q') + (1 - J^+ J)(Kp_post (q_0 - q) - Kd_post q'),
      the posture q_0 of initialization held in the null space (J^+ = J^T (J J^T)^-1);
    - the friction compensation tau_f = -J_v^T f_t (`friction_feedforward` of it): f_t
      the contact force along the surface that the sensor reads, f = -R_WS f_S - m g +
      m x''_cmd less its part along n, low-passed at `friction_filter_hz`, in contact
      only (zero where `friction_feedforward` is 0, Table II's law);
    - the torque tau = I q''_ref + tau^_dis + tau_f (+ gravity, + the model's joint
      damping at v^), clamped to the effort limits (tau^_dis left out where
      `disturbance_observer` is off);
    - the disturbance torque estimate tau^_dis = g_d / (s + g_d) (tau - tau_f - I s q),
      whose own low-pass makes its velocity a pseudo-derivative at g_d; tau_f, like the
      damping, is left out of it, which would otherwise cancel it.

    Inputs:
    - ``estimated_state`` (2 n): q, v of the arm (only q is used, as from encoders).
    - ``sensor_wrench`` (6): the wrench the flange applies to the tool, at and in the
      sensor frame, (torque, force), as from a WristForceSensor.
    - ``command_samples``: the command trajectory (`CommandSamples`, rows
      `signals.Command`, as a TouchTrajectorySource gives it), evaluated at the update's
      time (`CommandSamples.constant` holds one command).

    State, all in the Context: the filter state (`controller_steps.STATE`: the tool's
    orientation in the surface frame, the tare, the task-space filters, the force
    integral, the surface estimate and the friction's low-pass, then the joint blocks
    `JOINT_BLOCKS`) and the torque. The arithmetic is `controller_steps`, one compiled
    kernel per step of the list above. An
    initialization event sets them from the measured joint positions and the first
    command: the filters at rest there, the posture and orientation held, the torque
    that holds the arm against gravity.
    """

    def __init__(
        self,
        *,
        control_plant: MultibodyPlant,
        tip_frame: Frame,
        sensor_frame: Frame,
        tool_mass_kg: float,
        gains: ControllerGains,
        period: float = 1e-3,
        offset: float = 0.0,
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
        if n not in (6, 7) or control_plant.num_velocities() != n:
            raise ValueError(f"a 6- or 7-DOF arm is needed, got {n} joints")
        if gains.nominal_inertia is None or len(gains.nominal_inertia) != n:
            raise ValueError(
                f"nominal_inertia needs {n} values, one per joint, got {gains.nominal_inertia}"
            )
        self._n = n
        self._effort = effort_limits(control_plant)
        self._damping = joint_damping(control_plant)  # the model's, per velocity
        self._chain = SerialChain.of(control_plant, tip_frame)
        # the sensor is rigid in the tip frame
        self._R_TS = self._plant.CalcRelativeTransform(
            self._plant_context, tip_frame, sensor_frame
        ).rotation()
        # input ports, in data-flow order
        self.state_input = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.wrench_input = self.DeclareVectorInputPort("sensor_wrench", 6)
        self.command_input = self.DeclareAbstractInputPort(
            "command_samples", AbstractValue.Make(CommandSamples.empty())
        )
        # discrete state: the filters and R_desired, and the torque
        q_default = control_plant.GetPositions(self._plant_context)
        self._filter_index = self.DeclareDiscreteState(self._filter_state_at_rest(q_default))
        self._torque_index = self.DeclareDiscreteState(self._holding_torque(q_default))
        self.torque_output = self.DeclareStateOutputPort("joint_torque", self._torque_index)
        self._precompute()
        self._warm_up_kernels(q_default)
        # events
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=offset, update=self._update
        )

    @property
    def filter_state_index(self) -> int:
        """The discrete-state group of the filters, R_desired and the tare."""
        return self._filter_index

    @property
    def torque_state_index(self) -> int:
        """The discrete-state group of the joint torque (the output)."""
        return self._torque_index

    def filter_block(self, state: np.ndarray, block: int) -> np.ndarray:
        """Joint block `Q_PREV`, `V_HAT`, `V_DOB`, `DOB_W` or `POSTURE` of a filter state
        vector (`controller_steps.JOINT_BLOCKS`)."""
        o = STATE.size + block * self._n
        return state[o : o + self._n]

    def held_rotation(self, state: np.ndarray) -> np.ndarray:
        """The tool's orientation in the surface frame R_FT (3 x 3) held by a filter
        state vector (on the flat plate, R_WTool)."""
        return state[STATE.R_FT : STATE.R_FT + 9].reshape(3, 3)

    def filter_state(
        self,
        q,
        v_hat,
        v_dob,
        w,
        R_FT,
        tare=(0.0, 0.0),
        posture=None,
        p_cmd=(0.0, 0.0, 0.0),
        p_tip=None,
    ) -> np.ndarray:
        """A filter state vector (`controller_steps.STATE`) from its parts (R_FT as a
        3 x 3 array; the tare as the sum of the force samples taken and their count; the
        posture q where None; the command's and the tip's velocity filters at rest at
        `p_cmd` and `p_tip`, the tip at the command where None)."""
        posture = q if posture is None else posture
        p_tip = p_cmd if p_tip is None else p_tip
        x = np.zeros(STATE.size + len(JOINT_BLOCKS) * self._n)
        x[STATE.R_FT : STATE.R_FT + 9] = np.asarray(R_FT).reshape(9)
        x[STATE.tare : STATE.tare + 2] = tare
        x[STATE.p_cmd : STATE.p_cmd + 3] = p_cmd
        x[STATE.p_tip : STATE.p_tip + 3] = p_tip
        x[STATE.slope_cov : STATE.slope_cov + 4] = (SURFACE_PRIOR * np.eye(2)).ravel()
        for block, values in ((Q_PREV, q), (V_HAT, v_hat), (V_DOB, v_dob), (DOB_W, w)):
            self.filter_block(x, block)[:] = values
        self.filter_block(x, POSTURE)[:] = posture
        return x

    def task_velocities(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The command's and the tip's filtered velocities (3 each) of a filter state."""
        return state[STATE.v_cmd : STATE.v_cmd + 3], state[STATE.v_tip : STATE.v_tip + 3]

    def with_task_velocities(self, state: np.ndarray, v_cmd, v_tip) -> np.ndarray:
        """`state` with the command's and the tip's filtered velocities set."""
        out = np.array(state, dtype=float)
        out[STATE.v_cmd : STATE.v_cmd + 3], out[STATE.v_tip : STATE.v_tip + 3] = v_cmd, v_tip
        return out

    def sensor_zero(self, state: np.ndarray) -> float:
        """The force [N] along the normal that the tare takes as the sensor's zero."""
        total, count = state[STATE.tare], state[STATE.tare + 1]
        return float(total / count) if count > 0 else 0.0

    def force_integral(self, state: np.ndarray) -> float:
        """The force error's integral [N s] of a filter state vector
        (`ControllerGains.force_integral_hz`)."""
        return float(state[STATE.force_integral])

    def surface_slope(self, state: np.ndarray) -> np.ndarray:
        """The work piece's estimated slopes along the surface's u and v of a filter
        state vector (`ControllerGains.surface_estimation`; zero until it touches)."""
        return np.array(state[STATE.slope : STATE.slope + 2])

    def disturbance_estimate(self, context) -> np.ndarray:
        """The DOB's current estimate of the disturbance torque, tau^_dis [N m]."""
        x = context.get_discrete_state(self._filter_index).get_value()
        M_n = nominal_mass_matrix(self.gains)
        return self.filter_block(x, DOB_W) - self._g_d * M_n @ self.filter_block(x, V_DOB)

    def _filter_state_at_rest(self, q, command=None) -> np.ndarray:
        self._plant.SetPositions(self._plant_context, q)
        R_WT = self._plant.CalcRelativeTransform(self._plant_context, self._world, self._tip)
        R_WF = np.eye(3) if command is None else surface_frame(command)
        p_cmd = np.zeros(3) if command is None else np.asarray(command)[span(Command, "x", "z")]
        zeros = np.zeros(self._n)
        return self.filter_state(
            q,
            zeros,
            zeros,
            zeros,
            R_WF.T @ R_WT.rotation().matrix(),
            p_cmd=p_cmd,
            p_tip=R_WT.translation(),
        )

    def _holding_torque(self, q) -> np.ndarray:
        if not self.gains.gravity_feedforward:
            return np.zeros(self._n)
        self._plant.SetPositions(self._plant_context, q)
        gravity = -self._plant.CalcGravityGeneralizedForces(self._plant_context)
        return np.clip(gravity, -self._effort, self._effort)

    def _initialize(self, context, discrete_state):
        q = self.state_input.Eval(context)[: self._n]
        command = self.command_input.Eval(context).at(context.get_time())
        discrete_state.set_value(self._filter_index, self._filter_state_at_rest(q, command))
        discrete_state.set_value(self._torque_index, self._holding_torque(q))

    def _update(self, context, discrete_state):
        # the arithmetic, the kinematics and the command's lookup included, is one
        # compiled kernel; only the ports are Python calls (docs/DESIGN.md, "The controller")
        command = self.command_input.Eval(context)
        x_next, tau = control_step(
            context.get_discrete_state(self._filter_index).get_value(),
            self.state_input.Eval(context),
            command.times,
            command.values,
            context.get_time(),
            self.wrench_input.Eval(context) if self._kf_z else self._zero_wrench,
            *self._kernel_constants,
        )
        discrete_state.set_value(self._filter_index, x_next)
        discrete_state.set_value(self._torque_index, tau)

    def _warm_up_kernels(self, q):
        # a kernel's first call with new argument types loads (or compiles) its machine
        # code: done here with the types the update passes, not in the first simulated
        # step. At a singular posture (such as the URDF's zeros) the solve raises after
        # the code is loaded, which is all this call is for.
        x = self._filter_state_at_rest(q)
        x.flags.writeable = False  # a context's state reads back read-only
        command = np.zeros(size(Command))
        command[index(Command, "tx")], command[index(Command, "nz")] = 1.0, 1.0
        samples = CommandSamples.constant(command)
        try:
            control_step(
                x,
                np.r_[q, np.zeros(self._n)],
                samples.times,
                samples.values,
                0.0,
                self._zero_wrench,
                *self._kernel_constants,
            )
        except np.linalg.LinAlgError:
            pass

    def _precompute(self):
        g, dt = self.gains, self._period
        g_v, g_d = 2 * np.pi * g.velocity_filter_hz, 2 * np.pi * g.dob_cutoff_hz
        self._g_d = g_d
        a, b = g_v * dt, g_d * dt
        self._filter_coefficients = np.array(
            [1 / (1 + a), a / dt / (1 + a), 1 / (1 + b), b / dt / (1 + b)]
        )
        self._kf_z = g.kf[2]
        self._torque_constants = _pack_constants(
            gains=g,
            R_TS=self._R_TS.matrix(),
            tool_mass_kg=self._tool_mass,
            dob_keep=1 / (1 + b),
            dob_gain=b,
            g_d=g_d,
            effort=self._effort,
            tare_samples=int(round(g.sensor_tare_s / dt)),
            posture=(g.posture_kp, g.posture_kd),
            velocity_filter=(self._filter_coefficients[0], self._filter_coefficients[1]),
            damping=self._damping,
            dt=dt,
        )
        self._zero_wrench = np.zeros(6)
        self._kernel_constants = (
            self._filter_coefficients,
            self._chain.arrays,
            bool(g.gravity_feedforward),
            self._torque_constants,
        )


def effort_limits(plant) -> np.ndarray:
    """Each of the plant's joint actuators' effort limit [N m], in actuator order."""
    return np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )


def joint_damping(plant) -> np.ndarray:
    """The viscous damping of each of the plant's one-velocity joints, by velocity index."""
    damping = np.zeros(plant.num_velocities())
    for i in plant.GetJointIndices():
        joint = plant.get_joint(i)
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.default_damping()
    return damping


def surface_frame(command) -> np.ndarray:
    """R_WF of a command: [t, n x t, n] from its tangent and normal, orthonormalized."""
    c = np.asarray(command)
    n = c[span(Command, "nx", "nz")] / np.linalg.norm(c[span(Command, "nx", "nz")])
    t = c[span(Command, "tx", "tz")] - np.dot(c[span(Command, "tx", "tz")], n) * n
    t /= np.linalg.norm(t)
    return np.c_[t, np.cross(n, t), n]


def _pack_constants(
    *,
    gains,
    R_TS,
    tool_mass_kg,
    dob_keep,
    dob_gain,
    g_d,
    effort,
    tare_samples=0,
    posture=(0, 0),
    velocity_filter=(1.0, 0.0),
    damping=0.0,
    dt=1e-3,
) -> np.ndarray:
    """The torque kernel's constants as one array, laid out as `controller_steps.GAINS`
    says (then the per-joint effort limits and damping, and the nominal inertia matrix)."""
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    n = len(effort)
    k = np.empty(GAINS.size + 2 * n + n * n)
    # Table II orders the gains (x, y, z, rx, ry, rz); Drake's spatial vectors are [w; v]
    k[GAINS.kp : GAINS.kp + 6] = np.r_[kp[3:], kp[:3]]
    k[GAINS.kd : GAINS.kd + 6] = np.r_[kd[3:], kd[:3]]
    k[GAINS.R_TS : GAINS.R_TS + 9] = np.asarray(R_TS).ravel()
    k[GAINS.kf_z] = gains.kf[2]
    k[GAINS.tool_mass] = tool_mass_kg
    k[GAINS.acc_ff] = float(gains.acceleration_feedforward)
    k[GAINS.dob_keep] = dob_keep
    k[GAINS.dob_gain] = dob_gain
    k[GAINS.g_d] = g_d
    k[GAINS.gravity_z] = GRAVITY_W[2]
    k[GAINS.dob_on] = float(gains.disturbance_observer)
    k[GAINS.tare_n] = float(tare_samples)
    k[GAINS.posture_kp], k[GAINS.posture_kd] = posture
    k[GAINS.task_keep], k[GAINS.task_gain] = velocity_filter
    # the integral moves the tool along the normal as a height error of at most
    # force_integral_limit_m would under Kp_z: Kf w_i I_max = Kp_z limit
    w_i = 2 * np.pi * gains.force_integral_hz
    k[GAINS.force_i] = w_i
    k[GAINS.force_i_max] = (
        kp[2] * gains.force_integral_limit_m / (gains.kf[2] * w_i) if w_i * gains.kf[2] else 0.0
    )
    k[GAINS.dt] = dt
    k[GAINS.contact_n] = CONTACT_THRESHOLD_N
    k[GAINS.surface_on] = float(gains.surface_estimation)
    k[GAINS.slope_max] = SLOPE_MAX
    k[GAINS.surface_keep] = 1.0 - dt / SURFACE_MEMORY_S
    k[GAINS.surface_p0] = SURFACE_PRIOR
    k[GAINS.surface_min_speed] = SURFACE_MIN_SPEED
    k[GAINS.surface_shrink] = SURFACE_SHRINK_SD * SURFACE_NOISE
    k[GAINS.friction_ff] = gains.friction_feedforward
    k[GAINS.friction_keep] = 1.0 / (1.0 + 2 * np.pi * gains.friction_filter_hz * dt)
    o = GAINS.size
    k[o : o + n] = effort
    k[o + n : o + 2 * n] = damping if gains.damping_feedforward else 0.0
    k[o + 2 * n :] = nominal_mass_matrix(gains).ravel()
    return k


def nominal_mass_matrix(gains) -> np.ndarray:
    """The DOB's nominal inertia as an n x n matrix: `ControllerGains.nominal_mass_matrix`,
    or the diagonal of `nominal_inertia`."""
    inertia = np.asarray(gains.nominal_inertia, dtype=float)
    if gains.nominal_mass_matrix is None:
        return np.diag(inertia)
    return np.asarray(gains.nominal_mass_matrix, dtype=float).reshape(len(inertia), -1)
