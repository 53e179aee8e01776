"""Every refusal names the flag or the file and the cause in one line, exit 2 (app level):
the cases users hit, and generated bad values for every numeric flag."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hcvae_app.commands import inspect_data, run_diagram, show_diagram, sweep, train


def _one_line(capsys, code: int) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--char", ""], "--char: '' is not one character"),
        (["--char", "AB"], "--char: 'AB' is not one character"),
        (["--seed=-1"], "--seed: -1 is not a seed"),
        (["--seed", "1.5"], "--seed: expected a whole number"),
        (["--time-step-s", "0"], "--time-step-s: must be from 1e-5 to 0.01 s"),
        (["--safety-force-n", "-3"], "--safety-force-n: must be a positive force"),
        (["--size-mm", "nan"], "--size-mm: expected a number"),
        (["--surface", "cone:1"], "--surface: 'cone:1': unknown surface kind"),
        (["--base-pose", "1,x,0,0,0,0"], "--base-pose[1]: expected a number"),
    ],
)
def test_a_bad_flag_is_named_with_its_cause(tmp_path, capsys, args, words):
    out = tmp_path / "run"
    line = _one_line(capsys, run_diagram.main([*args, "--out", str(out)]))
    assert words in line, line
    assert not out.exists()


def test_a_long_text_is_refused_at_once_and_cut_in_the_message(tmp_path, capsys):
    line = _one_line(capsys, run_diagram.main(["--text", "HELLO " * 900, "--out", str(tmp_path)]))
    assert "--text: 5400 characters, more than any work piece holds" in line
    assert len(line) < 200


def test_a_newline_in_a_text_starts_a_new_line():
    from hcvae.registry import text_models
    from hcvae.text import place_text

    half = np.array([0.13, 0.13])
    one = place_text("AB C", text_models("ABC"), size_m=0.02, half_extent_m=half)
    two = place_text("AB\nC", text_models("ABC"), size_m=0.02, half_extent_m=half)
    assert len({p.offset[1] for p in one}) == 1  # one line
    (a, b, c) = two
    assert a.offset[1] == b.offset[1] > c.offset[1] and c.index == 3


@pytest.mark.parametrize("depth", ["99999999999", "-1"])
def test_a_diagram_depth_out_of_range_is_one_line(tmp_path, capsys, depth):
    line = _one_line(
        capsys, show_diagram.main([f"--depth={depth}", "--out", str(tmp_path / "d.svg")])
    )
    assert f"--depth: expected 0 to 20, got {depth}" in line


@pytest.mark.parametrize(
    "obj",
    [
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n",  # one triangle
        "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n",  # a flat square
    ],
)
def test_a_mesh_without_volume_is_refused(tmp_path, capsys, obj):
    path = tmp_path / "piece.obj"
    path.write_text(obj)
    line = _one_line(
        capsys, run_diagram.main(["--surface", f"mesh:{path}", "--out", str(tmp_path / "r")])
    )
    assert f"--surface mesh:{path}: the mesh is flat" in line


def test_a_binary_recording_names_its_file(tmp_path, capsys):
    bad = tmp_path / "data" / "letters" / "A" / "a.csv"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(bytes(range(130, 256)))
    line = _one_line(capsys, inspect_data.main([str(tmp_path / "data")]))
    assert f"{bad}: not a text CSV file" in line
    out = tmp_path / "models"
    line = _one_line(
        capsys, train.main(["--data", str(tmp_path / "data"), "--model", "A", "--out", str(out)])
    )
    assert f"{bad}: not a text CSV file" in line
    assert not out.exists()  # a refused training makes no folder


def test_a_sweep_says_its_size_first_and_refuses_one_too_large(tmp_path, capsys):
    seeds = ",".join(map(str, range(2001)))
    code = sweep.main(["--char", "A,W,I,L,T", "--seed", seeds, "--out", str(tmp_path / "s")])
    captured = capsys.readouterr()
    assert captured.out.startswith("the grid: 10,005 runs over char (5), seed (2001)")
    err = captured.err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "10,005 runs, over --max-runs 10,000" in err[0]
    assert not (tmp_path / "s").exists()


def test_a_sweep_to_no_cluster_fails_at_once(tmp_path, capsys):
    # loopback only: port 1 has nothing listening
    line = _one_line(capsys, sweep.main(["--address", "127.0.0.1:1", "--out", str(tmp_path)]))
    assert "--address 127.0.0.1:1: no Ray cluster answers there" in line


def test_a_large_grid_is_checked_per_value_not_per_row():
    """10^5 rows: each axis value is checked once, the models and cells planned once a
    combination; no row's scenario is built."""
    import drake_systems.plan as plan_module
    from hcvae_app.sweep import Grid

    grid = Grid.from_mapping(
        {"char": ["A", "W"], "seed": list(range(5000)), "height_offset_mm": list(range(10))}
    )
    assert grid.size() == 100_000
    planned = []
    real = plan_module.make_plan
    plan_module.make_plan = lambda s: planned.append(s.char) or real(s)
    try:
        grid.check(max_runs=10**6)
    finally:
        plan_module.make_plan = real
    assert planned == ["A", "W"]


