"""System level: each LeafSystem with fixed input ports on a context."""

from dataclasses import replace

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator

from drake_systems.command_samples import CommandSamples
from drake_systems.controller_steps import DOB_W, POSTURE, Q_PREV, STATE, V_DOB, V_HAT
from drake_systems.force_logger import ForceLogger
from drake_systems.impedance_dob_controller import ImpedanceDobController
from drake_systems.reach import Q_SEED, solve_tip_ik
from drake_systems.scenario import TABLE_II_INERTIA, ControllerGains
from drake_systems.signals import Command, Contact, index, size, span
from drake_systems.station import make_control_plant, p_WPlate
from drake_systems.stroke_order_source import StrokeOrderSource
from drake_systems.surfaces import make_surface
from drake_systems.touch_trajectory_source import TouchTrajectorySource
from drake_systems.wrist_force_sensor import WristForceSensor
from hcvae.decode import hierarchical_decode, latents_for_seed, stroke_pieces
from hcvae.preprocess import CONTACT_THRESHOLD_N
from hcvae.registry import stroke_order_model, touch_model
from hcvae.robot_command import to_robot_command

POSITION = span(Command, "x", "z")


def _command(
    p, v=(0, 0, 0), a=(0, 0, 0), fz=0.0, stroke=0.0, t=(1, 0, 0), n=(0, 0, 1), w=(0, 0, 0)
) -> np.ndarray:
    """A `signals.Command` vector from its named parts (the plate's frame by default)."""
    cmd = Command(np.zeros(size(Command)))
    cmd.x, cmd.y, cmd.z = p
    cmd.vx, cmd.vy, cmd.vz = v
    cmd.ax, cmd.ay, cmd.az = a
    cmd.tx, cmd.ty, cmd.tz = t
    cmd.nx, cmd.ny, cmd.nz = n
    cmd.wx, cmd.wy, cmd.wz = w
    cmd.fz, cmd.stroke = fz, stroke
    return cmd[:]


@pytest.fixture(scope="module")
def arm():
    plant, models = make_control_plant("pen")
    q0 = solve_tip_ik(plant, models.tip_frame, p_WPlate + [0, 0, 0.005], Q_SEED)
    return plant, models, q0


def _controller(arm, gains=None):
    gains = gains or ControllerGains()
    if gains.nominal_inertia is None:
        gains = replace(gains, nominal_inertia=TABLE_II_INERTIA)
    plant, models, _ = arm
    return ImpedanceDobController(
        control_plant=plant,
        tip_frame=models.tip_frame,
        sensor_frame=models.sensor_frame,
        tool_mass_kg=models.tool_mass_kg,
        gains=gains,
    )


def _initialized_context(dut, q, command=None):
    """A context of the controller, initialized with the arm measured at rest at q (and
    the plate's command frame)."""
    context = dut.CreateDefaultContext()
    dut.state_input.FixValue(context, np.r_[q, np.zeros(len(q))])
    dut.command_input.FixValue(
        context, CommandSamples.constant(_command(np.zeros(3)) if command is None else command)
    )
    dut.ExecuteInitializationEvents(context)
    return context


def _tip_jacobian(plant, ctx, models):
    """J of the tip's spatial velocity [w; v] in the world, by the plant itself."""
    world = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, models.tip_frame, [0, 0, 0], world, world
    )


def test_controller_torque_for_a_known_error(arm):
    plant, models, q0 = arm
    gains = ControllerGains(kf=(0,) * 6, acceleration_feedforward=False)
    dut = _controller(arm, gains)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    p_WTip = plant.CalcRelativeTransform(ctx, plant.world_frame(), models.tip_frame).translation()
    error = np.array([1e-3, -2e-3, 0.5e-3])
    context = _initialized_context(dut, q0, _command(p_WTip + error))  # the command at rest
    dut.wrench_input.FixValue(context, np.zeros(6))
    dut.command_input.FixValue(context, CommandSamples.constant(_command(p_WTip + error)))
    update = dut.EvalUniquePeriodicDiscreteUpdate(context)
    tau = update.get_vector(dut.torque_state_index).get_value()
    # by hand: at rest, DOB at zero, tau = I J^-1 [0; Kp e] - gravity
    J = _tip_jacobian(plant, ctx, models)
    a_ref = np.r_[np.zeros(3), np.array(gains.kp[:3]) * error]
    expected = np.array(TABLE_II_INERTIA) * np.linalg.solve(
        J, a_ref
    ) - plant.CalcGravityGeneralizedForces(ctx)
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-9)


