"""Diagram level: the models, hydroelastic contact, and a short end-to-end run."""

import json
import subprocess
import sys

import numpy as np
import pytest
from drake_systems.run import simulate
from pydrake.systems.analysis import Simulator

from drake_systems.diagram import build_diagram
from drake_systems.reach import Q_SEED, solve_tip_ik
from drake_systems.scenario import ControllerGains, Scenario
from drake_systems.station import make_control_plant, p_WPlate
from tests.conftest import ROOT


@pytest.mark.parametrize("tool", ["pen", "grinder"])
def test_arm_inertia_matches_table_two(tool):
    plant, models = make_control_plant(tool)
    q = solve_tip_ik(plant, models.tip_frame, p_WPlate, Q_SEED)
    assert q is not None
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    diag = np.diag(plant.CalcMassMatrix(ctx))
    np.testing.assert_allclose(diag, ControllerGains().nominal_inertia, rtol=0.3)
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        assert actuator.default_rotor_inertia() > 0 and actuator.effort_limit() < np.inf
    for j in plant.GetJointIndices():
        joint = plant.get_joint(j)
        if joint.num_positions() == 1:
            assert np.isfinite(joint.position_upper_limits()).all()


def test_smoke_contact_is_hydroelastic():
    diagram, h = build_diagram(Scenario(char="I", touch="pen-short"))
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    # from the first commanded contact, 0.2 s on
    stroke = np.array([h.trajectory.value(t)[10, 0] for t in np.arange(0, 2, 0.01)])
    t_contact = np.arange(0, 2, 0.01)[np.argmax(stroke >= 0)]
    sim.AdvanceTo(t_contact + 0.2)
    results = h.plant.get_contact_results_output_port().Eval(h.plant.GetMyContextFromRoot(context))
    assert results.num_hydroelastic_contacts() > 0
    assert results.num_point_pair_contacts() == 0
    contact = h.contact_reader.contact_output.Eval(h.contact_reader.GetMyContextFromRoot(context))
    assert 0.2 < contact[2] < 3.0  # pressing about the pen's 1 N
    # the sensor agrees with the contact results (it also feels the tool's inertia)
    table = h.logger.table(context)
    cols = ["t", *h.logger.columns]
    fz, fs = table[:, cols.index("fz")], table[:, cols.index("fz_sensor")]
    assert abs(np.mean(fz[-100:]) - np.mean(fs[-100:])) < 0.05
    # the log's last row is the current state's: held signals are not a step behind
    assert table[-1, 0] == pytest.approx(context.get_time())
    assert table[-1, cols.index("fz")] == contact[2]
    q = h.plant.GetPositions(h.plant.GetMyContextFromRoot(context), h.models.arm)
    np.testing.assert_array_equal(table[-1, cols.index("q1") : cols.index("q6") + 1], q)


@pytest.fixture(scope="module")
def letter_i_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run_I")
    result = simulate(Scenario(char="I", touch="pen-short"), out_dir=out, progress=False)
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
    assert s["force_rmse_n"] < 0.25
    assert s["position_rmse_xy_m"] < 0.5e-3
    assert s["contact_fraction"] > 0.95
    assert s["mark_completeness"] > 0.95  # the ink covers the commanded stroke
    assert s["max_force_n"] < s["safety_force_n"]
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


def _cli(*args):
    return subprocess.run(
        [sys.executable, str(ROOT / "tools" / "run_diagram.py"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )


@pytest.mark.parametrize(
    "args, words",
    [
        (["--char", "Q"], "no stroke-order model for letter 'Q'; available: A, E"),
        (["--touch", "soft"], "no touch model 'soft'; available"),
        (["--tool", "brush"], "unknown tool 'brush'; available: pen, grinder"),
        (["--out", "/proc/forbidden"], "cannot write there"),
        (["--char", "I", "--height-offset-mm", "600", "--no-html"], "outside the arm's reach"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(args, words, tmp_path):
    r = _cli(*args) if "--out" in args else _cli(*args, "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert "Traceback" not in r.stderr


def test_show_diagram_draws_the_hierarchy(tmp_path):
    out = tmp_path / "d.svg"
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "show_diagram.py"), "--char", "T",
                        "--depth", "1", "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    svg = out.read_text()
    for name in (
        "stroke_order",
        "touch",
        "impedance_dob_controller",
        "plate_mark_map",
        "wrist_force_sensor",
    ):
        assert name in svg, name
    bad = subprocess.run([sys.executable, str(ROOT / "tools" / "show_diagram.py"), "--out", str(tmp_path / "d.pdf")],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)  # fmt: skip
    assert bad.returncode == 2 and "must be .svg or .png" in bad.stderr
