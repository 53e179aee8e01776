"""Sweeps (app level): the grid, its checks before anything runs, resuming, crashes
recorded, the table and heat maps; and the reproduction report's runs go through the
same runner."""

import json

import pytest

from hcvae_app.sweep import (
    FAILED_COLOR,
    Grid,
    _layout,
    panels,
    read_table,
    run_id,
    run_one,
    run_sweep,
    scenario_of,
    write_table,
)


def test_a_grid_from_flags_or_a_file_and_its_rows(tmp_path):
    grid = Grid.from_mapping(
        {
            "char": ["A", "W"],
            "height_offset_mm": ["-1", "2"],
            "force_control": ["on", "off"],
            "fault": ["none", "tilt:2"],
        }
    )
    assert grid.size() == 16 and len(grid.rows()) == 16
    assert grid.varying() == ["char", "height_offset_mm", "force_control", "fault"]
    ids = [run_id(r) for r in grid.rows()]
    assert len(set(ids)) == 16 and all("/" not in i and ":" not in i for i in ids)
    s = scenario_of(grid.rows()[-1])
    assert s.char == "W" and s.height_offset_mm == 2.0 and not s.force_control
    assert s.faults.tilt_deg == 2.0
    path = tmp_path / "g.yaml"
    path.write_text("char: [A, W]\nforce_control: [on, off]\nseed: [none, 3]\n")
    g = Grid.from_file(path)
    assert g.axis("char") == ("A", "W") and g.axis("force_control") == (True, False)
    assert g.axis("seed") == (None, 3) and g.axis("dob") == (True,)  # the base's
    (tmp_path / "g.json").write_text(json.dumps({"dob": ["off"], "touch": "grinding-long"}))
    g = Grid.from_file(tmp_path / "g.json")
    assert g.axis("dob") == (False,) and g.axis("touch") == ("grinding-long",)


