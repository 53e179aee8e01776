"""ImpedanceDobController: the paper's control system (Sec. III-E, Fig. 16, Table II)."""

from __future__ import annotations

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame
from pydrake.systems.framework import LeafSystem

from drake_systems.chain_kinematics import SerialChain, chain_kinematics
from drake_systems.command_samples import CommandSamples, command_at
from drake_systems.scenario import ControllerGains
from drake_systems.signals import Command, index, size
from drake_systems.wrist_force_sensor import GRAVITY_W
from hcvae.preprocess import CONTACT_THRESHOLD_N

# The command's fields, for the compiled kernel (numba reads module constants as literals)
_CMD_P, _CMD_V, _CMD_A = index(Command, "x"), index(Command, "vx"), index(Command, "ax")
_CMD_FZ, _CMD_T, _CMD_N = index(Command, "fz"), index(Command, "tx"), index(Command, "nx")
_CMD_W, _CMD_AL = index(Command, "wx"), index(Command, "alx")
_CMD_U = index(Command, "u")  # u, then v

# The filter state: blocks of n values (the joints) in this order, then R_FT (9: the
# tool's orientation in the surface frame, held), then the sensor tare (2: the sum of
# the force samples taken, and their count).
Q_PREV, V_HAT, V_DOB, DOB_W, POSTURE = 0, 1, 2, 3, 4
_STATE_BLOCKS = 5
_TARE = 9  # offset of the tare after the blocks
# offset of the task-space filters: the command's previous position (3) and velocity (3),
# the tip's previous position (3) and velocity (3)
_CMD_FILTER = 11
# offset of the force error's integral [N s] (`ControllerGains.force_integral_hz`)
_FORCE_INTEGRAL = _CMD_FILTER + 12
# offset of the surface estimate: the slopes along u and v (2), their covariance P (4,
# row-major) and the height correction accumulated along the path (1)
_SURFACE = _FORCE_INTEGRAL + 1
# offset of the sensed friction's low-pass (3, world frame) (`ControllerGains.friction_feedforward`)
_FRICTION = _SURFACE + 7