def test_controller_update_is_the_documented_law(arm):
    """The compiled update against the class docstring's law written out in numpy, on a
    state where every term is non-zero: velocities, rotation error, bias acceleration,
    acceleration feed-forward, force feedback, the DOB's state, a tilted surface frame
    turning at a commanded rate, the task-space velocity filters."""
    from drake_systems.impedance_dob_controller import surface_frame
    from drake_systems.wrist_force_sensor import contact_force_W

    plant, models, q0 = arm
    gains = ControllerGains(nominal_inertia=TABLE_II_INERTIA, friction_feedforward=0.7)
    dut = _controller(arm, gains)
    rng = np.random.default_rng(3)
    n, dt = 6, 1e-3
    q_prev, v_hat, v_dob, w = (
        q0 + rng.normal(0, 1e-3, n),
        rng.normal(0, 0.05, n),
        rng.normal(0, 0.05, n),
        rng.normal(0, 0.5, n),
    )
    q = q_prev + rng.normal(0, 1e-4, n)
    wrench = rng.normal(0, 1.0, 6)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    world, tip = plant.world_frame(), models.tip_frame
    R_WT0 = plant.CalcRelativeTransform(ctx, world, tip).rotation().matrix()
    R_TS = plant.CalcRelativeTransform(ctx, tip, plant.GetFrameByName("tool_base"))
    p_tip0 = plant.CalcRelativeTransform(ctx, world, tip).translation()
    p_cmd = p_tip0 + [2e-3, -1e-3, 1e-3]
    normal = np.array([0.0, np.sin(0.2), np.cos(0.2)])  # a surface tilted 0.2 rad about x
    omega = np.array([0.3, 0.0, 0.0])
    cmd = _command(p_cmd, rng.normal(0, 0.02, 3), rng.normal(0, 0.2, 3), fz=2.0, n=normal, w=omega)
    R_WF = surface_frame(cmd)
    R_FT = R_WF.T @ R_WT0 @ RotationMatrixZ(0.01)
    p_cmd_prev, v_cmd_prev = p_cmd - [1e-5, 2e-5, 0.0], rng.normal(0, 0.01, 3)
    p_tip_prev, v_tip_prev = p_tip0 + rng.normal(0, 1e-5, 3), rng.normal(0, 0.01, 3)
    context = dut.CreateDefaultContext()
    samples = round(gains.sensor_tare_s / dt)  # the tare is complete: its zero is 0.3 N
    tare = (0.3 * samples, float(samples))
    x = dut.filter_state(q_prev, v_hat, v_dob, w, R_FT, tare, p_cmd=p_cmd_prev, p_tip=p_tip_prev)
    x = dut.with_task_velocities(x, v_cmd_prev, v_tip_prev)
    friction = STATE.friction  # the sensed friction's low-pass state
    f_prev = rng.normal(0, 0.1, 3)
    x[friction : friction + 3] = f_prev
    context.SetDiscreteState(dut.filter_state_index, x)
    dut.state_input.FixValue(context, np.r_[q, np.zeros(n)])
    dut.wrench_input.FixValue(context, wrench)
    dut.command_input.FixValue(context, CommandSamples.constant(cmd))
    update = dut.EvalUniquePeriodicDiscreteUpdate(context)
    # the law, by hand
    g_v, g_d = 2 * np.pi * gains.velocity_filter_hz, 2 * np.pi * gains.dob_cutoff_hz
    v_hat = (v_hat + g_v * (q - q_prev)) / (1 + g_v * dt)
    v_dob = (v_dob + g_d * (q - q_prev)) / (1 + g_d * dt)
    plant.SetPositionsAndVelocities(ctx, np.r_[q, v_hat])
    X_WT = plant.CalcRelativeTransform(ctx, world, tip)
    J = _tip_jacobian(plant, ctx, models)
    bias = plant.CalcBiasSpatialAcceleration(
        ctx, JacobianWrtVariable.kV, tip, [0, 0, 0], world, world
    ).get_coeffs()
    V = J @ v_hat
    v_cmd = (v_cmd_prev + g_v * (p_cmd - p_cmd_prev)) / (1 + g_v * dt)
    v_tip = (v_tip_prev + g_v * (X_WT.translation() - p_tip_prev)) / (1 + g_v * dt)
    R_err = R_WF @ R_FT @ X_WT.rotation().matrix().T
    e_rot = 0.5 * np.array(
        [R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]]
    )
    kp, kd = np.array(gains.kp), np.array(gains.kd)
    c = Command(cmd)
    a = np.array([c.ax, c.ay, c.az])
    alpha = np.array([c.alx, c.aly, c.alz])
    e_p_F = R_WF.T @ (p_cmd - X_WT.translation())
    e_v_F = R_WF.T @ (v_cmd - v_tip)
    a_ref = (
        np.r_[
            kp[3:] * e_rot + kd[3:] * (omega - V[:3]) + alpha,
            R_WF @ (kp[:3] * e_p_F + kd[:3] * e_v_F) + a,
        ]
        - bias
    )
    R_WS = (X_WT.rotation() @ R_TS.rotation()).matrix()
    f_n = contact_force_W(R_WS, wrench[3:], models.tool_mass_kg) @ normal - 0.3  # tared
    a_ref[3:] -= gains.kf[2] * (c.fz - f_n) * normal
    inertia = np.array(TABLE_II_INERTIA)
    gravity = plant.CalcGravityGeneralizedForces(ctx)
    effort = np.array(
        [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    )
    damping = np.array(
        [
            plant.get_joint(i).default_damping()
            for i in plant.GetJointIndices()
            if plant.get_joint(i).num_velocities() == 1
        ]
    )
    # the friction compensation: the sensed force along the surface, the tool's inertia
    # at the command's acceleration taken out, low-passed, through -J_v^T
    f_W = contact_force_W(R_WS, wrench[3:], models.tool_mass_kg) + models.tool_mass_kg * a
    assert c.fz > 0 and f_n > CONTACT_THRESHOLD_N  # in contact: the term is in play
    f_raw = gains.friction_feedforward * (f_W - (f_W @ normal) * normal)
    keep = 1 / (1 + 2 * np.pi * gains.friction_filter_hz * dt)
    f_t = keep * f_prev + (1 - keep) * f_raw
    tau_f = -J[3:].T @ f_t
    tau = inertia * np.linalg.solve(J, a_ref) + w - g_d * inertia * v_dob - gravity
    tau = np.clip(tau + damping * v_hat + tau_f, -effort, effort)
    w = (w + g_d * dt * (tau + gravity - damping * v_hat - tau_f + g_d * inertia * v_dob)) / (
        1 + g_d * dt
    )
    assert np.abs(e_rot).max() > 1e-4 and np.abs(bias).max() > 0  # every term is in play
    assert damping.min() > 0  # arm6's joints are damped: that term is in play too
    np.testing.assert_allclose(
        update.get_vector(dut.torque_state_index).get_value(), tau, rtol=1e-9, atol=1e-9
    )
    x_next = update.get_vector(dut.filter_state_index).get_value()
    for block, want in ((Q_PREV, q), (V_HAT, v_hat), (V_DOB, v_dob), (DOB_W, w)):
        np.testing.assert_allclose(dut.filter_block(x_next, block), want, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(dut.held_rotation(x_next), R_FT)  # held
    np.testing.assert_allclose(dut.task_velocities(x_next), (v_cmd, v_tip), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(x_next[friction : friction + 3], f_t, rtol=1e-9, atol=1e-12)


def RotationMatrixZ(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("posture_kp", [25.0, 0.0])
def test_a_seven_dof_arm_holds_its_posture_while_pressed(posture_kp):
    """The 7-DOF iiwa, its tip held where it starts and pressed by a constant 5 N up (as
    by the work piece), started 0.15 rad along its null space off the posture: the
    posture term brings the elbow back and holds it; without it the swing stays."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

    from drake_systems.station import add_station_models, make_cell

    cell = make_cell("iiwa")
    cplant, cmodels = make_control_plant("pen", cell)
    q0 = cell.q_seed
    ctx = cplant.CreateDefaultContext()
    cplant.SetPositions(ctx, q0)
    p_tip = cmodels.tip_frame.CalcPoseInWorld(ctx).translation()
    J = _tip_jacobian(cplant, ctx, cmodels)
    null = np.linalg.svd(J)[2][-1]
    press = J.T @ np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 5.0]  # a tip force as joint torques
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="tamsi"), builder
    )
    models = add_station_models(plant, "pen", cell=cell)
    plant.Finalize()
    plant.SetDefaultPositions(models.arm, q0 + 0.15 * null)
    gains = ControllerGains(
        kf=(0,) * 6, posture_kp=posture_kp, posture_kd=10.0 if posture_kp else 0.0
    )
    M = cplant.CalcMassMatrix(ctx)
    gains = replace(gains, nominal_inertia=tuple(np.diag(M)))
    dut = builder.AddSystem(
        ImpedanceDobController(
            control_plant=cplant,
            tip_frame=cmodels.tip_frame,
            sensor_frame=cmodels.sensor_frame,
            tool_mass_kg=cmodels.tool_mass_kg,
            gains=gains,
        )
    )
    cmd = builder.AddSystem(
        ConstantValueSource(
            AbstractValue.Make(CommandSamples.constant(_command(p_tip, stroke=-1.0)))
        )
    )
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    force = builder.AddSystem(ConstantVectorSource(press))
    builder.Connect(plant.get_state_output_port(models.arm), dut.state_input)
    builder.Connect(zero.get_output_port(), dut.wrench_input)
    builder.Connect(cmd.get_output_port(), dut.command_input)
    builder.Connect(dut.torque_output, plant.get_actuation_input_port(models.arm))
    builder.Connect(force.get_output_port(), plant.get_applied_generalized_force_input_port())
    sim = Simulator(builder.Build())
    root = sim.get_mutable_context()
    # the controller's posture is the start posture q0, not where the arm starts
    sim.Initialize()
    x = dut.GetMyContextFromRoot(root).get_discrete_state(dut.filter_state_index).get_value()
    x = x.copy()
    dut.filter_block(x, POSTURE)[:] = q0
    dut.GetMyMutableContextFromRoot(root).SetDiscreteState(dut.filter_state_index, x)
    sim.AdvanceTo(2.0)
    q = plant.GetPositions(plant.GetMyContextFromRoot(root), models.arm)
    cplant.SetPositions(ctx, q)
    tip = cmodels.tip_frame.CalcPoseInWorld(ctx).translation()
    np.testing.assert_allclose(tip, p_tip, atol=5e-4)  # the task holds either way
    swing = abs(np.dot(q - q0, null))
    if posture_kp:
        assert swing < 0.01
    else:
        assert swing > 0.1


def test_the_controller_tares_its_sensor_over_the_first_samples(arm):
    """The first sensor_tare_s of samples (the tool in the air) become the sensor's zero;
    later samples leave it alone."""
    plant, models, q0 = arm
    gains = ControllerGains(sensor_tare_s=0.003)  # three samples at 1 ms
    dut = _controller(arm, gains)
    context = dut.CreateDefaultContext()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    R_des = (
        plant.CalcRelativeTransform(ctx, plant.world_frame(), models.tip_frame).rotation().matrix()
    )
    n = 6
    x = dut.filter_state(q0, np.zeros(n), np.zeros(n), np.zeros(n), R_des)
    dut.state_input.FixValue(context, np.r_[q0, np.zeros(n)])
    dut.command_input.FixValue(
        context, CommandSamples.constant(_command(np.zeros(3), np.zeros(3), np.zeros(3), fz=0.0))
    )
    zeros = []
    for bias in (0.5, 0.7, 0.9, 5.0, 5.0):
        wrench = np.zeros(6)
        wrench[5] = -bias  # the sensor reads a force along its z
        dut.wrench_input.FixValue(context, wrench)
        context.SetDiscreteState(dut.filter_state_index, x)
        x = (
            dut.EvalUniquePeriodicDiscreteUpdate(context)
            .get_vector(dut.filter_state_index)
            .get_value()
            .copy()
        )
        zeros.append(dut.sensor_zero(x))
    assert zeros[0] != zeros[1] != zeros[2]  # averaging the first three
    assert zeros[2] == pytest.approx(zeros[3]) == pytest.approx(zeros[4])  # then fixed
    assert dut.sensor_zero(dut.filter_state(q0, *(np.zeros(n),) * 3, R_des)) == 0.0


def test_controller_force_feedback_pushes_into_the_plate(arm):
    plant, models, q0 = arm
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    p = plant.CalcRelativeTransform(ctx, plant.world_frame(), models.tip_frame).translation()
    taus = {}
    for kf in (0.0, 0.15):
        dut = _controller(arm, ControllerGains(kf=(0, 0, kf, 0, 0, 0)))
        c = _initialized_context(dut, q0, _command(p, fz=2.0))
        # a zero wrench reads as m g of contact force once the weight is removed; 2 N wanted
        dut.wrench_input.FixValue(c, np.zeros(6))
        dut.command_input.FixValue(c, CommandSamples.constant(_command(p, fz=2.0)))
        update = dut.EvalUniquePeriodicDiscreteUpdate(c)
        taus[kf] = update.get_vector(dut.torque_state_index).get_value()
    # the difference is I J^-1 [0; 0, 0, -Kf (2 - f)]: a downward acceleration
    J = _tip_jacobian(plant, ctx, models)
    dq = np.linalg.solve(np.diag(TABLE_II_INERTIA), taus[0.15] - taus[0.0])
    a = J @ dq
    assert a[5] < 0 and abs(a[3]) < 1e-9 and abs(a[4]) < 1e-9


def test_dob_converges_to_a_constant_disturbance(arm):
    """In free space, a constant external joint torque is estimated and cancelled."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

    from drake_systems.station import add_station_models

    cplant, cmodels, q0 = arm
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"), builder
    )
    models = add_station_models(plant, "pen")
    plant.Finalize()
    plant.SetDefaultPositions(models.arm, q0)
    dut = builder.AddSystem(_controller(arm, ControllerGains(kf=(0,) * 6)))
    ctx = cplant.CreateDefaultContext()
    cplant.SetPositions(ctx, q0)
    p = cplant.CalcRelativeTransform(ctx, cplant.world_frame(), cmodels.tip_frame).translation()
    cmd = builder.AddSystem(
        ConstantValueSource(AbstractValue.Make(CommandSamples.constant(_command(p, stroke=-1.0))))
    )
    disturbance = np.array([3.0, -2.0, 1.5, 0.4, -0.3, 0.05])
    dist = builder.AddSystem(ConstantVectorSource(disturbance))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    builder.Connect(plant.get_state_output_port(models.arm), dut.state_input)
    builder.Connect(zero.get_output_port(), dut.wrench_input)
    builder.Connect(cmd.get_output_port(), dut.command_input)
    builder.Connect(dut.torque_output, plant.get_actuation_input_port(models.arm))
    builder.Connect(dist.get_output_port(), plant.get_applied_generalized_force_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(1.5)
    estimate = dut.disturbance_estimate(dut.GetMyContextFromRoot(sim.get_context()))
    # the model's damping (0.5 N m s/rad) is part of the disturbance too, but at rest it is 0
    np.testing.assert_allclose(estimate, -disturbance, atol=0.05 * np.abs(disturbance).max())
    q = plant.GetPositions(plant.GetMyContextFromRoot(sim.get_context()), models.arm)
    np.testing.assert_allclose(q, q0, atol=2e-3)


def test_stroke_order_source_emits_the_decoder_output():
    model = stroke_order_model("A")
    dut = StrokeOrderSource(model=model)
    context = dut.CreateDefaultContext()
    np.testing.assert_allclose(dut.stroke_points_output.Eval(context), model.decode().reshape(-1))
    z = np.full(6, 0.5)
    context.get_mutable_numeric_parameter(dut.z_point_parameter_index).SetFromVector(z)
    np.testing.assert_allclose(dut.stroke_points_output.Eval(context), model.decode(z).reshape(-1))


def _touch_source(num_strokes, **kwargs):
    kwargs.setdefault("contact_z_offset_m", -1e-4)
    return TouchTrajectorySource(
        touch=touch_model("pen-short"),
        num_strokes=num_strokes,
        surface=make_surface("plate", p_WPlate),
        **kwargs,
    )


def test_touch_source_emits_the_decoder_trajectory():
    touch = touch_model("pen-short")
    points = stroke_order_model("T").decode()
    dut = _touch_source(2)
    context = dut.CreateDefaultContext()
    dut.stroke_points_input.FixValue(context, points.reshape(-1))
    expected = to_robot_command(hierarchical_decode(points, touch))
    for k in (0, 700, 1500, len(expected.t) - 1):
        context.SetTime(expected.t[k])
        cmd = Command(dut.command_output.Eval(context))
        want = expected.position[k] + p_WPlate + [0, 0, -1e-4]
        np.testing.assert_allclose([cmd.x, cmd.y, cmd.z], want, atol=1e-12)
        np.testing.assert_allclose([cmd.vx, cmd.vy, cmd.vz], expected.velocity[k], atol=1e-12)
        np.testing.assert_allclose(cmd.fz, expected.force[k], atol=1e-12)
        assert cmd.stroke == expected.stroke[k]
    # after the end, the last command holds
    context.SetTime(expected.t[-1] + 1.0)
    np.testing.assert_allclose(
        dut.command_output.Eval(context)[POSITION], expected.position[-1] + p_WPlate + [0, 0, -1e-4]
    )


def test_touch_source_trajectory_follows_the_context():
    """The trajectory is the context's: other stroke points or another seed in the same
    context give their own trajectory (nothing goes stale), and a seed draws the z_traj
    of `latents_for_seed`."""
    touch = touch_model("pen-short")
    dut = _touch_source(2)
    context = dut.CreateDefaultContext()
    points = stroke_order_model("T").decode()
    dut.stroke_points_input.FixValue(context, points.reshape(-1))
    first = dut.trajectory(context)
    moved = points + np.r_[0.004, 0.0, 0.0, 0.004, 0.0, 0.0]
    dut.stroke_points_input.FixValue(context, moved.reshape(-1))
    np.testing.assert_allclose(
        dut.trajectory(context).value(2.0)[0] - first.value(2.0)[0], 0.004, atol=1e-9
    )
    context.get_mutable_numeric_parameter(dut.seed_parameter_index).SetAtIndex(0, 3.0)
    z_traj = latents_for_seed(3, touch=touch, num_pieces=sum(stroke_pieces(moved, touch))).z_traj
    expected = to_robot_command(hierarchical_decode(moved, touch, z_traj=z_traj))
    seeded = dut.trajectory(context)
    assert seeded.end_time() == pytest.approx(expected.t[-1])
    np.testing.assert_allclose(
        seeded.value(expected.t[1500])[POSITION, 0],
        expected.position[1500] + p_WPlate + [0, 0, -1e-4],
        atol=1e-12,
    )


@pytest.mark.parametrize("offset_mm", [-8.0, -1.0, 0.0, 2.0])
def test_touch_source_keeps_the_tool_up_above_the_surface(offset_mm):
    """In contact the command is at the surface plus the offset; with the tool up it is
    lift + offset above the surface, but never under the clearance, so the tool starts
    above the work piece whatever the offset. The velocity stays the height's derivative."""
    lift, clearance, z0 = 0.005, 0.002, p_WPlate[2]
    dut = _touch_source(
        2, contact_z_offset_m=offset_mm * 1e-3, lift_m=lift, min_clearance_m=clearance
    )
    context = dut.CreateDefaultContext()
    dut.stroke_points_input.FixValue(context, stroke_order_model("T").decode().reshape(-1))
    traj = dut.trajectory(context)
    t = np.arange(0.0, traj.end_time(), 1e-3)
    values = np.array([traj.value(s)[:, 0] for s in t])
    z, vz = values[:, index(Command, "z")] - z0, values[:, index(Command, "vz")]
    drawing = values[:, index(Command, "stroke")] >= 0
    np.testing.assert_allclose(z[drawing], offset_mm * 1e-3, atol=1e-12)
    up = max(lift + offset_mm * 1e-3, clearance)
    assert z[0] == pytest.approx(up) and z.max() == pytest.approx(up)
    assert z[0] > 0  # the start pose is above the surface
    np.testing.assert_allclose(np.gradient(z, t)[1:-1], vz[1:-1], atol=0.02 * np.abs(vz).max())


def test_wrist_force_sensor_reads_its_joint():
    dut = WristForceSensor(sensor_joint_index=1)
    context = dut.CreateDefaultContext()
    forces = [SpatialForce([9, 9, 9], [9, 9, 9]), SpatialForce([0.1, 0.2, 0.3], [1, 2, 3])]
    dut.reaction_forces_input.FixValue(context, forces)
    np.testing.assert_allclose(dut.wrench_output.Eval(context), [0.1, 0.2, 0.3, 1, 2, 3])


def test_contact_force_from_the_wrench():
    """A tool pointing down, at rest, pressing 2 N: the flange holds it against contact and
    weight; the contact force is recovered from what the sensor reads in its own frame."""
    from pydrake.math import RotationMatrix

    from drake_systems.wrist_force_sensor import contact_force_W

    m = 0.45
    R_WS = RotationMatrix.MakeXRotation(np.pi).multiply(RotationMatrix.MakeZRotation(0.3)).matrix()
    F_contact_W = np.array([0.3, -0.1, 2.0])
    F_flange_W = -F_contact_W - m * np.array([0, 0, -9.81])  # equilibrium of the tool
    f_S = R_WS.T @ F_flange_W
    np.testing.assert_allclose(contact_force_W(R_WS, f_S, m), F_contact_W, atol=1e-12)


def test_contact_force_reader_sums_the_tool_contact_with_its_sign():
    """A 5 mm rigid sphere resting on a compliant box: the force on the tool is its weight
    upwards when the tool is the sphere, and the same force downwards when the tool is
    the box; the centroid is under the sphere; the contact is hydroelastic."""
    from pydrake.geometry import (
        AddCompliantHydroelasticProperties,
        AddRigidHydroelasticProperties,
        Box,
        ProximityProperties,
        Sphere,
    )
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
    from pydrake.multibody.tree import SpatialInertia
    from pydrake.systems.framework import DiagramBuilder

    from drake_systems.contact_force_reader import ContactForceReader

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, contact_model="hydroelastic"), builder
    )
    mass, radius = 0.2, 0.005
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(mass, radius))
    rigid = ProximityProperties()
    AddRigidHydroelasticProperties(0.001, rigid)
    soft = ProximityProperties()
    AddCompliantHydroelasticProperties(0.002, 1e7, soft)
    for props in (rigid, soft):
        props.AddProperty("material", "coulomb_friction", CoulombFriction(0.3, 0.3))
    ball_id = plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(radius), "ball", rigid)
    box_id = plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform([0, 0, -0.005]), Box(0.05, 0.05, 0.01), "box", soft
    )
    plant.Finalize()
    diagram = builder.Build()
    sim = Simulator(diagram)
    plant.SetFreeBodyPose(
        plant.GetMyMutableContextFromRoot(sim.get_mutable_context()),
        ball,
        RigidTransform([0.01, -0.02, radius - 1e-4]),
    )
    sim.AdvanceTo(1.0)  # at rest on the box
    results = plant.get_contact_results_output_port().Eval(
        plant.GetMyContextFromRoot(sim.get_context())
    )
    for tool_ids, sign in (({ball_id}, 1.0), ({box_id}, -1.0)):
        dut = ContactForceReader(tool_geometry_ids=tool_ids)
        context = dut.CreateDefaultContext()
        dut.contact_results_input.FixValue(context, results)
        c = Contact(dut.contact_output.Eval(context))
        np.testing.assert_allclose([c.fx, c.fy, c.fz], [0, 0, sign * mass * 9.81], atol=2e-3)
        np.testing.assert_allclose([c.cx, c.cy], [0.01, -0.02], atol=2e-4)
        assert abs(c.cz) < 1e-3 and 0 < c.area < np.pi * radius**2
        assert c.num_hydroelastic == 1 and c.num_point == 0
    # no contact: all zero
    dut = ContactForceReader(tool_geometry_ids={ball_id})
    context = dut.CreateDefaultContext()
    from pydrake.multibody.plant import ContactResults

    dut.contact_results_input.FixValue(context, ContactResults())
    np.testing.assert_array_equal(dut.contact_output.Eval(context), np.zeros(size(Contact)))


