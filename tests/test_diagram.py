"""Diagram level: the models, hydroelastic contact, and a short end-to-end run."""

import base64
import json
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_systems.diagram import build_diagram, set_start_pose
from drake_systems.plan import make_plan
from drake_systems.reach import Q_SEED, solve_tip_ik
from drake_systems.scenario import TABLE_II_INERTIA, Scenario
from drake_systems.signals import Command, Contact, index
from drake_systems.station import make_control_plant, p_WPlate
from hcvae.decode import latents_for_seed
from hcvae.registry import stroke_order_model
from hcvae_app.run import SimulationFailure, simulate


@pytest.mark.parametrize("tool", ["pen", "grinder"])
def test_arm_inertia_matches_table_two(tool):
    plant, models = make_control_plant(tool)
    q = solve_tip_ik(plant, models.tip_frame, p_WPlate, Q_SEED)
    assert q is not None
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    diag = np.diag(plant.CalcMassMatrix(ctx))
    np.testing.assert_allclose(diag, TABLE_II_INERTIA, rtol=0.3)
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        assert actuator.default_rotor_inertia() > 0 and actuator.effort_limit() < np.inf
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_positions() == 1:
            assert np.isfinite(joint.position_upper_limits()).all()


def test_smoke_contact_is_hydroelastic():
    diagram, h = build_diagram(make_plan(Scenario(char="I", touch="pen-short")))
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    # from the first commanded contact, 0.2 s on
    trajectory = h.command_trajectory(context)
    row = index(Command, "stroke")
    stroke = np.array([trajectory.value(t)[row, 0] for t in np.arange(0, 2, 0.01)])
    t_contact = np.arange(0, 2, 0.01)[np.argmax(stroke >= 0)]
    sim.AdvanceTo(t_contact + 0.2)
    results = h.plant.get_contact_results_output_port().Eval(h.plant.GetMyContextFromRoot(context))
    assert results.num_hydroelastic_contacts() > 0
    assert results.num_point_pair_contacts() == 0
    contact = Contact(
        h.contact_reader.contact_output.Eval(h.contact_reader.GetMyContextFromRoot(context))
    )
    assert 0.2 < contact.fz < 3.0  # pressing about the pen's 1 N
    # the sensor agrees with the contact results (it also feels the tool's inertia)
    table = h.logger.table(context)
    assert abs(np.mean(table["fz"][-100:]) - np.mean(table["fz_sensor"][-100:])) < 0.05
    # the log's last row is the current state's: held signals are not a step behind
    assert table["t"][-1] == pytest.approx(context.get_time())
    # the logged force (from the generalized contact forces) is the contact results'
    assert table["fz"][-1] == pytest.approx(contact.fz, rel=1e-4)
    q = h.plant.GetPositions(h.plant.GetMyContextFromRoot(context), h.models.arm)
    np.testing.assert_array_equal([table[f"q{i + 1}"][-1] for i in range(len(q))], q)


def test_a_context_with_another_z_point_starts_and_commands_its_own_letter():
    """The command and the start pose come from the context that runs: a context whose
    StrokeOrderSource carries another z_point draws that letter variant from its own
    start, with nothing decoded outside the systems."""
    scenario = Scenario(char="A", touch="pen-short")
    diagram, h = build_diagram(make_plan(scenario))
    default = diagram.CreateDefaultContext()
    other = diagram.CreateDefaultContext()
    z = latents_for_seed(11, letter=stroke_order_model("A")).z_point
    h.stroke_order.GetMyMutableContextFromRoot(other).get_mutable_numeric_parameter(
        h.stroke_order.z_point_parameter_index
    ).SetFromVector(z)
    np.testing.assert_allclose(h.stroke_points(other), stroke_order_model("A").decode(z))
    p0 = h.command_trajectory(default).value(0.0)[:, 0]
    p1 = h.command_trajectory(other).value(0.0)[:, 0]
    assert np.linalg.norm(p1[:2] - p0[:2]) > 1e-4  # another first stroke
    q_default = h.plant.GetPositions(h.plant.GetMyContextFromRoot(default), h.models.arm)
    q_other = set_start_pose(h, other)
    assert np.abs(q_other - q_default).max() > 1e-4
    # the controller starts from the arm the context holds
    sim = Simulator(diagram, other)
    sim.Initialize()
    ctl = h.controller
    x = ctl.GetMyContextFromRoot(other).get_discrete_state(ctl.filter_state_index).get_value()
    np.testing.assert_array_equal(ctl.filter_block(x, 0), q_other)
    ctx = h.plan.control_plant.CreateDefaultContext()
    h.plan.control_plant.SetPositions(ctx, q_other)
    X_WT = h.plan.control_plant.CalcRelativeTransform(
        ctx, h.plan.control_plant.world_frame(), h.plan.control_models.tip_frame
    )
    np.testing.assert_allclose(X_WT.translation(), p1[:3], atol=2e-5)


@pytest.fixture(scope="module")
def letter_i_run(tmp_path_factory):
    """The whole letter "I", every output written (about 10 s)."""
    out = tmp_path_factory.mktemp("run_I")
    result = simulate(make_plan(Scenario(char="I", touch="pen-short")), out_dir=out, progress=False)
    return result, out


