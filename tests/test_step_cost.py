"""System level: what the 1 ms step computes its own way for speed (docs/DESIGN.md, "The
controller") is what Drake computes: the controller's compiled chain kinematics, the touch
source's command lookup, and the contact force logged as generalized forces."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.trajectories import PiecewisePolynomial

from drake_systems.chain_kinematics import SerialChain, chain_kinematics
from drake_systems.command_samples import CommandSamples
from drake_systems.signals import Command, index, size
from drake_systems.station import make_cell, make_control_plant


@pytest.mark.parametrize("arm", ["arm6", "xarm6", "panda", "iiwa"])
@pytest.mark.parametrize("tool", ["pen", "grinder"])
def test_chain_kinematics_is_drakes(arm, tool):
    """Pose, Jacobian, bias acceleration and gravity torque at random states match the
    plant's own calls on the shipped arm and three real ones (6 and 7 joints)."""
    cell = make_cell(arm, tool=tool)
    plant, models = make_control_plant(tool, cell)
    chain = SerialChain.of(plant, models.tip_frame)
    context = plant.CreateDefaultContext()
    world, tip, n = plant.world_frame(), models.tip_frame, plant.num_positions()
    rng = np.random.default_rng(7)
    for _ in range(10):
        q, v = rng.uniform(-2.5, 2.5, n), rng.uniform(-3.0, 3.0, n)
        plant.SetPositionsAndVelocities(context, np.r_[q, v])
        X_WT, J, bias, tau_g = chain_kinematics(q, v, *chain.arrays)
        want = plant.CalcRelativeTransform(context, world, tip).GetAsMatrix34()
        np.testing.assert_allclose(X_WT, want, atol=1e-12)
        want = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, tip, np.zeros(3), world, world
        )
        np.testing.assert_allclose(J, want, atol=1e-12)
        want = plant.CalcBiasSpatialAcceleration(
            context, JacobianWrtVariable.kV, tip, np.zeros(3), world, world
        ).get_coeffs()
        np.testing.assert_allclose(bias, want, atol=1e-10)
        want = plant.CalcGravityGeneralizedForces(context)
        assert np.abs(want).max() > 1.0  # the test means something: gravity loads the arm
        np.testing.assert_allclose(tau_g, want, atol=1e-10)


def test_chain_refuses_a_joint_that_is_not_revolute():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, SpatialInertia

    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia.SolidSphereWithMass(1.0, 0.1)
    a = plant.AddRigidBody("a", inertia)
    b = plant.AddRigidBody("b", inertia)
    plant.AddJoint(RevoluteJoint("r", plant.world_frame(), a.body_frame(), [0, 0, 1]))
    plant.AddJoint(PrismaticJoint("p", a.body_frame(), b.body_frame(), [1, 0, 0]))
    plant.Finalize()
    with pytest.raises(ValueError, match="not revolute"):
        SerialChain.of(plant, b.body_frame())