@pytest.mark.parametrize(
    "data, words",
    [
        ({"char": ["A", "a"]}, "no stroke-order model for character 'a'"),
        ({"height_offset_mm": ["0", "50"]}, "height offset 50.0 mm is outside the accepted range"),
        ({"touch": ["pen-huge"]}, "no touch model 'pen-huge'"),
        ({"fault": ["none", "wobble:2"]}, "unknown fault 'wobble:2'"),
        ({"fault": ["tilt:x"]}, "fault tilt: 'x' is not a number"),
        ({"force_control": ["maybe"]}, "expected on or off"),
        ({"colour": ["red"]}, "unknown grid axis 'colour'"),
        ({"tool": ["hammer"]}, "unknown tool 'hammer'"),
    ],
)
def test_a_bad_grid_is_refused_before_anything_runs(data, words, tmp_path, capsys):
    from hcvae_app.commands.sweep import main

    with pytest.raises(ValueError, match=words):
        Grid.from_mapping(data).check()
    flags = {
        "char": "--char",
        "touch": "--touch",
        "force_control": "--force-control",
        "tool": "--tool",
    }
    key = next(iter(data))
    if key in flags:
        code = main([flags[key], ",".join(data[key]), "--out", str(tmp_path / "s")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and words in err[0]
        assert not (tmp_path / "s").exists()


def test_a_crash_is_a_result_and_the_sweep_goes_on(monkeypatch):
    import hcvae_app.run as run_module

    def boom(*args, **kwargs):
        raise RuntimeError("solver exploded\nsecond line")

    monkeypatch.setattr(run_module, "simulate", boom)
    row = Grid().rows()[0]
    out = run_one(row)
    assert out["completed"] is False and out["failure"] == "crashed: RuntimeError: solver exploded"
    assert out["char"] == "A"


@pytest.mark.slow
def test_a_sweep_on_ray_resumes_and_writes_the_table(tmp_path):
    """Four short runs on a local Ray; a second start with one more offset runs only the
    new ones; results.csv has a row per run, the pictures exist."""
    out = tmp_path / "sweep"
    grid = Grid.from_mapping({"char": ["I", "L"], "height_offset_mm": [0, 2]})
    first = run_sweep(grid, out, num_cpus=2, progress=False)
    assert first.ran == 4 and first.skipped == 0
    assert all(r["completed"] for r in first.rows)
    bigger = Grid.from_mapping({"char": ["I", "L"], "height_offset_mm": [0, 2, 1]})
    second = run_sweep(bigger, out, num_cpus=2, progress=False)
    assert second.ran == 2 and second.skipped == 4
    lines = (out / "results.csv").read_text().strip().splitlines()
    assert len(lines) == 7 and lines[0].startswith("char,touch,tool,height_offset_mm")
    assert "force_rmse_n" in lines[0] and "mark_completeness" in lines[0]
    assert (out / "force_rmse_n.png").stat().st_size > 1000
    assert (out / "mark_completeness.png").is_file()
    # the table reads back as it was written
    again = read_table(out / "results.csv", bigger)
    assert [(r["char"], r["height_offset_mm"], r["completed"]) for r in again] == [
        (r["char"], r["height_offset_mm"], r["completed"]) for r in second.rows
    ]
    by = {(r["char"], r["height_offset_mm"]): r for r in second.rows}
    assert by[("I", 0.0)]["force_rmse_n"] < 0.2


def test_the_table_reads_back_each_axis_as_the_grids_own_value(tmp_path):
    """A digit is a letter, not a number, once the grid says so; the metrics are numbers
    and an empty cell is None."""
    grid = Grid.from_mapping({"char": ["1", "A"], "height_offset_mm": [0, 2]})
    rows = [{**r, "completed": True, "force_rmse_n": 0.03, "failure": None} for r in grid.rows()]
    write_table(rows, tmp_path / "results.csv")
    again = read_table(tmp_path / "results.csv", grid)
    assert [r["char"] for r in again] == [r["char"] for r in rows] and again[0]["char"] == "1"
    assert [r["height_offset_mm"] for r in again] == [r["height_offset_mm"] for r in rows]
    assert again[0]["force_rmse_n"] == 0.03 and again[0]["failure"] is None
    assert again[0]["completed"] is True
    assert read_table(tmp_path / "results.csv")[0]["char"] == 1.0  # without the grid


def test_the_pictures_put_the_switch_side_by_side_and_mark_each_failed_run():
    """A fault grid: the fault (most values) along x, the DOB on and off side by side, a
    panel per letter; a failed run is a red cross named by its reason, not a gap."""
    grid = Grid.from_mapping(
        {"char": ["A", "W"], "dob": [True, False], "fault": ["none", "tilt:2", "friction:2"]}
    )
    assert _layout(grid) == ("fault", "dob", ["char"])
    results = []
    for row in grid.rows():
        failed = row["fault"] == "tilt:2" and not row["dob"]
        results.append({
            **row,
            "completed": not failed,
            "failure": "contact force 61.0 N over the safety limit 60 N at t = 1 s" if failed else None,
            "force_rmse_n": None if failed else 0.03 + 0.1 * (not row["dob"]),
        })  # fmt: skip
    fig = panels(results, grid, "force_rmse_n")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["A", "W"]
    for ax in axes:
        assert len(ax.patches) == 5  # 3 faults x 2, less the failed one
        crosses = [line for line in ax.lines if line.get_marker() == "x"]
        assert len(crosses) == 1 and crosses[0].get_color() == FAILED_COLOR
        assert [t.get_text() for t in ax.texts] == ["force limit"]
    assert {t.get_text() for t in axes[0].get_legend().get_texts()} == {"dob on", "dob off"}


def test_every_scenario_field_is_an_axis_with_its_default_from_the_base():
    """The axes are the Scenario's fields (one place): a grid names only what varies, the
    rest comes from the base scenario, and a row's scenario is that base with the row's
    values; run names differ wherever the scenarios do."""
    from dataclasses import replace

    from drake_systems.scenario import Scenario
    from hcvae_app.sweep import AXES
    from hcvae_common.typed import flag_fields

    assert set(AXES) == {f.name for f in flag_fields(Scenario)} | {"fault"}
    grid = Grid.from_mapping({"friction_compensation": ["on", "off"]})
    on, off = grid.rows()
    assert scenario_of(on).friction_compensation and not scenario_of(off).friction_compensation
    assert Grid().axis("friction_compensation") == (Scenario().friction_compensation,)
    assert "friction_compensation=off" in run_id(off) and run_id(on) != run_id(off)
    base = replace(Scenario(), safety_force_n=30.0, surface="tilted:10")
    g = Grid.from_mapping({"seed": ["none", "2"], "base_pose": [[0, 0, 0.1, 0, 0, 0]]}, base)
    rows = g.rows()
    assert [r["seed"] for r in rows] == [None, 2] and rows[0]["surface"] == "tilted:10"
    s = scenario_of(rows[1], base)
    assert s.seed == 2 and s.safety_force_n == 30.0 and s.base_pose == (0, 0, 0.1, 0, 0, 0)
    # the base's gains are not an axis but name the run: another base, another run
    other = replace(base, gains=replace(base.gains, kf=(0, 0, 0.3, 0, 0, 0)), force_gain="table2")
    assert run_id(rows[1], base) != run_id(rows[1], other)
