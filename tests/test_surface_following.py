"""Surface following, for a work piece whose pose the model does not know exactly: the
force error's integral (system), the slow landing (model of the command), the slope
estimate, and a 2-degree tilt unknown to the controller (end to end, slow)."""

from dataclasses import replace

import numpy as np
import pytest

from drake_systems.command_samples import CommandSamples
from drake_systems.impedance_dob_controller import ImpedanceDobController
from drake_systems.plan import make_plan
from drake_systems.reach import solve_tip_ik
from drake_systems.scenario import (
    FOLLOWING_APPROACH_S,
    FOLLOWING_INTEGRAL_HZ,
    TABLE_II_INERTIA,
    ControllerGains,
    Faults,
    Scenario,
)
from drake_systems.signals import Command, size
from drake_systems.station import make_control_plant
from drake_systems.wrist_force_sensor import GRAVITY_W
from hcvae.decode import Stroke
from hcvae.robot_command import to_robot_command

P_PLATE = np.array([0.45, 0.0, 0.1])


@pytest.fixture(scope="module")
def arm():
    plant, models = make_control_plant("pen")
    q0 = solve_tip_ik(plant, models.tip_frame, P_PLATE + [0, 0, 0.005], [0, 0.4, 1.2, 0, 1.5, 0])
    assert q0 is not None
    return plant, models, q0


def _command(p, fz, v=(0.0, 0.0, 0.0), uv=(0.0, 0.0)):
    cmd = Command(np.zeros(size(Command)))
    cmd.x, cmd.y, cmd.z = p
    cmd.vx, cmd.vy, cmd.vz = v
    cmd.u, cmd.v = uv
    cmd.tx, cmd.nz, cmd.fz = 1.0, 1.0, fz
    return cmd[:]


