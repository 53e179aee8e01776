"""The impedance/DOB controller's arithmetic, compiled: its state and constants laid out
by name, and one update split into its steps (`ImpedanceDobController` calls
`control_step` every period).

An update written with numpy on 6-vectors makes some forty calls that each cost more
than their arithmetic (docs/DESIGN.md, "The controller"), so every step here is a numba
kernel written element by element (a slice assignment would compile a shape check with a
formatted message, seconds of each cold compile). The layouts are named tuples of
offsets, which numba reads as constants.

Frames and units: W the world, T the tool's tip, S the wrist sensor, F the surface frame
the command carries ([t, n x t, n]: its u tangent, the across direction, the outward
normal). Positions [m], forces [N], torques [N m]; Drake's spatial vectors are
[rotational; translational].

Data flow of `torque_step`:

    command --> surface_frame R_WF --> rotation_error e_rot ---------------------+
    wrench  --> sensed_force f_n (tare) --> friction_force f_t --------------+   |
    q, p_WT --> task_velocities v_cmd, v_tip --> surface_estimate (e_p, e_v) |   |
                                             --> reference_acceleration a_ref <--+
                                             --> force_loop (Kf along n) --> a_ref
    J       --> joint_acceleration q''_ref --> torque_and_dob tau, DOB state
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np

from drake_systems.chain_kinematics import chain_kinematics
from drake_systems.command_samples import command_at
from drake_systems.signals import Command, Wrench, index


def _layout(name: str, fields: tuple[tuple[str, int], ...]):
    """A named tuple of each field's offset, in order, and ``size``, their total."""
    offsets, at = {}, 0
    for field, count in fields:
        offsets[field] = at
        at += count
    return namedtuple(name, [*offsets, "size"])(**offsets, size=at)


# The filter state, all in the Context: fixed-size fields, then `JOINT_BLOCKS` blocks of
# n values (one per joint) from offset STATE.size.
STATE = _layout(
    "State",
    (
        ("R_FT", 9),  # the tool's orientation in the surface frame, held, row-major
        ("tare", 2),  # the sensor tare: the sum of the force samples taken, their count
        ("p_cmd", 3),  # the command's previous position and filtered velocity
        ("v_cmd", 3),
        ("p_tip", 3),  # the tip's previous position and filtered velocity
        ("v_tip", 3),
        ("force_integral", 1),  # the force error's integral [N s]
        ("slope", 2),  # the surface estimate: the slopes along u and v,
        ("slope_cov", 4),  # their covariance P (row-major),
        ("lift", 1),  # and the height correction accumulated along the path [m]
        ("friction", 3),  # the sensed friction's low-pass, world frame [N]
    ),
)
# the joint blocks: the previous joint positions, the pseudo-derivative velocities at g
# and at g_d, the DOB's low-pass state, the null-space posture held (7-DOF arms)
JOINT_BLOCKS = ("q_prev", "v_hat", "v_dob", "dob_w", "posture")
Q_PREV, V_HAT, V_DOB, DOB_W, POSTURE = range(len(JOINT_BLOCKS))

# The constants the kernel reads: fixed-size fields, then the per-joint effort limits
# and damping compensated (n each) from offset GAINS.size, then the nominal inertia as
# an n x n matrix (row-major; diagonal for Table II's per-joint DOB).
GAINS = _layout(
    "Gains",
    (
        ("kp", 6),  # [rx, ry, rz, x, y, z], Drake's [w; v] order [1/s^2]
        ("kd", 6),  # the same order [1/s]
        ("R_TS", 9),  # the sensor frame in the tip frame, row-major
        ("kf_z", 1),  # the force gain along the surface normal
        ("tool_mass", 1),  # [kg]
        ("acc_ff", 1),  # 1.0 to feed the command's acceleration forward
        ("dob_keep", 1),  # 1 / (1 + g_d dt), the DOB low-pass's weight on its past
        ("dob_gain", 1),  # g_d dt
        ("g_d", 1),  # [rad/s]
        ("gravity_z", 1),  # [m/s^2]
        ("dob_on", 1),  # 1.0 to compensate the DOB's disturbance estimate
        ("tare_n", 1),  # force samples averaged into the sensor's zero (0: no tare)
        ("posture_kp", 1),  # the null-space posture gains [1/s^2]
        ("posture_kd", 1),  # [1/s]
        ("task_keep", 1),  # the task-space pseudo-derivative at g: weight on its past
        ("task_gain", 1),  # and on the position difference
        ("force_i", 1),  # the force error's integral gain, 2 pi force_integral_hz [1/s]
        ("force_i_max", 1),  # the integral's bound [N s]
        ("dt", 1),  # the period [s]
        ("contact_n", 1),  # the force over which the tool counts as in contact [N]
        ("surface_on", 1),  # 1.0 to estimate the work piece's slope and follow it
        ("slope_max", 1),  # the estimate's bound on each slope
        ("surface_keep", 1),  # its forgetting factor per step
        ("surface_p0", 1),  # its prior variance of a slope, the bound on P's diagonal
        ("surface_min_speed", 1),  # the travel over which it learns [m/s]
        ("surface_shrink", 1),  # the slopes' shrinkage, in noise units
        ("friction_ff", 1),  # the fraction of the sensed friction compensated
        ("friction_keep", 1),  # the friction low-pass's weight on its past
    ),
)

