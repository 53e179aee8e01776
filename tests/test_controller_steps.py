"""The controller's compiled steps, each against the same law written with numpy
(system level: `drake_systems.controller_steps`, as `ImpedanceDobController` calls it)."""

import numpy as np
import pytest

from drake_systems import controller_steps as steps
from drake_systems.controller_steps import GAINS, STATE
from drake_systems.impedance_dob_controller import _pack_constants, surface_frame
from drake_systems.scenario import ControllerGains
from drake_systems.signals import Command, index, size, span

RNG = np.random.default_rng(3)


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r)) * np.sign(np.linalg.det(q * np.sign(np.diag(r))))


def _constants(n=6, **changes) -> np.ndarray:
    gains = ControllerGains(
        **{
            "nominal_inertia": tuple(RNG.uniform(0.05, 1.5, n)),
            "force_integral_hz": 2.0,
            "surface_estimation": True,
            "friction_feedforward": 0.8,
            **changes,
        }
    )
    return _pack_constants(
        gains=gains,
        R_TS=_rotation(RNG),
        tool_mass_kg=0.3,
        dob_keep=0.8,
        dob_gain=0.25,
        g_d=250.0,
        effort=np.full(n, 50.0),
        tare_samples=200,
        posture=(25.0, 10.0),
        velocity_filter=(0.94, 59.0),
        damping=RNG.uniform(0, 0.5, n),
        dt=1e-3,
    )


def _command(rng) -> np.ndarray:
    cmd = rng.normal(size=size(Command))
    cmd[index(Command, "fz")] = 1.2
    return cmd


def _state(rng, n=6) -> np.ndarray:
    x = rng.normal(size=STATE.size + 5 * n)
    x[STATE.tare + 1] = 3.0  # three tare samples taken
    x[STATE.slope_cov : STATE.slope_cov + 4] = [0.5, 0.1, 0.1, 0.4]
    return x


def test_the_layouts_are_contiguous_and_named_once():
    assert STATE.size == sum(np.diff([*STATE[:-1], STATE.size]))
    assert list(STATE[:-1]) == sorted(STATE[:-1]) and STATE.R_FT == 0
    assert GAINS.size == len(_constants()) - 2 * 6 - 6 * 6