def test_logger_columns(arm):
    plant, models, q0 = arm
    dut = ForceLogger(
        sinks={},
        control_plant=plant,
        tip_frame=models.tip_frame,
        sensor_frame=models.sensor_frame,
        tool_mass_kg=models.tool_mass_kg,
        surface=make_surface("plate", p_WPlate),
    )
    for name in ("x", "y", "z", "u", "v", "u_cmd", "fz", "fz_cmd", "q1", "q6", "tau6"):
        assert name in dut.columns
    contact = Contact(np.zeros(size(Contact)))
    contact.fz, contact.fx, contact.area = 1.25, -0.1, 3e-7
    command = _command([0.4, 0.01, 0.1], v=[0.02, -0.03, 0], fz=1.5, stroke=2.0)
    # the plant's generalized contact forces of a wrench on the tool, J^T W, with a
    # moment about the tip (a patch off its centre) that the force does not depend on
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, models.tip_frame, np.zeros(3), *[plant.world_frame()] * 2
    )
    tau_c = J.T @ np.r_[0.002, -0.001, 0.0, -0.1, 0.0, 1.25]
    state = np.tile(np.r_[q0, np.zeros(6)], (2, 1))
    table = dut.assemble(
        np.array([0.0, 1e-3]),
        state=state,
        wrench=np.zeros((2, 6)),
        contact=dut.contacts(state, np.tile(tau_c, (2, 1)), np.tile(contact[:], (2, 1))),
        command=np.tile(command, (2, 1)),
        torque=np.tile(np.arange(6.0), (2, 1)),
    )
    assert table.data.shape == (2, 1 + len(dut.columns)) and len(table) == 2
    row = dict(zip(table.header(), table.data[1], strict=True))
    assert row["t"] == 1e-3 and row["fz_cmd"] == 1.5 and row["x_cmd"] == 0.4
    assert row["fz"] == pytest.approx(1.25, abs=1e-9) and row["fx"] == pytest.approx(-0.1, abs=1e-9)
    assert row["contact_area"] == 3e-7
    assert row["vy_cmd"] == -0.03 and row["stroke"] == 2 and row["tau6"] == 5.0
    assert row["q2"] == q0[1]
    np.testing.assert_allclose(table["fz"], [1.25, 1.25], atol=1e-9)
    np.testing.assert_allclose([row["x"], row["y"], row["z"]], p_WPlate + [0, 0, 0.005], atol=2e-5)
    # a zero wrench, less the tool's weight, reads as m g of contact force
    assert row["fz_sensor"] == pytest.approx(models.tool_mass_kg * 9.81)