def _wrench_for(plant, models, q, force_W):
    """The sensor's wrench that reads as the contact force `force_W` on the tool."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    R_WS = plant.CalcRelativeTransform(ctx, plant.world_frame(), models.sensor_frame).rotation()
    f_S = -R_WS.matrix().T @ (np.asarray(force_W) + models.tool_mass_kg * GRAVITY_W)
    return np.r_[np.zeros(3), f_S]


def _at_rest(arm, gains, fz_cmd):
    """A controller with `gains` and its context initialized with the arm at rest at q0
    commanded to hold its tip there with `fz_cmd`; returns (dut, context, tip)."""
    plant, models, q0 = arm
    dut = ImpedanceDobController(
        control_plant=plant,
        tip_frame=models.tip_frame,
        sensor_frame=models.sensor_frame,
        tool_mass_kg=models.tool_mass_kg,
        gains=gains,
    )
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    p = plant.CalcRelativeTransform(ctx, plant.world_frame(), models.tip_frame).translation()
    context = dut.CreateDefaultContext()
    dut.state_input.FixValue(context, np.r_[q0, np.zeros(6)])
    dut.command_input.FixValue(context, CommandSamples.constant(_command(p, fz_cmd)))
    dut.ExecuteInitializationEvents(context)
    return dut, context, p


def test_force_integral_runs_in_contact_holds_in_the_air_and_resets_with_the_tool_up(arm):
    plant, models, q0 = arm
    gains = ControllerGains(
        nominal_inertia=TABLE_II_INERTIA, sensor_tare_s=0.0, force_integral_hz=2.0
    )
    dut, context, p = _at_rest(arm, gains, 1.5)

    def steps(n, contact_n, fz_cmd):
        dut.command_input.FixValue(context, CommandSamples.constant(_command(p, fz_cmd)))
        dut.wrench_input.FixValue(context, _wrench_for(plant, models, q0, [0, 0, contact_n]))
        for _ in range(n):
            update = dut.EvalUniquePeriodicDiscreteUpdate(context)
            context.SetDiscreteState(update)
        return dut.force_integral(context.get_discrete_state(dut.filter_state_index).value())

    # touching with 0.5 N of the 1.5 N asked: 1 N of error for 50 ms
    assert steps(50, 0.5, 1.5) == pytest.approx(0.05, rel=1e-6)
    # under the contact threshold (the tool approaching): held, not wound up
    assert steps(20, 0.1, 1.5) == pytest.approx(0.05, rel=1e-6)
    # pressing too hard: it unwinds
    assert steps(10, 2.5, 1.5) == pytest.approx(0.04, rel=1e-6)
    # the tool up: back to zero
    assert steps(1, 0.0, 0.0) == 0.0


def test_the_integral_is_bounded_by_the_height_it_may_make_up(arm):
    plant, models, q0 = arm
    gains = ControllerGains(
        nominal_inertia=TABLE_II_INERTIA,
        sensor_tare_s=0.0,
        force_integral_hz=2.0,
        force_integral_limit_m=1e-3,
    )
    dut, context, _ = _at_rest(arm, gains, 30.0)
    dut.wrench_input.FixValue(context, _wrench_for(plant, models, q0, [0, 0, 1.0]))
    for _ in range(2000):
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    # Kf w_i I_max = Kp_z limit
    bound = gains.kp[2] * 1e-3 / (gains.kf[2] * 2 * np.pi * 2.0)
    state = context.get_discrete_state(dut.filter_state_index).value()
    assert dut.force_integral(state) == pytest.approx(bound, rel=1e-9)


def test_the_slope_estimate_learns_the_surface_the_tip_slides_on(arm):
    """The tip reciprocates along u on a surface rising 0.05 along u that the command
    takes as flat, pressing 1 N: the estimate learns 0.05 along u and nothing along v."""
    from pydrake.multibody.tree import JacobianWrtVariable

    plant, models, q0 = arm
    gains = ControllerGains(
        nominal_inertia=TABLE_II_INERTIA, sensor_tare_s=0.0, surface_estimation=True
    )
    dut, context, p0 = _at_rest(arm, gains, 1.0)
    ctx = plant.CreateDefaultContext()
    world, tip = plant.world_frame(), models.tip_frame
    rise, amplitude, omega, dt = 0.05, 3e-3, 2 * np.pi * 3.0, 1e-3
    wrench = _wrench_for(plant, models, q0, [0, 0, 1.0])
    q = np.array(q0)
    for k in range(800):
        t = k * dt
        u, u_dot = amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t)
        dut.state_input.FixValue(context, np.r_[q, np.zeros(6)])
        dut.command_input.FixValue(
            context, CommandSamples.constant(_command(p0 + [u, 0, 0], 1.0, [u_dot, 0, 0], (u, 0)))
        )
        dut.wrench_input.FixValue(context, wrench)
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
        # the arm moves the tip along the surface, p0 + (u, 0, rise u), its tool's
        # orientation held (J's first-order step: the path's error is O(dt^2))
        t1 = t + dt
        target = p0 + amplitude * np.sin(omega * t1) * np.array([1.0, 0.0, rise])
        plant.SetPositions(ctx, q)
        here = plant.CalcRelativeTransform(ctx, world, tip).translation()
        J = plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, tip, np.zeros(3), world, world
        )
        q = q + np.linalg.solve(J, np.r_[np.zeros(3), target - here])
    state = context.get_discrete_state(dut.filter_state_index).value()
    slope = dut.surface_slope(state)
    assert slope[0] == pytest.approx(rise, rel=0.05)
    assert abs(slope[1]) < 0.005


def test_the_slow_landing_covers_the_last_millimetre_in_its_time():
    t = np.linspace(0, 1, 11)
    xyf = np.c_[np.linspace(0, 0.01, 11), np.zeros(11), np.ones(11)]
    via = np.array([[0.0, 0.0, 1.0], [0.01, 0.0, 1.0]])
    stroke = [Stroke(t=t, xyf=xyf, via=via, line=np.zeros(11, dtype=int))]
    plain = to_robot_command(stroke)
    slow = to_robot_command(stroke, approach_s=0.4, approach_m=1e-3)
    # the same command, 0.4 s longer, landing in the last 0.4 s before the press
    assert len(slow.t) - len(plain.t) == 400
    first = int(np.argmax(slow.stroke >= 0))
    z = slow.position[first - 400 : first, 2]
    assert z[0] == pytest.approx(1e-3, abs=1e-5) and z[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.max(np.abs(slow.velocity[first - 400 : first, 2])) < 1.875 * 1e-3 / 0.4 + 1e-6
    np.testing.assert_allclose(plain.position[-1], slow.position[-1])


def test_surface_following_sets_the_gains_and_the_landing():
    off = Scenario(char="A", touch="pen-short", friction_compensation=False)
    on = replace(off, surface_following=True)
    assert off.effective_gains() == ControllerGains() and off.approach_s == 0.0
    gains = on.effective_gains()
    assert gains.force_integral_hz == FOLLOWING_INTEGRAL_HZ and gains.surface_estimation
    assert on.approach_s == FOLLOWING_APPROACH_S
    with pytest.raises(ValueError, match="force_integral_hz"):
        ControllerGains(force_integral_hz=-1.0)


@pytest.mark.slow
def test_a_tilt_the_controller_does_not_know_of_is_followed():
    """'A' on a plate tilted 2 degrees that the controller takes as flat, with Table II's
    force gain (which holds a height error as 0.67 N/mm of force error): surface
    following estimates the slope it writes on (tan 2 deg along v, the plate's tilt
    axis x) and brings the force error under the fault sweep's 0.2 N target. (With the
    derived force gain both are under it, docs/SWEEPS.md.)"""
    from hcvae_app.run import simulate

    base = Scenario(
        char="A", touch="pen-short", faults=Faults.parse(["tilt:2"]), force_gain="table2"
    )
    paper = simulate(make_plan(base), progress=False, record_html=False).summary
    following = simulate(
        make_plan(replace(base, surface_following=True)), progress=False, record_html=False
    ).summary
    assert following["force_rmse_n"] <= 0.2 < paper["force_rmse_n"]
    assert following["max_force_n"] < paper["max_force_n"]
    assert following["mark_completeness"] >= 0.99