# The command's fields (`signals.Command`)
_CMD_P, _CMD_V, _CMD_A = index(Command, "x"), index(Command, "vx"), index(Command, "ax")
_CMD_FZ, _CMD_T, _CMD_N = index(Command, "fz"), index(Command, "tx"), index(Command, "nx")
_CMD_W, _CMD_AL = index(Command, "wx"), index(Command, "alx")
_WRENCH_F = index(Wrench, "fx")  # the sensor's force, after its torque


@numba.njit(cache=True)
def control_step(x, state, times, values, t, wrench, filter_c, chain, gravity_on, k):
    """One update at time t: the command there (`command_at` of the trajectory's knots),
    the filters, the kinematics at (q, v^) (`chain`: a SerialChain's arrays,
    `chain_kinematics`), the torque; returns the next filter state and the clamped
    torque."""
    cmd = command_at(times, values, t)
    filters = filter_step(x, state, filter_c)
    n = state.shape[0] // 2
    links, axes, tip, masses, coms, gravity, idx = chain
    X_WT, J, bias, tau_gravity = chain_kinematics(
        filters[:n], filters[n : 2 * n], links, axes, tip, masses, coms, gravity, idx
    )
    if not gravity_on:
        tau_gravity[:] = 0.0
    return torque_step(x, filters, cmd, wrench, X_WT, J, bias, tau_gravity, k)


@numba.njit(cache=True)
def filter_step(x, state, c):
    """(q, v^, v^_d) of this step, from the filter state x and the measured state (q, v):
    the pseudo-derivative velocities at g and g_d, backward Euler (c = their
    coefficients on the previous value and on the position difference)."""
    n = state.shape[0] // 2
    o = STATE.size
    out = np.empty(3 * n)
    for i in range(n):
        dq = state[i] - x[o + Q_PREV * n + i]
        out[i] = state[i]
        out[n + i] = c[0] * x[o + V_HAT * n + i] + c[1] * dq
        out[2 * n + i] = c[2] * x[o + V_DOB * n + i] + c[3] * dq
    return out


@numba.njit(cache=True)
def surface_frame(cmd):
    """R_WF = [t, n x t, n] of the command's tangent and normal, orthonormalized; and n."""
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
    return R_WF, nrm


@numba.njit(cache=True)
def rotation_error(R_WF, R_FT, R_WT):
    """vee(R - R^T) / 2 of R = R_desired R_WT^T, R_desired = R_WF R_FT."""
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
    return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


@numba.njit(cache=True)
def sensed_force(x, wrench, R_WT, nrm, k):
    """The contact force on the tool from the sensor's force f_S, in the world,
    f_W = -R_WT R_TS f_S - m g (gravity along the world z), and along n, f_n = n . f_W
    less the sensor's zero: the mean of the first `tare_n` samples (the tool in the air).
    Returns (f_W, f_n, the tare's sum and count); without force feedback (kf_z = 0) the
    sensor is not read and both forces are zero."""
    tare_sum, tare_count = x[STATE.tare], x[STATE.tare + 1]
    R_TS = k[GAINS.R_TS : GAINS.R_TS + 9].reshape(3, 3)
    f_W = np.zeros(3)
    f_n = 0.0
    if k[GAINS.kf_z] != 0.0:
        f_W[2] = -k[GAINS.tool_mass] * k[GAINS.gravity_z]
        for i in range(3):
            for j in range(3):
                r = 0.0
                for m in range(3):
                    r += R_WT[i, m] * R_TS[m, j]
                f_W[i] -= r * wrench[_WRENCH_F + j]
        f_n = f_W[0] * nrm[0] + f_W[1] * nrm[1] + f_W[2] * nrm[2]
        if tare_count < k[GAINS.tare_n]:
            tare_sum += f_n
            tare_count += 1.0
        if tare_count > 0.0:
            f_n -= tare_sum / tare_count
    return f_W, f_n, tare_sum, tare_count