@pytest.mark.parametrize("fz_cmd, acting", [(1.0, True), (0.0, False)])
def test_friction_feedforward_cancels_the_sensed_tangential_force(arm, fz_cmd, acting):
    """In contact, the sensed contact force along the surface (friction) is compensated
    through J_v^T, low-passed at friction_filter_hz; the DOB's state is the same as
    without it (the feed-forward is kept out of its input); the tool up, nothing."""
    from drake_systems.wrist_force_sensor import GRAVITY_W

    plant, models, q0 = arm
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    world = plant.world_frame()
    p = plant.CalcRelativeTransform(ctx, world, models.tip_frame).translation()
    R_WS = plant.CalcRelativeTransform(ctx, world, models.sensor_frame).rotation().matrix()
    f_W = np.array([0.3, -0.2, 1.0])  # on the tool, from the plate: friction and 1 N normal
    f_S = -R_WS.T @ (f_W + models.tool_mass_kg * GRAVITY_W)
    wrench = np.r_[np.zeros(3), f_S]
    steps, hz = 5, 40.0
    taus, dob = {}, {}
    for ff in (0.0, 1.0):
        gains = ControllerGains(sensor_tare_s=0.0, friction_feedforward=ff, friction_filter_hz=hz)
        dut = _controller(arm, gains)
        command = _command(p, fz=fz_cmd)
        context = _initialized_context(dut, q0, command)
        dut.wrench_input.FixValue(context, wrench)
        for _ in range(steps):
            update = dut.EvalUniquePeriodicDiscreteUpdate(context)
            x = update.get_vector(dut.filter_state_index).get_value().copy()
            context.SetDiscreteState(dut.filter_state_index, x)
        taus[ff] = update.get_vector(dut.torque_state_index).get_value().copy()
        dob[ff] = dut.filter_block(x, DOB_W)
    if not acting:
        np.testing.assert_array_equal(taus[1.0], taus[0.0])
        return
    keep = 1 / (1 + 2 * np.pi * hz * 1e-3)
    f_t = (1 - keep**steps) * np.array([0.3, -0.2, 0.0])
    J_v = _tip_jacobian(plant, ctx, models)[3:]
    np.testing.assert_allclose(taus[1.0] - taus[0.0], -J_v.T @ f_t, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(dob[1.0], dob[0.0], rtol=1e-9, atol=1e-12)


def test_scenario_compensates_friction_unless_told_not_to():
    from drake_systems.scenario import Scenario

    assert Scenario().effective_gains().friction_feedforward == 1.0
    assert Scenario(friction_compensation=False).effective_gains().friction_feedforward == 0.0
    # without force feedback the sensor is not read
    assert Scenario(force_control=False).effective_gains().friction_feedforward == 0.0
    half = Scenario(gains=ControllerGains(friction_feedforward=0.5))
    assert half.effective_gains().friction_feedforward == 0.5
    for bad in ({"friction_feedforward": 1.5}, {"friction_filter_hz": 0.0}):
        with pytest.raises(ValueError, match="friction"):
            ControllerGains(**bad)