def test_results_csv_grows_as_runs_finish(tmp_path, monkeypatch):
    """The table is a whole, valid CSV after each finished run, before the sweep ends."""
    import csv

    from hcvae_app import sweep as sweep_module

    seen = []

    def fake_map(fn, items, *, on_result, **kwargs):
        for i, (row, _) in enumerate(items):
            on_result(i, {**row, "completed": True, "force_rmse_n": 0.1 * i})
            table = tmp_path / "s" / "results.csv"
            seen.append(len(list(csv.DictReader(table.open()))))
        return []

    monkeypatch.setattr(sweep_module, "map_on_ray", fake_map)
    monkeypatch.setattr(sweep_module, "TABLE_PERIOD_S", 0.0)
    grid = sweep_module.Grid.from_mapping({"char": ["I", "L", "T"]})
    sweep_module.run_sweep(grid, tmp_path / "s", progress=False)
    assert seen == [1, 2, 3]


# --- generated bad values for every numeric flag -------------------------------------

_NUMERIC_RUN_FLAGS = [
    "--height-offset-mm",
    "--seed",
    "--safety-force-n",
    "--time-step-s",
    "--size-mm",
    "--base-pose",
    "--work-piece",
]
_BAD_NUMBERS = st.one_of(
    st.sampled_from(
        ["nan", "inf", "-inf", "", "x", "1e999", "-1e999", "0x10", "1,2", "--", "0,0,nan"]
    ),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=7).map(
        lambda v: ",".join(map(repr, v))
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
)


def _exit_code(main, argv) -> int:
    """`main(argv)`'s exit status, argparse's own exits included."""
    try:
        return main(argv)
    except SystemExit as e:
        return e.code


class _Reached(Exception):
    """The CLI passed its checks and got to building the station."""


@pytest.fixture
def stop_at_simulate(monkeypatch):
    import hcvae_app.run as run_module

    def reached(*args, **kwargs):
        raise _Reached

    monkeypatch.setattr(run_module, "simulate", reached)


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(flag=st.sampled_from(_NUMERIC_RUN_FLAGS), value=_BAD_NUMBERS)
def test_any_value_of_a_numeric_run_flag_is_refused_in_one_line_or_runs(
    stop_at_simulate, capsys, tmp_path, flag, value
):
    """hcvae-run with a generated value for a numeric flag either refuses it (exit 2, one
    line naming the flag, nothing written) or accepts a value its field allows and gets
    to simulating: never a traceback, never a crash inside Drake."""
    capsys.readouterr()  # each example's own output
    out = tmp_path / f"run{abs(hash((flag, value)))}"
    try:
        code = _exit_code(
            run_diagram.main, ["--char", "I", f"{flag}={value}", "--out", str(out), "--no-html"]
        )
    except _Reached:
        capsys.readouterr()
        # an accepted value is numbers the field allows (a pose: several)
        assert all(math.isfinite(float(v)) for v in value.split(",")), (flag, value)
        return
    line = _one_line(capsys, code)
    # the flag named, or what the value leads to (an arm that cannot reach, a text that
    # does not fit): both one clear line
    assert flag in line or "reach" in line or "fit" in line, line
    assert not out.exists()


_NUMERIC_SWEEP_FLAGS = [
    "--height-offset-mm",
    "--seed",
    "--safety-force-n",
    "--time-step-s",
    "--size-mm",
    "--cpus",
    "--max-runs",
]


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(flag=st.sampled_from(_NUMERIC_SWEEP_FLAGS), value=_BAD_NUMBERS)
def test_any_value_of_a_numeric_sweep_flag_is_refused_in_one_line_or_runs(
    monkeypatch, capsys, tmp_path, flag, value
):
    from hcvae_app import sweep as sweep_module

    def reached(*args, **kwargs):
        raise _Reached

    monkeypatch.setattr(sweep_module, "map_on_ray", reached)
    capsys.readouterr()  # each example's own output
    out = tmp_path / f"s{abs(hash((flag, value)))}"
    try:
        code = _exit_code(sweep.main, ["--char", "I", f"{flag}={value}", "--out", str(out)])
    except _Reached:
        capsys.readouterr()
        # an axis takes a comma-separated list: each value a number its field allows
        assert all(math.isfinite(float(v)) for v in value.split(",") if v.strip()), value
        return
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("error: "), err
    assert flag in err[0], err
    assert not Path(out, "runs").exists()