@numba.njit(cache=True)
def friction_force(x, f_W, cmd, nrm, in_contact, k):
    """The sensed friction to compensate, `friction_ff` of it: f_W with the tool's
    inertia at the command's acceleration taken out, less its part along n, in contact
    only; low-passed (backward Euler), towards zero out of contact."""
    f_t = np.zeros(3)
    if k[GAINS.friction_ff] != 0.0 and k[GAINS.kf_z] != 0.0 and in_contact:
        for i in range(3):
            f_t[i] = f_W[i] + k[GAINS.tool_mass] * cmd[_CMD_A + i]
        f_dot_n = f_t[0] * nrm[0] + f_t[1] * nrm[1] + f_t[2] * nrm[2]
        for i in range(3):
            f_t[i] = k[GAINS.friction_ff] * (f_t[i] - f_dot_n * nrm[i])
    keep = k[GAINS.friction_keep]
    for i in range(3):
        f_t[i] = keep * x[STATE.friction + i] + (1.0 - keep) * f_t[i]
    return f_t


@numba.njit(cache=True)
def task_velocities(x, cmd, p_WT, k):
    """The command's and the tip's velocities through the pseudo-derivative at g, in task
    space: J v^ of the joints' lagging v^ misreads the tip's velocity by about J' q' of
    the lag wherever J changes fast (the tool turning along a curved surface: mm/s,
    which Table II's normal Kd of 200 turns into a millimetre of error)."""
    v_cmd, v_tip = np.empty(3), np.empty(3)
    keep, gain = k[GAINS.task_keep], k[GAINS.task_gain]
    for m in range(3):
        v_cmd[m] = keep * x[STATE.v_cmd + m] + gain * (cmd[_CMD_P + m] - x[STATE.p_cmd + m])
        v_tip[m] = keep * x[STATE.v_tip + m] + gain * (p_WT[m] - x[STATE.p_tip + m])
    return v_cmd, v_tip


@numba.njit(cache=True)
def surface_estimate(x, R_WF, v_cmd, e_p, e_v, in_contact, k):
    """The work piece's slope under the tool, estimated where it touches, and the
    command's normal height and velocity errors corrected along it (`surface_on`; else
    unchanged). Recursive least squares, with forgetting, of the tip's velocity along
    the normal (relative to the command's) on the command's along the surface: in
    contact it is the surface's slope times the tool's travel. Returns (slope, P, lift);
    e_p and e_v are corrected in place."""
    slope = x[STATE.slope : STATE.slope + 2].copy()
    P = x[STATE.slope_cov : STATE.slope_cov + 4].copy().reshape(2, 2)
    lift = x[STATE.lift]
    if k[GAINS.surface_on] == 0.0:
        return slope, P, lift
    # the command's velocity along the surface's u and v tangents
    phi = np.zeros(2)
    for m in range(3):
        phi[0] += R_WF[m, 0] * v_cmd[m]
        phi[1] += R_WF[m, 1] * v_cmd[m]
    if in_contact and phi[0] ** 2 + phi[1] ** 2 > k[GAINS.surface_min_speed] ** 2:
        Pphi = P @ phi
        gain = Pphi / (k[GAINS.surface_keep] + phi @ Pphi)
        slope += gain * (-e_v[2] - phi @ slope)
        for i in range(2):
            for j in range(2):
                P[i, j] = (P[i, j] - gain[i] * Pphi[j]) / k[GAINS.surface_keep]
        P = 0.5 * (P + P.T)
        for i in range(2):  # no wind-up where the motion does not excite a slope
            if P[i, i] > k[GAINS.surface_p0]:  # D P D, P_ii down to the prior's
                scale = np.sqrt(k[GAINS.surface_p0] / P[i, i])
                P[i, :] *= scale
                P[:, i] *= scale
            slope[i] = min(max(slope[i], -k[GAINS.slope_max]), k[GAINS.slope_max])
    # the surface's rise under the tool's travel, in the air too: after the first stroke
    # the next one lands where the estimated plane says; each slope shrunk towards zero
    # by its own uncertainty (a flat work piece's estimate is noise)
    rise = 0.0
    for i in range(2):
        margin = k[GAINS.surface_shrink] * np.sqrt(P[i, i])
        rise += np.sign(slope[i]) * max(abs(slope[i]) - margin, 0.0) * phi[i]
    lift += k[GAINS.dt] * rise
    e_v[2] += rise
    e_p[2] += lift
    return slope, P, lift


