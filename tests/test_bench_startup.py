"""bench/bench_startup.py's bookkeeping: one repeat of the whole run and of --help, as
fresh processes; the parts it reports fit inside the whole."""

import json

import pytest


@pytest.mark.slow
def test_the_whole_run_is_split_into_parts_that_add_up(load_bench, tmp_path):
    bench = load_bench("bench_startup")
    out = tmp_path / "startup.json"
    assert bench.main(["--repeats", "1", "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    run = result["run"]["runs"][0]
    # the simulation, the imports and the plan are each a part of the whole process,
    # and together they leave time over for the rest (the diagram, the marks, the files):
    # a part measured wrongly (the imports counting the run, the plan its imports) would
    # leave none
    assert 0 < run["simulation_s"] < run["whole_s"]
    assert 0 < run["imports_s"] < run["whole_s"] and 0 < run["plan_and_check_s"] < run["whole_s"]
    assert run["rest_s"] > 0
    assert result["run"]["whole_over_simulation"] > 1
    # the libraries alone are imported by a process of their own, and the run's imports
    # are split over their packages, the largest first
    assert 0 < run["libraries_s"] < run["whole_s"] and 0 < run["other_libraries_s"] < run["whole_s"]
    assert result["run"]["floor_over_simulation"] > 1
    assert result["run"]["other_floor_over_simulation"] > 1
    # without torch's modules, nothing imports torch (numba imports scipy's base itself)
    assert not any(m.startswith("torch") for m in result["run"]["other_libraries_still_load"])
    shares = result["run"]["import_shares"]
    assert sum(shares.values()) == pytest.approx(1.0)
    assert {"torch", "pydrake", "this project"} <= set(shares) and "drake_systems" not in shares
    assert list(shares.values()) == sorted(shares.values(), reverse=True)
    assert result["help"]["help_s"] > 0 and set(result["met"]) == set(result["targets"])
    legibility = result["legibility"]  # read --repeats times, after the run
    assert len(legibility["reads_s"]) == 1 and legibility["read_s"] > 0
