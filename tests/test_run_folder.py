"""App level: a run's default folder, named by what its scenario asks for, and never
over another scenario's run."""

import pytest

from drake_systems.scenario import Faults, Scenario
from hcvae_app.run_folder import run_folder, run_name
from hcvae_common.typed import dump_yaml


def test_the_name_carries_what_differs_from_the_defaults(tmp_path):
    assert run_name(Scenario(), "pen-short") == "A-pen-short"
    assert run_name(Scenario(text="HELLO WORLD"), "pen-short") == "HELLO_WORLD-pen-short"
    s = Scenario(arm="iiwa", surface="cylinder:0.1", seed=3, touch_method="promp")
    assert run_name(s, "pen-short") == "A-pen-short-promp-iiwa-cylinder0.1-seed3"
    arm, mesh = tmp_path / "my robot.urdf", tmp_path / "fender.obj"
    arm.write_text("<robot/>")
    mesh.write_text("v 0 0 0\n")
    s = Scenario(arm=str(arm), surface=f"mesh:{mesh}", tool="pen")
    assert (
        run_name(s, "pen-short", hardware=True) == "A-pen-short-my_robot-mesh_fender-pen-hardware"
    )
    s = Scenario(faults=Faults(tilt_deg=2.0, sensor_noise_n=0.05), surface="tilted:20")
    name = run_name(s, "pen-short")
    assert name.startswith("A-pen-short-tilted20-") and ":" not in name and "tilt2" in name


def test_a_folder_of_another_scenario_is_left_alone(tmp_path):
    a, b = dump_yaml(Scenario()), dump_yaml(Scenario(height_offset_mm=1.0))
    assert run_folder("A-pen-short", a, tmp_path) == tmp_path / "A-pen-short"  # free
    (tmp_path / "A-pen-short").mkdir()
    (tmp_path / "A-pen-short" / "scenario.yaml").write_text(a)
    assert run_folder("A-pen-short", a, tmp_path) == tmp_path / "A-pen-short"  # a rerun
    assert run_folder("A-pen-short", b, tmp_path) == tmp_path / "A-pen-short-2"
    (tmp_path / "A-pen-short-2").mkdir()  # a folder of unknown content: left alone too
    assert run_folder("A-pen-short", b, tmp_path) == tmp_path / "A-pen-short-3"
    (tmp_path / "A-pen-short-3").mkdir()
    (tmp_path / "A-pen-short-3" / "scenario.yaml").write_text(b)
    assert run_folder("A-pen-short", b, tmp_path) == tmp_path / "A-pen-short-3"


@pytest.mark.slow  # three short runs through the CLI
def test_runs_without_out_keep_each_scenario_s_folder(tmp_path, monkeypatch):
    """`hcvae-run` without --out: a rerun replaces its own folder, a scenario that
    differs only where the name does not show it gets the next free one, and one on
    another arm a name of its own."""
    from hcvae_app.commands.run_diagram import main

    monkeypatch.chdir(tmp_path)
    runs = tmp_path / "runs"
    assert main(["--char", "I", "--touch", "short", "--no-html"]) == 0
    first = (runs / "I-pen-short" / "summary.json").read_text()
    assert main(["--char", "I", "--touch", "short", "--no-html", "--height-offset-mm", "0.5"]) == 0
    assert (runs / "I-pen-short" / "summary.json").read_text() == first  # left alone
    offset = yaml_of(runs / "I-pen-short-2")
    assert offset["height_offset_mm"] == 0.5
    assert main(["--char", "I", "--touch", "short", "--no-html"]) == 0  # the rerun
    assert sorted(p.name for p in runs.iterdir()) == ["I-pen-short", "I-pen-short-2"]
    assert main(["--char", "I", "--touch", "short", "--no-html", "--arm", "panda"]) == 0
    assert (runs / "I-pen-short-panda" / "summary.json").is_file()


def yaml_of(folder):
    import yaml

    return yaml.safe_load((folder / "scenario.yaml").read_text())