@numba.njit(cache=True)
def reference_acceleration(R_WF, e_rot, omega, e_p, e_v, bias, cmd, k):
    """x''_ref [rotational; translational]: Table II's diagonal gains on the errors in
    the surface frame, rotated to the world, the bias J' q' taken out and the command's
    acceleration fed forward."""
    kp, kd = k[GAINS.kp : GAINS.kp + 6], k[GAINS.kd : GAINS.kd + 6]
    a_F = np.empty(3)
    for i in range(3):
        a_F[i] = kp[3 + i] * e_p[i] + kd[3 + i] * e_v[i]
    a_ref = np.empty(6)
    for i in range(3):
        a_ref[i] = (
            kp[i] * e_rot[i]
            + kd[i] * (cmd[_CMD_W + i] - omega[i])
            - bias[i]
            + k[GAINS.acc_ff] * cmd[_CMD_AL + i]
        )
        a_ref[3 + i] = (
            R_WF[i, 0] * a_F[0]
            + R_WF[i, 1] * a_F[1]
            + R_WF[i, 2] * a_F[2]
            - bias[3 + i]
            + k[GAINS.acc_ff] * cmd[_CMD_A + i]
        )
    return a_ref


@numba.njit(cache=True)
def force_loop(a_ref, force_integral, cmd, f_n, nrm, in_contact, k):
    """The force feedback along the normal, -Kf (f_cmd - f_n + w_i int e) n, added to
    `a_ref` in place; the error's integral runs while a force is commanded and the tool
    touches (not while it approaches: that would wind up into an impact), is bounded,
    and is zero with the tool up. Returns the integral."""
    kf_z = k[GAINS.kf_z]
    if kf_z == 0.0:
        return force_integral
    if cmd[_CMD_FZ] <= 0.0:
        force_integral = 0.0
    elif in_contact:
        force_integral += k[GAINS.dt] * (cmd[_CMD_FZ] - f_n)
        force_integral = min(max(force_integral, -k[GAINS.force_i_max]), k[GAINS.force_i_max])
    for i in range(3):
        a_ref[3 + i] -= kf_z * (cmd[_CMD_FZ] - f_n + k[GAINS.force_i] * force_integral) * nrm[i]
    return force_integral


@numba.njit(cache=True)
def joint_acceleration(J, a_ref, posture, q, v_hat, k):
    """q''_ref = J^-1 a_ref on a 6-DOF arm; J^+ a_ref + (1 - J^+ J) a_post on a 7-DOF arm,
    J^+ = J^T (J J^T)^-1, the posture held in the null space."""
    if J.shape[1] == 6:
        return np.linalg.solve(J, a_ref)
    JJt = J @ J.T
    qdd_ref = J.T @ np.linalg.solve(JJt, a_ref)
    a_post = k[GAINS.posture_kp] * (posture - q) - k[GAINS.posture_kd] * v_hat
    qdd_ref += a_post - J.T @ np.linalg.solve(JJt, J @ a_post)
    return qdd_ref


