"""HardwareGuard: the last system before a real arm's torque command, and the one that
stops the arm."""

from __future__ import annotations

import math

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from drake_systems.chain_kinematics import SerialChain, chain_kinematics
from drake_systems.impedance_dob_controller import effort_limits
from drake_systems.wrist_force_sensor import GRAVITY_W

# Why the guard stopped, by its code in the `stop` output (0: running)
STOP_REASONS = (
    None,
    "no status from the robot for {value:.1f} ms",
    "no message from the wrist force sensor for {value:.1f} ms",
    "the controller's torque command is not finite (NaN); it was not sent",
    "the controller's torque command exceeds joint {joint}'s limit ({value:.1f} N m); it was "
    "not sent",
    "the contact force {value:.2f} N is over the safety limit",
    "the tip left the workspace box by {value:.1f} mm",
    "the robot's status is not finite",
    "the wrist force sensor's reading is not finite",
    "the control loop fell {value:.1f} ms behind real time",
)
(
    _RUNNING,
    STATUS_SILENT,
    SENSOR_SILENT,
    TORQUE_NAN,
    TORQUE_LIMIT,
    FORCE_LIMIT,
    WORKSPACE,
    STATE_NAN,
    WRENCH_NAN,
    LATE,
) = range(len(STOP_REASONS))
# the discrete state: stopped, reason, the stop's time, its value and joint, the last
# status time seen and when it was seen, the same for the sensor
_STOPPED, _REASON, _T_STOP, _VALUE, _JOINT, _STATUS, _STATUS_SEEN, _SENSOR, _SENSOR_SEEN = range(9)


@numba.njit(cache=True)
def _torque_check(tau, limits):
    """(reason, value, joint) of the torque: finite and within each joint's limit."""
    for j in range(tau.shape[0]):
        if not math.isfinite(tau[j]):
            return TORQUE_NAN, math.nan, 0
    for j in range(tau.shape[0]):
        if abs(tau[j]) > limits[j]:
            return TORQUE_LIMIT, tau[j], j
    return _RUNNING, 0.0, 0


@numba.njit(cache=True)
def _state_checks(
    state, wrench, R_TS, tool_mass, force_limit, box, links, axes, tip, masses, coms, g, index
):
    """(reason, value, joint) of the measured state and wrench: finite, the contact force
    (the sensor's, the tool's weight removed) under the limit, the tip inside the box.
    One compiled call: through numpy, each small array operation's overhead made these
    checks the costliest system of the real-time loop."""
    for x in state:
        if not math.isfinite(x):
            return STATE_NAN, math.nan, 0
    for x in wrench:
        if not math.isfinite(x):
            return WRENCH_NAN, math.nan, 0
    n = axes.shape[0]
    X_WT, _, _, _ = chain_kinematics(
        state[:n], np.zeros(n), links, axes, tip, masses, coms, g, index
    )
    force2 = 0.0
    for i in range(3):  # f = -R_WT R_TS f_S - m g, `contact_force_W` written out
        f = 0.0
        for k in range(3):
            R_WS_ik = X_WT[i, 0] * R_TS[0, k] + X_WT[i, 1] * R_TS[1, k] + X_WT[i, 2] * R_TS[2, k]
            f -= R_WS_ik * wrench[3 + k]
        f -= tool_mass * GRAVITY_W[i]
        force2 += f * f
    force = math.sqrt(force2)
    if force > force_limit:
        return FORCE_LIMIT, force, 0
    outside = -math.inf
    for i in range(3):
        outside = max(outside, box[i] - X_WT[i, 3], X_WT[i, 3] - box[3 + i])
    if outside > 0:
        return WORKSPACE, 1e3 * outside, 0
    return _RUNNING, 0.0, 0


def stop_message(reason: int, value: float, joint: int) -> str | None:
    """The line a stop of code `reason` prints."""
    text = STOP_REASONS[int(reason)]
    return None if text is None else text.format(value=value, joint=int(joint) + 1)


