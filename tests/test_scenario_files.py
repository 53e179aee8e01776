"""Scenario files and the flags made from the scenario's fields (app level), and the plan
they resolve to (diagram level)."""

import json
from dataclasses import fields, replace
from pathlib import Path

import pytest

from drake_systems.plan import make_plan
from drake_systems.scenario import ControllerGains, Faults, Scenario
from hcvae_app.commands.run_diagram import main as run_main
from hcvae_app.scenario_cli import scenario_fields_reference
from hcvae_common.typed import ConfigError, dump_yaml, flag_fields, load_yaml_file, load_yaml_text

ROOT = Path(__file__).resolve().parents[1]


def _parse(*argv):
    import argparse

    from hcvae_app.scenario_cli import add_scenario_arguments, scenario_from_args

    parser = argparse.ArgumentParser()
    add_scenario_arguments(parser)
    return scenario_from_args(parser.parse_args(list(argv)))


def test_a_scenario_round_trips_through_yaml_with_its_nested_configs():
    s = Scenario(
        char="W",
        touch="grinding-short",
        height_offset_mm=1.0,
        seed=3,
        base_pose=(0.0, 0.0, 0.1, 0.0, 0.0, 0.2),
        force_gain="table2",
        gains=ControllerGains(kf=(0, 0, 0.3, 0, 0, 0), nominal_inertia=(1.0,) * 6),
        faults=Faults(sensor_noise_n=0.05, torque_limit_nm=float("inf")),
        work_piece=(0.4, 0.0, 0.1),
    )
    assert load_yaml_text(Scenario, dump_yaml(s)) == s
    # a file names only what differs; the rest keeps the defaults
    partial = load_yaml_text(
        Scenario, "char: B\nforce_gain: table2\ngains: {kf: [0, 0, 0.3, 0, 0, 0]}\n"
    )
    assert partial.char == "B" and partial.gains.kf[2] == 0.3
    assert partial.gains.kp == ControllerGains().kp and partial.touch == Scenario().touch


@pytest.mark.parametrize(
    "text, words",
    [
        ("colour: red", "colour: no such field of Scenario"),
        ("gains: {kq: 1}", "gains.kq: no such field of ControllerGains"),
        ("seed: 1.5", "seed: expected a whole number"),
        ("height_offset_mm: high", "height_offset_mm: expected a number"),
        ("height_offset_mm: 50", "outside the accepted range"),
        ("force_control: maybe", "force_control: expected on or off"),
        ("base_pose: [1, 2]", "base pose needs 6 finite numbers"),
        ("[1, 2]", "expected a mapping of fields"),
        ("char: [", "not YAML"),
    ],
)
def test_a_bad_scenario_file_names_the_file_and_the_field(tmp_path, text, words):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=f"^{path}: .*") as e:
        load_yaml_file(Scenario, path)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_flags_come_from_the_fields_and_override_the_file_and_the_text(tmp_path):
    path = tmp_path / "base.yaml"
    path.write_text(dump_yaml(Scenario(char="W", touch="pen-long", seed=2)))
    s = _parse("--scenario", str(path), "--scenario-text", "{seed: 5, dob: off}", "--char", "K")
    assert (s.char, s.touch, s.seed, s.dob) == ("K", "pen-long", 5, False)
    s = _parse("--no-force-control", "--base-pose", "0,0,0.1,0,0,0", "--fault", "tilt:2")
    assert not s.force_control and s.base_pose[2] == 0.1 and s.faults.tilt_deg == 2.0
    assert _parse("--seed", "none").seed is None and _parse().seed is None
    with pytest.raises(ConfigError, match="--seed: expected a whole number"):
        _parse("--seed", "x")
    # every field but the nested configs is a flag, with its help
    names = {f.name for f in flag_fields(Scenario)}
    assert names == {f.name for f in fields(Scenario)} - {"gains", "faults"}
    assert all(f.metadata["help"] for f in fields(Scenario))


def test_the_scenario_reference_in_docs_is_current():
    """docs/SCENARIO.md is made from the fields (`python -m hcvae_app.scenario_cli`): a
    field added to Scenario shows there, and the example in it is a valid scenario."""
    text = (ROOT / "docs" / "SCENARIO.md").read_text()
    assert text == scenario_fields_reference()
    example = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    s = load_yaml_text(Scenario, example)
    assert s.arm == "iiwa" and s.faults.sensor_noise_n == 0.05


def test_the_plan_resolves_once_and_reads_no_file_later(monkeypatch):
    """Everything a scenario names is resolved by make_plan; building its diagram reads
    no checkpoint and no model file."""
    from drake_systems import diagram
    from hcvae import checkpoint

    plan = make_plan(Scenario(char="I", touch="short"))
    assert plan.tool.name == "pen" and plan.touch.name == "pen-short"
    assert plan.gains.nominal_inertia is not None and plan.contact_solver == "tamsi"
    assert plan.q_start.shape == (6,) and plan.command.end_time > 1.0

    def refuse(*args, **kwargs):
        raise AssertionError("a file was read after planning")

    monkeypatch.setattr(checkpoint, "load_checkpoint", refuse)
    monkeypatch.setattr(Path, "read_text", refuse)
    _, h = diagram.build_diagram(plan)
    assert h.plan is plan
    # a bad scenario fails in make_plan, before anything is built
    with pytest.raises(ValueError, match="no stroke-order model"):
        make_plan(replace(plan.scenario, char="a"))


def test_a_runs_scenario_file_runs_it_again(tmp_path, capsys):
    first, again = tmp_path / "first", tmp_path / "again"
    argv = ["--char", "I", "--touch", "short", "--seed", "2", "--no-html"]
    assert run_main([*argv, "--height-offset-mm", "0.5", "--out", str(first)]) == 0
    scenario = first / "scenario.yaml"
    assert run_main(["--scenario", str(scenario), "--no-html", "--out", str(again)]) == 0
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, again))
    for key in ("force_rmse_n", "position_rmse_xy_m", "mark_completeness", "stroke_points"):
        assert a[key] == b[key], key
    assert a["scenario"] == b["scenario"] and a["scenario"]["height_offset_mm"] == 0.5