# The packed constants the torque kernel reads (`_pack_constants`): fixed-size fields
# first, then the per-joint ones.
_K_KP = 0  # (6) [rx, ry, rz, x, y, z], Drake's [w; v] order
_K_KD = 6  # (6) same order
_K_R_TS = 12  # (9) the sensor frame in the tip frame, row-major
_K_KF_Z = 21  # force gain along the surface normal
_K_TOOL_MASS = 22  # [kg]
_K_ACC_FF = 23  # 1.0 to feed the command's acceleration forward
_K_DOB_KEEP = 24  # 1 / (1 + g_d dt), the DOB low-pass's weight on its previous value
_K_DOB_GAIN = 25  # g_d dt
_K_G_D = 26  # g_d [rad/s]
_K_GRAVITY_Z = 27  # [m/s^2]
_K_DOB_ON = 28  # 1.0 to compensate the DOB's disturbance estimate, 0.0 to leave it out
_K_TARE_N = 29  # force samples averaged into the sensor's zero at the start (0: no tare)
_K_POSTURE_KP = 30  # the null-space posture gains (a 7-DOF arm's) [1/s^2]
_K_POSTURE_KD = 31  # [1/s]
_K_TASK_KEEP = 32  # the task-space pseudo-derivative at g: weight on its previous value
_K_TASK_GAIN = 33  # and on the position difference
_K_FORCE_I = 34  # the force error's integral gain, 2 pi force_integral_hz [1/s]
_K_FORCE_I_MAX = 35  # the integral's bound [N s] (force_integral_limit_m's worth)
_K_DT = 36  # the period [s]
_K_CONTACT_N = 37  # the force over which the tool counts as in contact [N]
_K_SURFACE_ON = 38  # 1.0 to estimate the work piece's slope and follow it
_K_SLOPE_MAX = 39  # the estimate's bound on each slope
_K_SURFACE_KEEP = 40  # its forgetting factor per step
_K_SURFACE_P0 = 41  # its prior variance of a slope, the bound on P's diagonal
_K_SURFACE_MIN_SPEED = 42  # the travel over which it learns [m/s]
_K_SURFACE_SHRINK = 43  # the slopes' shrinkage, in standard deviations (noise units)
_K_FRICTION_FF = 44  # the fraction of the sensed tangential contact force compensated
_K_FRICTION_KEEP = 45  # the friction low-pass's weight on its previous value
_K_INERTIA = 46  # (n) the DOB's nominal inertias, then (n) the effort limits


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

    State, all in the Context: the filter state (blocks `Q_PREV`, `V_HAT`, `V_DOB`,
    `DOB_W`, `POSTURE` of n values, then the tool's orientation in the surface frame
    R_FT, 9 values row-major, then the tare's sum and count) and the torque. An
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
        self._effort = np.array(
            [
                control_plant.get_joint_actuator(i).effort_limit()
                for i in control_plant.GetJointActuatorIndices()
            ]
        )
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
            period_sec=period, offset_sec=0.0, update=self._update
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
        """Block `Q_PREV`, `V_HAT`, `V_DOB` or `DOB_W` of a filter state vector."""
        return state[block * self._n : (block + 1) * self._n]

    def held_rotation(self, state: np.ndarray) -> np.ndarray:
        """The tool's orientation in the surface frame R_FT (3 x 3) held by a filter
        state vector (on the flat plate, R_WTool)."""
        o = _STATE_BLOCKS * self._n
        return state[o : o + 9].reshape(3, 3)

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
        """A filter state vector from its blocks (R_FT as a 3 x 3 array; the tare as the
        sum of the force samples taken and their count; the posture q where None; the
        command's and the tip's velocity filters at rest at `p_cmd` and `p_tip`, the tip
        at the command where None)."""
        posture = q if posture is None else posture
        p_tip = p_cmd if p_tip is None else p_tip
        return np.concatenate(
            (q, v_hat, v_dob, w, posture, np.asarray(R_FT).reshape(9), tare)
            + (p_cmd, np.zeros(3), p_tip, np.zeros(3), [0.0])
            + (np.zeros(2), (SURFACE_PRIOR * np.eye(2)).ravel(), [0.0])
            + (np.zeros(3),)
        )

    def task_velocities(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The command's and the tip's filtered velocities (3 each) of a filter state."""
        c = _STATE_BLOCKS * self._n + _CMD_FILTER
        return state[c + 3 : c + 6], state[c + 9 : c + 12]

    def with_task_velocities(self, state: np.ndarray, v_cmd, v_tip) -> np.ndarray:
        """`state` with the command's and the tip's filtered velocities set."""
        out = np.array(state, dtype=float)
        c = _STATE_BLOCKS * self._n + _CMD_FILTER
        out[c + 3 : c + 6], out[c + 9 : c + 12] = v_cmd, v_tip
        return out

    def sensor_zero(self, state: np.ndarray) -> float:
        """The force [N] along the world z that the tare takes as the sensor's zero."""
        o = _STATE_BLOCKS * self._n + _TARE
        return float(state[o] / state[o + 1]) if state[o + 1] > 0 else 0.0

    def force_integral(self, state: np.ndarray) -> float:
        """The force error's integral [N s] of a filter state vector
        (`ControllerGains.force_integral_hz`)."""
        return float(state[_STATE_BLOCKS * self._n + _FORCE_INTEGRAL])

    def surface_slope(self, state: np.ndarray) -> np.ndarray:
        """The work piece's estimated slopes along the surface's u and v of a filter
        state vector (`ControllerGains.surface_estimation`; zero until it touches)."""
        o = _STATE_BLOCKS * self._n + _SURFACE
        return np.array(state[o : o + 2])

    def disturbance_estimate(self, context) -> np.ndarray:
        """The DOB's current estimate of the disturbance torque, tau^_dis [N m]."""
        x = context.get_discrete_state(self._filter_index).get_value()
        inertia = np.asarray(self.gains.nominal_inertia)
        return self.filter_block(x, DOB_W) - self._g_d * inertia * self.filter_block(x, V_DOB)

    def _filter_state_at_rest(self, q, command=None) -> np.ndarray:
        self._plant.SetPositions(self._plant_context, q)
        R_WT = self._plant.CalcRelativeTransform(self._plant_context, self._world, self._tip)
        R_WF = np.eye(3) if command is None else surface_frame(command)
        p_cmd = np.zeros(3) if command is None else np.asarray(command)[_CMD_P : _CMD_P + 3]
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
        # compiled kernel; only the ports are Python calls (docs/DESIGN.md, "Step cost")
        command = self.command_input.Eval(context)
        x_next, tau = _control_step(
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
        command[_CMD_T], command[_CMD_N + 2] = 1.0, 1.0
        samples = CommandSamples.constant(command)
        try:
            _control_step(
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
    n = c[_CMD_N : _CMD_N + 3] / np.linalg.norm(c[_CMD_N : _CMD_N + 3])
    t = c[_CMD_T : _CMD_T + 3] - np.dot(c[_CMD_T : _CMD_T + 3], n) * n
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
    """The torque kernel's constants as one array, laid out as the `_K_*` offsets say."""
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    k = np.empty(_K_INERTIA + 3 * len(effort))
    # Table II orders the gains (x, y, z, rx, ry, rz); Drake's spatial vectors are [w; v]
    k[_K_KP : _K_KP + 6] = np.r_[kp[3:], kp[:3]]
    k[_K_KD : _K_KD + 6] = np.r_[kd[3:], kd[:3]]
    k[_K_R_TS : _K_R_TS + 9] = np.asarray(R_TS).ravel()
    k[_K_KF_Z] = gains.kf[2]
    k[_K_TOOL_MASS] = tool_mass_kg
    k[_K_ACC_FF] = float(gains.acceleration_feedforward)
    k[_K_DOB_KEEP] = dob_keep
    k[_K_DOB_GAIN] = dob_gain
    k[_K_G_D] = g_d
    k[_K_GRAVITY_Z] = GRAVITY_W[2]
    k[_K_DOB_ON] = float(gains.disturbance_observer)
    k[_K_TARE_N] = float(tare_samples)
    k[_K_POSTURE_KP], k[_K_POSTURE_KD] = posture
    k[_K_TASK_KEEP], k[_K_TASK_GAIN] = velocity_filter
    # the integral moves the tool along the normal as a height error of at most
    # force_integral_limit_m would under Kp_z: Kf w_i I_max = Kp_z limit
    w_i = 2 * np.pi * gains.force_integral_hz
    k[_K_FORCE_I] = w_i
    k[_K_FORCE_I_MAX] = (
        kp[2] * gains.force_integral_limit_m / (gains.kf[2] * w_i) if w_i * gains.kf[2] else 0.0
    )
    k[_K_DT] = dt
    k[_K_CONTACT_N] = CONTACT_THRESHOLD_N
    k[_K_SURFACE_ON] = float(gains.surface_estimation)
    k[_K_SLOPE_MAX] = SLOPE_MAX
    k[_K_SURFACE_KEEP] = 1.0 - dt / SURFACE_MEMORY_S
    k[_K_SURFACE_P0] = SURFACE_PRIOR
    k[_K_SURFACE_MIN_SPEED] = SURFACE_MIN_SPEED
    k[_K_SURFACE_SHRINK] = SURFACE_SHRINK_SD * SURFACE_NOISE
    k[_K_FRICTION_FF] = gains.friction_feedforward
    k[_K_FRICTION_KEEP] = 1.0 / (1.0 + 2 * np.pi * gains.friction_filter_hz * dt)
    n = len(effort)
    k[_K_INERTIA : _K_INERTIA + n] = gains.nominal_inertia
    k[_K_INERTIA + n : _K_INERTIA + 2 * n] = effort
    k[_K_INERTIA + 2 * n :] = damping if gains.damping_feedforward else 0.0
    return k


# The arithmetic of one update, compiled, element by element: an update written with
# numpy on 6-vectors makes some forty calls that each cost more than their arithmetic
# (docs/DESIGN.md). The order of operations is that of the class docstring.


@numba.njit(cache=True)
def _control_step(x, state, times, values, t, wrench, filter_c, chain, gravity_on, k):
    """One update at time t: the command there (`command_at` of the trajectory's knots),
    the filters, the kinematics at (q, v^) (`chain`: a SerialChain's arrays,
    `chain_kinematics`), the torque; returns the next filter state and the clamped
    torque."""
    cmd = command_at(times, values, t)
    filters = _filter_step(x, state, filter_c)
    n = state.shape[0] // 2
    links, axes, tip, masses, coms, gravity, index = chain
    X_WT, J, bias, tau_gravity = chain_kinematics(
        filters[:n], filters[n : 2 * n], links, axes, tip, masses, coms, gravity, index
    )
    if not gravity_on:
        tau_gravity[:] = 0.0
    return _torque_step(x, filters, cmd, wrench, X_WT, J, bias, tau_gravity, k)


@numba.njit(cache=True)
def _filter_step(x, state, c):
    """(q, v^, v^_d) of this step, from the filter state x and the measured state (q, v):
    the pseudo-derivative velocities at g and g_d, backward Euler (c = their
    coefficients on the previous value and on the position difference)."""
    n = state.shape[0] // 2
    out = np.empty(3 * n)
    for i in range(n):
        dq = state[i] - x[Q_PREV * n + i]
        out[i] = state[i]
        out[n + i] = c[0] * x[V_HAT * n + i] + c[1] * dq
        out[2 * n + i] = c[2] * x[V_DOB * n + i] + c[3] * dq
    return out


@numba.njit(cache=True)
def _torque_step(x, filters, cmd, wrench, X_WT, J, bias, tau_gravity, k):
    """The next filter state and the clamped torque (k: see `_pack_constants`)."""
    n = J.shape[1]
    R_WT, p_WT = X_WT[:, :3], X_WT[:, 3]
    q = filters[:n]
    v_hat = filters[n : 2 * n]
    v_dob = filters[2 * n : 3 * n]
    w = x[DOB_W * n : (DOB_W + 1) * n]
    posture = x[POSTURE * n : (POSTURE + 1) * n]
    o = _STATE_BLOCKS * n
    R_FT = x[o : o + 9].reshape(3, 3)
    kp, kd = k[_K_KP : _K_KP + 6], k[_K_KD : _K_KD + 6]
    R_TS = k[_K_R_TS : _K_R_TS + 9].reshape(3, 3)
    inertia, effort = k[_K_INERTIA : _K_INERTIA + n], k[_K_INERTIA + n : _K_INERTIA + 2 * n]
    damping = k[_K_INERTIA + 2 * n : _K_INERTIA + 3 * n]
    kf_z, cd0, b, g_d = k[_K_KF_Z], k[_K_DOB_KEEP], k[_K_DOB_GAIN], k[_K_G_D]
    dob_on = k[_K_DOB_ON]
    # the surface frame R_WF = [t, n x t, n] the command carries, orthonormalized
    nrm = cmd[_CMD_N : _CMD_N + 3] / np.sqrt(np.sum(cmd[_CMD_N : _CMD_N + 3] ** 2))
    tan = cmd[_CMD_T : _CMD_T + 3] - np.sum(cmd[_CMD_T : _CMD_T + 3] * nrm) * nrm
    tan = tan / np.sqrt(np.sum(tan**2))
    R_WF = np.empty((3, 3))
    for i in range(3):
        R_WF[i, 0] = tan[i]
        R_WF[i, 2] = nrm[i]
    R_WF[0, 1] = nrm[1] * tan[2] - nrm[2] * tan[1]
    R_WF[1, 1] = nrm[2] * tan[0] - nrm[0] * tan[2]
    R_WF[2, 1] = nrm[0] * tan[1] - nrm[1] * tan[0]
    # the tip's spatial velocity V = J v^, [w; v]
    # the tip's angular velocity, J_w v^ (its translational velocity is filtered in task
    # space below)
    omega = np.zeros(3)
    for i in range(3):
        for j in range(n):
            omega[i] += J[i, j] * v_hat[j]
    # the rotation error, vee(R - R^T) / 2 of R = R_desired R_WT^T, R_desired = R_WF R_FT
    R_des = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for m in range(3):
                R_des[i, j] += R_WF[i, m] * R_FT[m, j]
    R = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for m in range(3):
                R[i, j] += R_des[i, m] * R_WT[j, m]
    e_rot = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    # the contact force on the tool from the sensor's force f_S, in the world,
    # f_W = -R_WT R_TS f_S - m g (gravity along the world z), and along n, f_n = n . f_W
    # (without force feedback the sensor is not read)
    tare_sum, tare_count = x[o + _TARE], x[o + _TARE + 1]
    force_integral = x[o + _FORCE_INTEGRAL]
    f_W = np.zeros(3)
    f_n = 0.0
    if kf_z != 0.0:
        f_W[2] = -k[_K_TOOL_MASS] * k[_K_GRAVITY_Z]
        for i in range(3):
            for j in range(3):
                r = 0.0
                for m in range(3):
                    r += R_WT[i, m] * R_TS[m, j]
                f_W[i] -= r * wrench[3 + j]
        f_n = f_W[0] * nrm[0] + f_W[1] * nrm[1] + f_W[2] * nrm[2]
        # the tare: the first samples, the tool in the air, are the sensor's zero
        if tare_count < k[_K_TARE_N]:
            tare_sum += f_n
            tare_count += 1.0
        if tare_count > 0.0:
            f_n -= tare_sum / tare_count
    in_contact = cmd[_CMD_FZ] > 0.0 and f_n > k[_K_CONTACT_N]
    # the sensed friction: f_W with the tool's inertia at the command's acceleration
    # taken out, less its part along n
    f_t = np.zeros(3)
    if k[_K_FRICTION_FF] != 0.0 and kf_z != 0.0 and in_contact:
        for i in range(3):
            f_t[i] = f_W[i] + k[_K_TOOL_MASS] * cmd[_CMD_A + i]
        f_dot_n = f_t[0] * nrm[0] + f_t[1] * nrm[1] + f_t[2] * nrm[2]
        for i in range(3):
            f_t[i] = k[_K_FRICTION_FF] * (f_t[i] - f_dot_n * nrm[i])
    # its low-pass (backward Euler), towards zero out of contact
    keep_f = k[_K_FRICTION_KEEP]
    for i in range(3):
        f_t[i] = keep_f * x[o + _FRICTION + i] + (1.0 - keep_f) * f_t[i]
    # the command's and the tip's velocities through the pseudo-derivative at g, in task
    # space: J v^ of the joints' lagging v^ misreads the tip's velocity by about J' q' of
    # the lag wherever J changes fast (the tool turning along a curved surface: mm/s,
    # which Table II's normal Kd of 200 turns into a millimetre of error)
    c = o + _CMD_FILTER
    v_cmd, v_tip = np.empty(3), np.empty(3)
    for m in range(3):
        v_cmd[m] = k[_K_TASK_KEEP] * x[c + 3 + m] + k[_K_TASK_GAIN] * (cmd[_CMD_P + m] - x[c + m])
        v_tip[m] = k[_K_TASK_KEEP] * x[c + 9 + m] + k[_K_TASK_GAIN] * (p_WT[m] - x[c + 6 + m])
    # the translational errors in the surface frame, R_WF^T e
    e_p, e_v = np.zeros(3), np.zeros(3)
    for i in range(3):
        for m in range(3):
            e_p[i] += R_WF[m, i] * (cmd[_CMD_P + m] - p_WT[m])
            e_v[i] += R_WF[m, i] * (v_cmd[m] - v_tip[m])
    # the work piece's slope under the tool, estimated where it touches, corrects the
    # command's normal height and velocity (`ControllerGains.surface_estimation`)
    slope = x[o + _SURFACE : o + _SURFACE + 2].copy()
    P = x[o + _SURFACE + 2 : o + _SURFACE + 6].copy().reshape(2, 2)
    lift = x[o + _SURFACE + 6]  # the height correction accumulated along the path
    if k[_K_SURFACE_ON] != 0.0:
        # the command's velocity along the surface's u and v tangents
        phi = np.zeros(2)
        for m in range(3):
            phi[0] += R_WF[m, 0] * v_cmd[m]
            phi[1] += R_WF[m, 1] * v_cmd[m]
        if in_contact and phi[0] ** 2 + phi[1] ** 2 > k[_K_SURFACE_MIN_SPEED] ** 2:
            # recursive least squares, with forgetting, of the tip's velocity along the
            # normal (relative to the command's) on the command's along the surface:
            # in contact it is the surface's slope times the tool's travel
            Pphi = P @ phi
            gain = Pphi / (k[_K_SURFACE_KEEP] + phi @ Pphi)
            slope += gain * (-e_v[2] - phi @ slope)
            for i in range(2):
                for j in range(2):
                    P[i, j] = (P[i, j] - gain[i] * Pphi[j]) / k[_K_SURFACE_KEEP]
            P = 0.5 * (P + P.T)
            for i in range(2):  # no wind-up where the motion does not excite a slope
                if P[i, i] > k[_K_SURFACE_P0]:  # D P D, P_ii down to the prior's
                    scale = np.sqrt(k[_K_SURFACE_P0] / P[i, i])
                    P[i, :] *= scale
                    P[:, i] *= scale
                slope[i] = min(max(slope[i], -k[_K_SLOPE_MAX]), k[_K_SLOPE_MAX])
        # the surface's rise under the tool's travel, in the air too: after the first
        # stroke the next one lands where the estimated plane says; each slope shrunk
        # towards zero by its own uncertainty (a flat work piece's estimate is noise)
        rise = 0.0
        for i in range(2):
            margin = k[_K_SURFACE_SHRINK] * np.sqrt(P[i, i])
            rise += np.sign(slope[i]) * max(abs(slope[i]) - margin, 0.0) * phi[i]
        lift += k[_K_DT] * rise
        e_v[2] += rise
        e_p[2] += lift
    a_F = np.empty(3)
    for i in range(3):
        a_F[i] = kp[3 + i] * e_p[i] + kd[3 + i] * e_v[i]
    # the reference acceleration [rotational; translational]
    a_ref = np.empty(6)
    for i in range(3):
        a_ref[i] = (
            kp[i] * e_rot[i]
            + kd[i] * (cmd[_CMD_W + i] - omega[i])
            - bias[i]
            + k[_K_ACC_FF] * cmd[_CMD_AL + i]
        )
        a_ref[3 + i] = (
            R_WF[i, 0] * a_F[0]
            + R_WF[i, 1] * a_F[1]
            + R_WF[i, 2] * a_F[2]
            - bias[3 + i]
            + k[_K_ACC_FF] * cmd[_CMD_A + i]
        )
    if kf_z != 0.0:
        # the force error's integral, while a force is commanded and the tool is in
        # contact (not while it approaches: that would wind up into an impact); zero
        # with the tool up
        if cmd[_CMD_FZ] <= 0.0:
            force_integral = 0.0
        elif in_contact:
            force_integral += k[_K_DT] * (cmd[_CMD_FZ] - f_n)
            force_integral = min(max(force_integral, -k[_K_FORCE_I_MAX]), k[_K_FORCE_I_MAX])
        for i in range(3):
            a_ref[3 + i] -= kf_z * (cmd[_CMD_FZ] - f_n + k[_K_FORCE_I] * force_integral) * nrm[i]
    if n == 6:
        qdd_ref = np.linalg.solve(J, a_ref)
    else:
        # J^+ a + (1 - J^+ J) a_post, J^+ = J^T (J J^T)^-1
        JJt = J @ J.T
        qdd_ref = J.T @ np.linalg.solve(JJt, a_ref)
        a_post = k[_K_POSTURE_KP] * (posture - q) - k[_K_POSTURE_KD] * v_hat
        qdd_ref += a_post - J.T @ np.linalg.solve(JJt, J @ a_post)
    # the torque with disturbance compensation, clamped; then the DOB's low-pass state:
    # w = g_d / (s + g_d) (tau_m + g_d I v^_d), tau^_dis = w - g_d I v^_d, with tau_m the
    # torque less the model's gravity compensation (backward Euler)
    # (element by element, as in `chain_kinematics`: a slice assignment compiles a shape
    # check with a formatted message, seconds of each cold compile)
    x_next = x.copy()
    for i in range(3 * n):
        x_next[i] = filters[i]
    x_next[o + _TARE] = tare_sum
    x_next[o + _TARE + 1] = tare_count
    x_next[o + _FORCE_INTEGRAL] = force_integral
    for i in range(2):
        x_next[o + _SURFACE + i] = slope[i]
        for j in range(2):
            x_next[o + _SURFACE + 2 + 2 * i + j] = P[i, j]
    x_next[o + _SURFACE + 6] = lift
    for i in range(3):
        x_next[o + _FRICTION + i] = f_t[i]
    for m in range(3):
        x_next[c + m] = cmd[_CMD_P + m]
        x_next[c + 3 + m] = v_cmd[m]
        x_next[c + 6 + m] = p_WT[m]
        x_next[c + 9 + m] = v_tip[m]
    tau = np.empty(n)
    for i in range(n):
        g_i_v = g_d * inertia[i] * v_dob[i]
        tau_damping = damping[i] * v_hat[i]  # the model's joint damping, compensated
        # the sensed friction, compensated through J_v^T (-f_t); like the damping, it is
        # kept out of the DOB's input, which would otherwise compensate it a second time
        tau_friction = 0.0
        for m in range(3):
            tau_friction -= J[3 + m, i] * f_t[m]
        t = (
            inertia[i] * qdd_ref[i]
            + dob_on * (w[i] - g_i_v)
            - tau_gravity[i]
            + tau_damping
            + tau_friction
        )
        t = min(max(t, -effort[i]), effort[i])
        tau[i] = t
        x_next[DOB_W * n + i] = cd0 * (
            w[i] + b * (t + tau_gravity[i] - tau_damping - tau_friction + g_i_v)
        )
    return x_next, tau