class HardwareGuard(LeafSystem):
    """Passes the controller's joint torque to the robot's command sender while the run
    is safe, and zero extra torque (the driver's gravity compensation alone, which holds
    the arm) from the first period that is not, for the rest of the run.

    .. pydrake_system::

        name: HardwareGuard
        input_ports:
        - joint_torque
        - estimated_state
        - sensor_wrench
        - status
        - sensor_time
        output_ports:
        - joint_torque_command
        - stop

    Each period it checks, in this order: the torque (finite, within each joint's
    effort limit: a bad command is never sent, not even once), the status (finite, and
    a new one within `status_timeout_s`), the sensor (the same, `sensor_timeout_s`), the
    contact force (the sensor's, the tool's weight removed, under `force_limit_n`) and the
    tip (inside the workspace box, from the measured joints). The torque check acts on
    the output itself, in the same step; the others latch the stop at the period's
    update, so the torque is zero from the next command on (one period). ``stop`` is
    (stopped, reason code of `STOP_REASONS`, time, value, joint).

    ``status`` is the robot's status message as Python decodes it (`status_type`, any
    LCM type with a ``utime``): a new ``utime`` is a new status.

    The timeouts start at the first status and sensor message the guard sees: the run
    starts after both (`hcvae_app.hardware`).
    """

    def __init__(
        self,
        *,
        control_plant,
        tip_frame,
        sensor_frame,
        tool_mass_kg: float,
        force_limit_n: float,
        box_lo_W,
        box_hi_W,
        status_type,
        status_timeout_s: float,
        sensor_timeout_s: float,
        period: float = 1e-3,
        offset: float = 0.0,
    ):
        super().__init__()
        n = control_plant.num_positions()
        self._n = n
        self._limits = effort_limits(control_plant)
        self._chain = SerialChain.of(control_plant, tip_frame)
        context = control_plant.CreateDefaultContext()
        self._R_TS = control_plant.CalcRelativeRotationMatrix(
            context, tip_frame, sensor_frame
        ).matrix()
        self._tool_mass = float(tool_mass_kg)
        self._force_limit = float(force_limit_n)
        self._status_timeout, self._sensor_timeout = (
            float(status_timeout_s),
            float(sensor_timeout_s),
        )
        # input ports, in data-flow order
        self.torque_input = self.DeclareVectorInputPort("joint_torque", n)
        self.state_input = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self.wrench_input = self.DeclareVectorInputPort("sensor_wrench", 6)
        self.status_input = self.DeclareAbstractInputPort(
            "status", AbstractValue.Make(status_type())
        )
        self.sensor_time_input = self.DeclareVectorInputPort("sensor_time", 1)
        self._box = self.DeclareNumericParameter(
            BasicVector(np.r_[np.asarray(box_lo_W, float), np.asarray(box_hi_W, float)])
        )
        initial = np.zeros(9)
        initial[[_STATUS, _STATUS_SEEN, _SENSOR, _SENSOR_SEEN]] = -math.inf
        self._state = self.DeclareDiscreteState(initial)
        # each output computed again only when what it reads changes (not every step)
        state = self.discrete_state_ticket(self._state)
        self.torque_output = self.DeclareVectorOutputPort(
            "joint_torque_command",
            n,
            self._calc_torque,
            prerequisites_of_calc={self.input_port_ticket(self.torque_input.get_index()), state},
        )
        self.stop_output = self.DeclareVectorOutputPort(
            "stop", 5, self._calc_stop, prerequisites_of_calc={state}
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)

    def set_workspace_box(self, context, lo_W, hi_W) -> None:
        """The box the tip must stay in [m] (the run widens it to the approach's start)."""
        context.get_mutable_numeric_parameter(self._box).SetFromVector(np.r_[lo_W, hi_W])

    def stop(self, context, reason: int, value: float = math.nan) -> None:
        """Stops the arm from outside (the run's own checks, e.g. `LATE`): zero extra
        torque from the next command on."""
        x = context.get_mutable_discrete_state(self._state).get_mutable_value()
        if not x[_STOPPED]:
            x[[_STOPPED, _REASON, _T_STOP, _VALUE, _JOINT]] = (
                1.0,
                reason,
                context.get_time(),
                value,
                0,
            )

    def stopped(self, context) -> bool:
        return bool(context.get_discrete_state(self._state).get_value()[_STOPPED])

    def stop_state(self, context) -> np.ndarray:
        """(stopped, reason, time, value, joint) of `context`."""
        x = context.get_discrete_state(self._state).get_value()
        return x[[_STOPPED, _REASON, _T_STOP, _VALUE, _JOINT]].copy()

    def _torque_fault(self, tau: np.ndarray) -> tuple[int, float, int]:
        return _torque_check(np.ascontiguousarray(tau, dtype=float), self._limits)

    def _status_time(self, context) -> float:
        return self.status_input.Eval(context).utime * 1e-6

    def _sensor_time(self, context) -> float:
        return float(self.sensor_time_input.Eval(context)[0])

    def _calc_torque(self, context, output: BasicVector):
        x = context.get_discrete_state(self._state).get_value()
        tau = self.torque_input.Eval(context)
        if x[_STOPPED] or self._torque_fault(tau)[0]:
            output.SetFromVector(np.zeros(self._n))
        else:
            output.SetFromVector(tau)

    def _calc_stop(self, context, output: BasicVector):
        output.SetFromVector(self.stop_state(context))

    def _fault(self, context, x: np.ndarray, t: float) -> tuple[int, float, int]:
        """The first fault of this period (`_RUNNING` for none); updates the times seen."""
        reason = self._torque_fault(self.torque_input.Eval(context))
        if reason[0]:
            return reason
        for slot, seen, port, timeout, silent in (
            (_STATUS, _STATUS_SEEN, self._status_time, self._status_timeout, STATUS_SILENT),
            (_SENSOR, _SENSOR_SEEN, self._sensor_time, self._sensor_timeout, SENSOR_SILENT),
        ):
            stamp = port(context)
            if stamp != x[slot]:
                x[slot], x[seen] = stamp, t
            elif t - x[seen] > timeout:
                return silent, 1e3 * (t - x[seen]), 0
        return _state_checks(
            self.state_input.Eval(context),
            self.wrench_input.Eval(context),
            self._R_TS,
            self._tool_mass,
            self._force_limit,
            context.get_numeric_parameter(self._box).get_value(),
            *self._chain.arrays,
        )

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        if not x[_STOPPED]:
            t = context.get_time()
            reason, value, joint = self._fault(context, x, t)
            if reason:
                x[[_STOPPED, _REASON, _T_STOP, _VALUE, _JOINT]] = (1.0, reason, t, value, joint)
        discrete_state.get_mutable_vector(self._state).SetFromVector(x)
        return EventStatus.Succeeded()