def test_command_samples_evaluate_as_the_first_order_hold():
    """At knots, between them and after the end the lookup gives the trajectory's value,
    with the stroke and glyph indices of the nearer knot."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(5e-4, 2e-3, 40))
    values = rng.normal(size=(40, size(Command)))
    stroke, glyph = index(Command, "stroke"), index(Command, "glyph")
    values[:, stroke] = np.arange(40) % 3 - 1
    values[:, glyph] = np.arange(40) // 10
    traj = PiecewisePolynomial.FirstOrderHold(t, values.T)
    dut = CommandSamples(t, values)
    for s in np.r_[t, rng.uniform(t[0], t[-1], 200)]:
        got, want = dut.at(s), traj.value(s)[:, 0]
        k = int(np.argmin(np.abs(t - s)))
        want[stroke], want[glyph] = values[k, stroke], values[k, glyph]
        np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(dut.at(t[-1] + 5.0), values[-1], atol=1e-12)
    np.testing.assert_allclose(dut.trajectory().vector_values(t), values.T, atol=1e-12)
    np.testing.assert_allclose(dut.at(t[0] - 1.0), values[0], atol=1e-12)


@pytest.mark.parametrize("arm", ["arm6", "panda"])
def test_logged_kinematics_and_contact_force_are_drakes(arm):
    """After the run the logger resolves every sample in one compiled call: the tip's
    pose and the contact force of the generalized contact forces J^T W match the plant's
    per-sample calls and least squares, on a 6- and a 7-DOF arm."""
    from drake_systems.force_logger import ForceLogger
    from drake_systems.surfaces import make_surface

    cell = make_cell(arm)
    plant, models = make_control_plant("pen", cell)
    logger = ForceLogger(
        sinks={},
        control_plant=plant,
        tip_frame=models.tip_frame,
        sensor_frame=models.sensor_frame,
        tool_mass_kg=models.tool_mass_kg,
        surface=make_surface("plate", np.zeros(3)),
    )
    n = plant.num_positions()
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.0, 2.0, (8, n))
    wrench = rng.normal(size=(8, 6))
    context = plant.CreateDefaultContext()
    world, tip = plant.world_frame(), models.tip_frame
    X, J = logger.chain.tip_kinematics(q)
    tau_c = np.empty((8, n))
    for k in range(8):
        plant.SetPositions(context, q[k])
        want = plant.CalcRelativeTransform(context, world, tip).GetAsMatrix34()
        np.testing.assert_allclose(X[k], want, atol=1e-12)
        Jk = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, tip, np.zeros(3), world, world
        )
        np.testing.assert_allclose(J[k], Jk, atol=1e-12)
        tau_c[k] = Jk.T @ wrench[k]
    tau_c[3] = 0.0  # a sample out of contact reads zero
    state = np.c_[q, np.zeros((8, n))]
    got = logger.contact_forces_W(state, tau_c)
    np.testing.assert_allclose(np.delete(got, 3, 0), np.delete(wrench[:, 3:], 3, 0), atol=1e-9)
    np.testing.assert_array_equal(got[3], np.zeros(3))


def test_the_controller_evaluates_the_command_trajectory_at_its_update_time():
    """The controller reads the touch source's whole trajectory and takes the command at
    the context's time: its update at t between two knots equals its update with that
    interpolated command held constant, and differs from the knots' own."""
    from drake_systems.impedance_dob_controller import ImpedanceDobController
    from drake_systems.reach import Q_SEED, solve_tip_ik
    from drake_systems.scenario import TABLE_II_INERTIA, ControllerGains
    from drake_systems.station import p_WPlate

    plant, models = make_control_plant("pen")
    q0 = solve_tip_ik(plant, models.tip_frame, p_WPlate + [0, 0, 0.005], Q_SEED)
    dut = ImpedanceDobController(
        control_plant=plant,
        tip_frame=models.tip_frame,
        sensor_frame=models.sensor_frame,
        tool_mass_kg=models.tool_mass_kg,
        gains=ControllerGains(nominal_inertia=TABLE_II_INERTIA),
    )
    first, second = np.zeros(size(Command)), np.zeros(size(Command))
    for c, dx in ((first, 0.0), (second, 4e-3)):
        c[index(Command, "x") : index(Command, "z") + 1] = p_WPlate + [dx, 0, 0.005]
        c[index(Command, "tx")], c[index(Command, "nz")] = 1.0, 1.0
    trajectory = CommandSamples(np.array([0.0, 0.01]), np.stack([first, second]))

    def torque(samples, t):
        # the filters at rest at the command of time t, then one update there
        context = dut.CreateDefaultContext()
        dut.state_input.FixValue(context, np.r_[q0, np.zeros(6)])
        dut.wrench_input.FixValue(context, np.zeros(6))
        dut.command_input.FixValue(context, CommandSamples.constant(trajectory.at(t)))
        dut.ExecuteInitializationEvents(context)
        dut.command_input.FixValue(context, samples)
        context.SetTime(t)
        update = dut.EvalUniquePeriodicDiscreteUpdate(context)
        return update.get_vector(dut.torque_state_index).get_value().copy()

    between = torque(trajectory, 0.004)
    held = torque(CommandSamples.constant(trajectory.at(0.004)), 0.004)
    np.testing.assert_allclose(between, held, atol=1e-12)
    assert np.abs(between - torque(CommandSamples.constant(first), 0.004)).max() > 1e-3
    np.testing.assert_allclose(trajectory.at_times([0.004, 0.02]), [trajectory.at(0.004), second])