@numba.njit(cache=True)
def torque_and_dob(qdd_ref, w, v_hat, v_dob, J, f_t, tau_gravity, k):
    """The torque with disturbance compensation, clamped, and the DOB's next low-pass
    state: w = g_d / (s + g_d) (tau_m + g_d I v^_d), tau^_dis = w - g_d I v^_d, tau_m the
    torque less the model's gravity compensation (backward Euler), I the nominal inertia
    matrix (diagonal: Table II's per-joint DOB). The model's joint damping and the sensed
    friction (through J_v^T (-f_t)) are compensated and kept out of the DOB's input,
    which would otherwise compensate them a second time."""
    n = qdd_ref.shape[0]
    o = GAINS.size
    mat = o + 2 * n  # the nominal inertia matrix
    g_d, keep, b = k[GAINS.g_d], k[GAINS.dob_keep], k[GAINS.dob_gain]
    tau, w_next = np.empty(n), np.empty(n)
    for i in range(n):
        effort, damping = k[o + i], k[o + n + i]
        i_qdd, i_v = 0.0, 0.0
        for j in range(n):
            i_qdd += k[mat + i * n + j] * qdd_ref[j]
            i_v += k[mat + i * n + j] * v_dob[j]
        g_i_v = g_d * i_v
        tau_damping = damping * v_hat[i]
        tau_friction = 0.0
        for m in range(3):
            tau_friction -= J[3 + m, i] * f_t[m]
        t = i_qdd + k[GAINS.dob_on] * (w[i] - g_i_v) - tau_gravity[i] + tau_damping + tau_friction
        t = min(max(t, -effort), effort)
        tau[i] = t
        w_next[i] = keep * (w[i] + b * (t + tau_gravity[i] - tau_damping - tau_friction + g_i_v))
    return tau, w_next


@numba.njit(cache=True)
def torque_step(x, filters, cmd, wrench, X_WT, J, bias, tau_gravity, k):
    """The next filter state and the clamped torque (k: `GAINS`), the steps in order."""
    n = J.shape[1]
    o = STATE.size
    R_WT, p_WT = X_WT[:, :3], X_WT[:, 3]
    q, v_hat, v_dob = filters[:n], filters[n : 2 * n], filters[2 * n : 3 * n]
    w = x[o + DOB_W * n : o + (DOB_W + 1) * n]
    posture = x[o + POSTURE * n : o + (POSTURE + 1) * n]
    R_FT = x[STATE.R_FT : STATE.R_FT + 9].reshape(3, 3)
    R_WF, nrm = surface_frame(cmd)
    # the tip's angular velocity J_w v^ (its translational velocity is filtered in task
    # space) and the rotation error
    omega = np.zeros(3)
    for i in range(3):
        for j in range(n):
            omega[i] += J[i, j] * v_hat[j]
    e_rot = rotation_error(R_WF, R_FT, R_WT)
    # the contact force along the normal, and the friction the sensor reads
    f_W, f_n, tare_sum, tare_count = sensed_force(x, wrench, R_WT, nrm, k)
    in_contact = cmd[_CMD_FZ] > 0.0 and f_n > k[GAINS.contact_n]
    f_t = friction_force(x, f_W, cmd, nrm, in_contact, k)
    # the translational errors in the surface frame, R_WF^T e, and the surface estimate
    v_cmd, v_tip = task_velocities(x, cmd, p_WT, k)
    e_p, e_v = np.zeros(3), np.zeros(3)
    for i in range(3):
        for m in range(3):
            e_p[i] += R_WF[m, i] * (cmd[_CMD_P + m] - p_WT[m])
            e_v[i] += R_WF[m, i] * (v_cmd[m] - v_tip[m])
    slope, P, lift = surface_estimate(x, R_WF, v_cmd, e_p, e_v, in_contact, k)
    # the reference acceleration, the force loop, the joints' acceleration, the torque
    a_ref = reference_acceleration(R_WF, e_rot, omega, e_p, e_v, bias, cmd, k)
    force_integral = force_loop(a_ref, x[STATE.force_integral], cmd, f_n, nrm, in_contact, k)
    qdd_ref = joint_acceleration(J, a_ref, posture, q, v_hat, k)
    tau, w_next = torque_and_dob(qdd_ref, w, v_hat, v_dob, J, f_t, tau_gravity, k)
    # the next state
    x_next = x.copy()
    for i in range(3 * n):
        x_next[o + i] = filters[i]
    for i in range(n):
        x_next[o + DOB_W * n + i] = w_next[i]
    x_next[STATE.tare] = tare_sum
    x_next[STATE.tare + 1] = tare_count
    x_next[STATE.force_integral] = force_integral
    for i in range(2):
        x_next[STATE.slope + i] = slope[i]
        for j in range(2):
            x_next[STATE.slope_cov + 2 * i + j] = P[i, j]
    x_next[STATE.lift] = lift
    for i in range(3):
        x_next[STATE.friction + i] = f_t[i]
    for m in range(3):
        x_next[STATE.p_cmd + m] = cmd[_CMD_P + m]
        x_next[STATE.v_cmd + m] = v_cmd[m]
        x_next[STATE.p_tip + m] = p_WT[m]
        x_next[STATE.v_tip + m] = v_tip[m]
    return x_next, tau