def test_surface_frame_is_the_commands_frame():
    cmd = _command(RNG)
    R_WF, n = steps.surface_frame(cmd)
    np.testing.assert_allclose(R_WF, surface_frame(cmd), atol=1e-14)
    np.testing.assert_allclose(R_WF.T @ R_WF, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(
        n, cmd[span(Command, "nx", "nz")] / np.linalg.norm(cmd[span(Command, "nx", "nz")])
    )


def test_rotation_error_is_the_vee_of_the_skew_part():
    R_WF, R_FT, R_WT = (_rotation(RNG) for _ in range(3))
    R = R_WF @ R_FT @ R_WT.T
    want = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    np.testing.assert_allclose(steps.rotation_error(R_WF, R_FT, R_WT), want, atol=1e-14)


def test_sensed_force_is_the_contact_force_less_the_tare():
    k, x = _constants(), _state(RNG)
    R_WT, wrench = _rotation(RNG), RNG.normal(size=6)
    n = np.array([0.0, 0.6, 0.8])
    f_W, f_n, total, count = steps.sensed_force(x, wrench, R_WT, n, k)
    R_TS = k[GAINS.R_TS : GAINS.R_TS + 9].reshape(3, 3)
    want_W = -R_WT @ R_TS @ wrench[3:] - 0.3 * np.array([0, 0, k[GAINS.gravity_z]])
    np.testing.assert_allclose(f_W, want_W, atol=1e-13)
    assert count == 4.0 and total == pytest.approx(x[STATE.tare] + n @ want_W)
    assert f_n == pytest.approx(n @ want_W - total / count)
    # tare done: the zero is held; no force feedback: the sensor is not read
    x[STATE.tare + 1] = 200.0
    assert steps.sensed_force(x, wrench, R_WT, n, k)[3] == 200.0
    k[GAINS.kf_z] = 0.0
    f_W, f_n, _, _ = steps.sensed_force(x, wrench, R_WT, n, k)
    assert f_n == 0.0 and not f_W.any()


def test_friction_force_is_the_tangential_part_low_passed():
    k, x, cmd = _constants(), _state(RNG), _command(RNG)
    f_W, n = RNG.normal(size=3), np.array([0.0, 0.0, 1.0])
    f = f_W + 0.3 * cmd[span(Command, "ax", "az")]
    tangential = 0.8 * (f - (f @ n) * n)
    keep = k[GAINS.friction_keep]
    want = keep * x[STATE.friction : STATE.friction + 3] + (1 - keep) * tangential
    np.testing.assert_allclose(steps.friction_force(x, f_W, cmd, n, True, k), want, atol=1e-14)
    out_of_contact = keep * x[STATE.friction : STATE.friction + 3]
    np.testing.assert_allclose(steps.friction_force(x, f_W, cmd, n, False, k), out_of_contact)


def test_task_velocities_are_pseudo_derivatives():
    k, x, cmd = _constants(), _state(RNG), _command(RNG)
    p_WT = RNG.normal(size=3)
    v_cmd, v_tip = steps.task_velocities(x, cmd, p_WT, k)
    keep, gain = k[GAINS.task_keep], k[GAINS.task_gain]
    p_cmd = cmd[span(Command, "x", "z")]
    np.testing.assert_allclose(
        v_cmd,
        keep * x[STATE.v_cmd : STATE.v_cmd + 3] + gain * (p_cmd - x[STATE.p_cmd : STATE.p_cmd + 3]),
    )
    np.testing.assert_allclose(
        v_tip,
        keep * x[STATE.v_tip : STATE.v_tip + 3] + gain * (p_WT - x[STATE.p_tip : STATE.p_tip + 3]),
    )


def test_surface_estimate_is_recursive_least_squares_with_forgetting():
    k, x = _constants(), _state(RNG)
    x[STATE.slope : STATE.slope + 2] = [0.01, -0.02]
    R_WF, v_cmd = np.eye(3), np.array([0.05, 0.02, 0.0])
    e_p, e_v = RNG.normal(size=3) * 1e-3, RNG.normal(size=3) * 1e-3
    e_p0, e_v0 = e_p.copy(), e_v.copy()
    slope, P, lift = steps.surface_estimate(x, R_WF, v_cmd, e_p, e_v, True, k)
    # by hand
    lam, phi = k[GAINS.surface_keep], v_cmd[:2]
    P0 = x[STATE.slope_cov : STATE.slope_cov + 4].reshape(2, 2)
    s0 = x[STATE.slope : STATE.slope + 2]
    gain = P0 @ phi / (lam + phi @ P0 @ phi)
    want_slope = np.clip(s0 + gain * (-e_v0[2] - phi @ s0), -k[GAINS.slope_max], k[GAINS.slope_max])
    want_P = (P0 - np.outer(gain, P0 @ phi)) / lam
    want_P = 0.5 * (want_P + want_P.T)
    for i in range(2):
        if want_P[i, i] > k[GAINS.surface_p0]:
            d = np.ones(2)
            d[i] = np.sqrt(k[GAINS.surface_p0] / want_P[i, i])
            want_P = want_P * np.outer(d, d)
    np.testing.assert_allclose(slope, want_slope, atol=1e-15)
    np.testing.assert_allclose(P, want_P, atol=1e-12)
    margin = k[GAINS.surface_shrink] * np.sqrt(np.diag(want_P))
    rise = np.sum(np.sign(want_slope) * np.maximum(np.abs(want_slope) - margin, 0) * phi)
    assert lift == pytest.approx(x[STATE.lift] + 1e-3 * rise)
    assert e_v[2] == pytest.approx(e_v0[2] + rise) and e_p[2] == pytest.approx(e_p0[2] + lift)
    # off: nothing moves
    k[GAINS.surface_on] = 0.0
    e_p, e_v = e_p0.copy(), e_v0.copy()
    slope, P, lift = steps.surface_estimate(x, R_WF, v_cmd, e_p, e_v, True, k)
    np.testing.assert_array_equal(slope, s0)
    assert lift == x[STATE.lift] and (e_p == e_p0).all() and (e_v == e_v0).all()


def test_reference_acceleration_applies_the_gains_in_the_surface_frame():
    k, cmd = _constants(), _command(RNG)
    R_WF = _rotation(RNG)
    e_rot, omega, e_p, e_v, bias = (RNG.normal(size=m) for m in (3, 3, 3, 3, 6))
    a = steps.reference_acceleration(R_WF, e_rot, omega, e_p, e_v, bias, cmd, k)
    kp, kd = k[GAINS.kp : GAINS.kp + 6], k[GAINS.kd : GAINS.kd + 6]
    want_w = kp[:3] * e_rot + kd[:3] * (cmd[span(Command, "wx", "wz")] - omega) - bias[:3]
    want_w += cmd[span(Command, "alx", "alz")]
    want_v = R_WF @ (kp[3:] * e_p + kd[3:] * e_v) - bias[3:] + cmd[span(Command, "ax", "az")]
    np.testing.assert_allclose(a, np.r_[want_w, want_v], atol=1e-12)


def test_force_loop_pushes_along_the_normal_and_integrates_in_contact():
    k, cmd = _constants(), _command(RNG)
    n = np.array([0.0, 0.6, 0.8])
    a = np.zeros(6)
    integral = steps.force_loop(a, 0.01, cmd, 0.7, n, True, k)
    e = cmd[index(Command, "fz")] - 0.7
    assert integral == pytest.approx(min(0.01 + 1e-3 * e, k[GAINS.force_i_max]))
    want = -k[GAINS.kf_z] * (e + k[GAINS.force_i] * integral) * n
    np.testing.assert_allclose(a[3:], want, atol=1e-15)
    assert not a[:3].any()
    assert steps.force_loop(np.zeros(6), 0.01, cmd, 0.7, n, False, k) == 0.01  # not in contact
    cmd[index(Command, "fz")] = 0.0
    assert steps.force_loop(np.zeros(6), 0.01, cmd, 0.7, n, True, k) == 0.0  # tool up


@pytest.mark.parametrize("n", [6, 7])
def test_joint_acceleration_inverts_the_jacobian_and_holds_the_posture(n):
    k = _constants(n)
    J, a = RNG.normal(size=(6, n)), RNG.normal(size=6)
    posture, q, v = RNG.normal(size=n), RNG.normal(size=n), RNG.normal(size=n)
    qdd = steps.joint_acceleration(J, a, posture, q, v, k)
    np.testing.assert_allclose(J @ qdd, a, atol=1e-9)
    if n == 7:
        J_pinv = np.linalg.pinv(J)
        a_post = 25.0 * (posture - q) - 10.0 * v
        np.testing.assert_allclose(qdd, J_pinv @ a + (np.eye(7) - J_pinv @ J) @ a_post, atol=1e-9)


@pytest.mark.parametrize("coupled", [False, True])
def test_torque_and_dob_compensate_and_clamp(coupled):
    """tau = I q''_ref + (w - g_d I v_d) - tau_g + damping + friction, clamped, and the
    DOB's next low-pass state, with I the nominal inertia: diagonal (Table II's per-joint
    DOB) or a full mass matrix."""
    n = 6
    if coupled:
        A = RNG.normal(size=(n, n))
        M = A @ A.T + n * np.eye(n)
        changes = dict(nominal_inertia=tuple(np.diag(M)), nominal_mass_matrix=tuple(M.ravel()))
    else:
        M = np.diag(RNG.uniform(0.05, 1.5, n))
        changes = dict(nominal_inertia=tuple(np.diag(M)))
    k = _constants(n, **changes)
    qdd, w, v_hat, v_dob, tau_g = (RNG.normal(size=n) for _ in range(5))
    J, f_t = RNG.normal(size=(6, n)), RNG.normal(size=3)
    tau, w_next = steps.torque_and_dob(qdd, w, v_hat, v_dob, J, f_t, tau_g, k)
    o = GAINS.size
    effort, damping = k[o : o + n], k[o + n : o + 2 * n]
    I_n = k[o + 2 * n :].reshape(n, n)
    np.testing.assert_allclose(I_n, M)
    g_i_v = k[GAINS.g_d] * I_n @ v_dob
    tau_f = -J[3:].T @ f_t
    want = np.clip(I_n @ qdd + (w - g_i_v) - tau_g + damping * v_hat + tau_f, -effort, effort)
    np.testing.assert_allclose(tau, want, atol=1e-12)
    want_w = k[GAINS.dob_keep] * (
        w + k[GAINS.dob_gain] * (want + tau_g - damping * v_hat - tau_f + g_i_v)
    )
    np.testing.assert_allclose(w_next, want_w, atol=1e-12)
    big = steps.torque_and_dob(qdd * 1e4, w, v_hat, v_dob, J, f_t, tau_g, k)[0]
    assert np.all(np.abs(big) <= effort)