def test_end_to_end_letter_i(letter_i_run):
    result, out = letter_i_run
    for name in (
        "log.csv",
        "summary.json",
        "diagram.svg",
        "plate.png",
        "forces.png",
        "replay.html",
    ):
        assert (out / name).stat().st_size > 500, name
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["scenario"]["char"] == "I" and s["scenario"]["tool"] == "pen"
    assert s["warnings"] == [] and s["diagram"] == "diagram.svg"
    np.testing.assert_allclose(s["stroke_points"], stroke_order_model("I").decode())
    assert s["force_rmse_n"] < 0.25
    assert s["position_rmse_xy_m"] < 0.5e-3
    assert s["contact_fraction"] > 0.95
    assert s["mark_completeness"] > 0.95  # the ink covers the commanded stroke
    assert s["max_force_n"] < s["safety_force_n"]
    # the replay holds the growing mark, the force arrow, the commanded path and the camera
    commands = b"".join(
        base64.b64decode(m)
        for m in re.findall(r'base64,([^"]+)"', (out / "replay.html").read_text())
    )
    assert commands.count(b"/replay/mark/") > 4  # pieces, and their visibility keys
    for part in (b"/replay/force/arrow", b"/replay/commanded_path", b"set_target"):
        assert part in commands, part
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    for col in ("t", "x", "y", "z", "x_cmd", "y_cmd", "z_cmd", "fz", "fz_cmd", "q1", "tau6"):
        assert col in header
    # plate.png shows the stroke: a vertical band of ink about the letter's 40 mm
    img = result.mark_image
    rows, cols = np.nonzero(img > 0.5)
    height = (rows.max() - rows.min()) * 0.06 / img.shape[0]
    width = (cols.max() - cols.min()) * 0.06 / img.shape[1]
    assert 0.035 < height < 0.046 and 0.001 < width < 0.008
    assert "<svg" in (out / "diagram.svg").read_text()[:500]


@pytest.mark.parametrize("force_control", [True, False])
def test_a_deep_negative_offset_meets_the_safety_stop(force_control):
    """-8 mm, near the accepted range's end, with Table II's slow force loop or none: the
    tool starts above the plate, lowers into it and presses past the safety limit; the
    run stops and says so, and what ran is kept."""
    scenario = Scenario(char="I", touch="pen-short", height_offset_mm=-8.0,
                        force_control=force_control, force_gain="table2")  # fmt: skip
    with pytest.raises(SimulationFailure, match="over the safety limit 60 N") as stop:
        simulate(make_plan(scenario), progress=False, record_html=False)
    log = stop.value.result.log
    assert log["z"][0] > p_WPlate[2] + 1e-3 and log["fz"][0] == 0.0  # started above
    assert stop.value.result.summary["completed"] is False


def test_the_contact_force_gain_holds_a_deep_negative_offset():
    """The same -8 mm with the default force gain (from the contact stiffness): the force
    loop holds the tool on the plate near its commanded force, where Table II's presses
    it past 60 N; the offset costs a steady force error of Kp_z * 8 mm / Kf_z (0.4 N)."""
    scenario = Scenario(char="I", touch="pen-short", height_offset_mm=-8.0)
    r = simulate(make_plan(scenario), progress=False, record_html=False)
    s = r.summary
    assert s["completed"] and s["controller"]["force_gain"]["rule"] == "contact"
    assert s["max_force_n"] < 15.0 and s["force_rmse_n"] < 0.6
    assert s["position_rmse_xy_m"] < 3e-4


def test_a_raised_run_without_force_control_says_it_drew_nothing():
    """+2 mm without force control never touches (Fig. 17): a completed simulation, but
    the summary says that nothing was drawn."""
    r = simulate(
        make_plan(Scenario(char="I", touch="pen-short", height_offset_mm=2.0, force_control=False)),
        progress=False,
        record_html=False,
    )
    assert r.summary["completed"] and r.summary["contact_fraction"] == 0.0
    assert len(r.summary["warnings"]) == 1 and "never touched" in r.summary["warnings"][0]


def test_a_fixed_command_is_what_the_controller_and_the_log_get():
    """With `fixed_command`, the station plays the plan's command as it stands, not the
    one the touch decodes: a force step put into the plan's command is the logged
    reference, and the measured force follows it."""
    from dataclasses import replace

    from drake_systems.command_samples import CommandSamples

    plan = make_plan(Scenario(char="I", touch="pen-short"))
    fz = index(Command, "fz")
    values = plan.command.values.copy()
    pressing = values[:, fz] > 0
    values[pressing, fz] = 2.0  # twice the pen's force, as a step
    plan = replace(plan, command=CommandSamples(plan.command.times, values))
    result = simulate(plan, progress=False, record_html=False, fixed_command=True)
    log = result.log
    t, fz_cmd, fz_meas = (np.asarray(log[c]) for c in ("t", "fz_cmd", "fz"))
    expected = plan.command.at_times(t)[:, fz]
    np.testing.assert_allclose(fz_cmd, expected, atol=1e-9)
    drawing = np.asarray(log["stroke"]) >= 0
    assert np.isclose(fz_cmd[drawing], 2.0).mean() > 0.5
    # the arm presses with the new force, not the decoded touch's (about 1 N)
    steady = drawing & np.isclose(fz_cmd, 2.0) & (t > t[drawing][0] + 0.5)
    assert steady.sum() > 100
    assert abs(np.median(fz_meas[steady]) - 2.0) < 0.3
