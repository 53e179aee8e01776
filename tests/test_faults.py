"""Faults of a real cell and the DOB switch (system and diagram level): each fault changes
the simulated cell and only it, never the controller's model, and --no-dob takes the
disturbance compensation out."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_systems.diagram import build_diagram
from drake_systems.faults import add_actuation_delay, add_sensor_faults, add_torque_limit
from drake_systems.plan import make_plan
from drake_systems.scenario import FAULTS, Faults, Scenario
from drake_systems.station import add_station_models

WRENCH = np.array([0.01, -0.02, 0.0, 0.1, 0.2, -1.5])


def test_faults_parse_and_name_themselves():
    f = Faults.parse(["sensor-noise:0.05", "tilt:2", "none"])
    assert f.sensor_noise_n == 0.05 and f.tilt_deg == 2.0
    assert f.active() == {"sensor-noise": 0.05, "tilt": 2.0}
    assert f.label() == "sensor-noise:0.05+tilt:2" and Faults().label() == "none"
    assert Faults.parse(["torque-limit:40"]).torque_limit_nm == 40
    assert set(FAULTS) == {
        "sensor-noise",
        "sensor-bias",
        "sensor-delay",
        "actuation-delay",
        "tilt",
        "friction",
        "tool-mass",
        "link-mass",
        "torque-limit",
    }
    with pytest.raises(ValueError, match="unknown fault 'wobble:1'"):
        Faults.parse(["wobble:1"])
    with pytest.raises(ValueError, match="fault tilt: 'x' is not a number"):
        Faults.parse(["tilt:x"])
    with pytest.raises(ValueError, match="fault friction: -1 x must be positive"):
        Faults.parse(["friction:-1"])
    with pytest.raises(ValueError, match="fault sensor-noise: -0.1 N RMS must not be negative"):
        Faults(sensor_noise_n=-0.1)


def _sensor_chain(faults, steps=400, dt=1e-3):
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(WRENCH))
    port = add_sensor_faults(builder, source.get_output_port(), faults, dt)
    log = LogVectorOutput(port, builder, publish_period=dt)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(steps * dt)
    return log.FindLog(simulator.get_context()).data()


def test_sensor_faults_add_noise_bias_and_delay_on_the_force():
    assert np.allclose(_sensor_chain(Faults())[:, -1], WRENCH)  # no fault: the sensor itself
    biased = _sensor_chain(Faults(sensor_bias_n=0.3))
    assert np.allclose(biased[:, -1], WRENCH + [0, 0, 0, 0, 0, 0.3])
    noisy = _sensor_chain(Faults(sensor_noise_n=0.05))
    deviation = noisy - WRENCH[:, None]
    assert np.allclose(deviation[:3], 0.0)  # torques untouched
    assert 0.04 < np.std(deviation[3:]) < 0.06
    delayed = _sensor_chain(Faults(sensor_delay_ms=5.0), steps=50)
    assert np.allclose(delayed[:, :5], 0.0) and np.allclose(delayed[:, 8:], WRENCH[:, None])


def test_the_actuation_delay_holds_the_torque_back_whole_steps():
    """actuation-delay:2 at 1 ms: a torque step reaches the motors two steps later; no
    delay is the controller's own port."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.array([1.0, -2.0])))
    port = add_actuation_delay(
        builder, source.get_output_port(), Faults(actuation_delay_ms=2), 1e-3
    )
    log = LogVectorOutput(port, builder, publish_period=1e-3)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.006)
    data = log.FindLog(simulator.get_context()).data()
    # the log samples the delay's output before that step's update: zero through t = 2 ms
    assert np.allclose(data[:, :3], 0.0) and np.allclose(data[:, 3:], [[1.0], [-2.0]])
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    assert add_actuation_delay(builder, source.get_output_port(), Faults(), 1e-3) is (
        source.get_output_port()
    )


def test_the_torque_limit_saturates_what_the_controller_commands():
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.array([50.0, -50.0, 3.0])))
    port = add_torque_limit(builder, source.get_output_port(), Faults(torque_limit_nm=10.0))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    assert np.allclose(
        port.Eval(diagram.GetSubsystemContext(port.get_system(), context)), [10, -10, 3]
    )
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    assert add_torque_limit(builder, source.get_output_port(), Faults()) is source.get_output_port()


def _station(faults):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    models = add_station_models(plant, "pen", faults)
    plant.Finalize()
    return plant, scene_graph, models


def test_model_faults_change_masses_friction_and_tilt():
    nominal_plant, nominal_sg, nominal = _station(Faults())
    plant, sg, models = _station(
        Faults(link_mass_factor=1.1, tool_mass_factor=1.2, friction_factor=2.0, tilt_deg=2.0)
    )
    for b in nominal_plant.GetBodyIndices(nominal.arm):
        m0 = nominal_plant.get_body(b).default_mass()
        m1 = plant.GetBodyByName(nominal_plant.get_body(b).name(), models.arm).default_mass()
        assert m1 == pytest.approx(1.1 * m0)
    assert models.tool_mass_kg == pytest.approx(1.2 * nominal.tool_mass_kg)

    def work_piece(p, sg_):
        (gid,) = p.GetCollisionGeometriesForBody(p.world_body())
        return gid, sg_.model_inspector()

    def mu(p, sg_):
        gid, inspector = work_piece(p, sg_)
        props = inspector.GetProximityProperties(gid)
        return props.GetProperty("material", "coulomb_friction").dynamic_friction()

    assert mu(plant, sg) == pytest.approx(2.0 * mu(nominal_plant, nominal_sg))
    gid, inspector = work_piece(plant, sg)
    normal = inspector.GetPoseInFrame(gid).rotation().matrix()[:, 2]
    assert math.degrees(math.acos(normal[2])) == pytest.approx(2.0)


def test_the_controller_keeps_the_nominal_model_and_the_dob_switch():
    from drake_systems.controller_steps import GAINS

    _, nominal = build_diagram(make_plan(Scenario()))
    _, faulty = build_diagram(make_plan(Scenario(faults=Faults(tool_mass_factor=1.2), dob=False)))
    k0, k1 = nominal.controller._torque_constants, faulty.controller._torque_constants
    assert k1[GAINS.tool_mass] == pytest.approx(k0[GAINS.tool_mass])  # the model's tool mass
    assert faulty.models.tool_mass_kg == pytest.approx(1.2 * nominal.models.tool_mass_kg)
    assert k0[GAINS.dob_on] == 1.0 and k1[GAINS.dob_on] == 0.0
    assert Scenario(dob=False).to_dict()["gains"]["disturbance_observer"] is True  # the gains given
    assert Scenario(dob=False).effective_gains().disturbance_observer is False


def test_what_the_dob_buys_in_a_short_run():
    """Without the DOB the arm tracks its command worse (about twice the error in the
    first 2.5 s): the nominal inertias alone do not model the arm's coupling."""
    from hcvae_app.run import simulate

    errors = {}
    for dob in (True, False):
        r = simulate(
            make_plan(Scenario(dob=dob)), progress=False, record_html=False, duration_s=2.5
        )
        ex, ey = r.log["x"] - r.log["x_cmd"], r.log["y"] - r.log["y_cmd"]
        errors[dob] = np.sqrt(np.mean(ex**2 + ey**2))
    assert errors[False] > 1.5 * errors[True]
