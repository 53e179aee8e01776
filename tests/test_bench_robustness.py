"""The seeds-and-threads bench's bookkeeping (bench/bench_robustness.py): a worst case is
met only over the whole matrix, and a resumed matrix holds one recipe. (The training it
drives is tested in test_training.py; the bench itself takes hours.)"""

from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_robustness")


def _run(bench, seed, threads, force, cpu="cpu-a", name="grinding-short"):
    return {
        "seed": seed,
        "threads": threads,
        "cpu": cpu,
        "models": {name: {"position_m": 3e-4, "force_n": force}},
        "schedules": {name: bench.recipe("touch", name, None)},
    }


def test_a_worst_case_is_met_only_when_the_matrix_is_complete(bench):
    runs = [_run(bench, s, t, 0.04) for s in (0, 1) for t in (1, 2)]
    partial = bench.summarize(runs, [0, 1, 2], [1, 2])["grinding-short"]
    assert partial["cells"] == 4 and not partial["complete"]
    assert partial["missing"] == [[2, 1], [2, 2]] and partial["cpus"] == ["cpu-a"]
    assert partial["force_n"]["met_so_far"] and not partial["force_n"]["met_in_worst_case"]
    # another CPU's cells fill the matrix's gaps and count in the worst case
    runs += [_run(bench, 2, 1, 0.03, cpu="cpu-b")]
    partial = bench.summarize(runs, [0, 1, 2], [1, 2])["grinding-short"]
    assert partial["missing"] == [[2, 2]] and partial["cpus"] == ["cpu-a", "cpu-b"]
    runs += [_run(bench, 0, 1, 0.0501, cpu="cpu-b"), _run(bench, 2, 2, 0.045)]
    full = bench.summarize(runs, [0, 1, 2], [1, 2])["grinding-short"]
    assert full["complete"] and full["cells"] == 7 and not full["missing"]
    # the worst case is over every machine's cells, including a second cell of one case
    assert full["force_n"]["worst"] == pytest.approx(0.0501)
    assert not full["force_n"]["met_so_far"] and not full["force_n"]["met_in_worst_case"]
    assert full["position_m"]["met_in_worst_case"]
    # a matrix asked for with more seeds is not complete without them
    assert not bench.summarize(runs, [0, 1, 2, 3], [1, 2])["grinding-short"]["complete"]


def test_the_cpu_model_tells_cpu_generations_apart():
    import re

    from hcvae.pipeline import cpu_model

    name = cpu_model()
    assert name
    cpuinfo = Path("/proc/cpuinfo")
    text = cpuinfo.read_text() if cpuinfo.exists() else ""
    family = re.search(r"^cpu family\s*:\s*(\d+)", text, re.M)
    model = re.search(r"^model\s*:\s*(\d+)", text, re.M)
    if family and model:  # a bare "AMD EPYC" is several CPUs
        assert name.endswith(f"(family {family[1]}, model {model[1]})"), name


def test_benches_describe_the_machine_with_its_cpu_model():
    """The benches' results name the machine by its architecture, its cores and its CPU
    with the generation (a bare "x86_64, 2 cores" said nothing of which CPU it was)."""
    import os

    from hcvae.pipeline import cpu_model, machine_description

    text = machine_description()
    assert f"{os.cpu_count()} cores" in text and text.endswith(cpu_model())


def test_a_resumed_matrix_refuses_cells_of_another_recipe(bench):
    wanted = {"grinding-short": bench.recipe("touch", "grinding-short", None)}
    bench.check_recipes([_run(bench, 0, 1, 0.04)], wanted, Path("r.json"))  # same recipe
    other = _run(bench, 0, 1, 0.04)
    other["schedules"]["grinding-short"] = bench.recipe("touch", "grinding-short", {"lr": 3e-3})
    with pytest.raises(ValueError, match="lr"):
        bench.check_recipes([other], wanted, Path("r.json"))
    old = _run(bench, 0, 1, 0.04)
    del old["schedules"]
    with pytest.raises(ValueError, match="do not record their schedules"):
        bench.check_recipes([old], wanted, Path("r.json"))
    # a cell of a model this run does not train is no conflict
    bench.check_recipes([other], {"pen-short": bench.recipe("touch", "pen-short", None)}, None)


def test_the_bench_recipe_is_the_shipped_one(bench):
    pen = bench.recipe("touch", "pen-short", None)
    assert (pen["steps"], pen["lr"]) == (2000, 2e-3)  # SHIPPED_RECIPE's
    grinder = bench.recipe("touch", "grinding-long", {"steps": 10})
    assert grinder["steps"] == 10 and grinder["latent_norm_freeze"] > 0
    assert bench.recipe("letters", "A", {"steps": 10})["steps"] != 10  # touches only


def test_each_cell_keeps_its_models_in_a_folder_of_its_own(bench):
    a = bench.cell_dir(Path("kept"), 1, 2, "AMD EPYC (family 25, model 1)")
    assert a == Path("kept/seed1_threads2_amd-epyc-family-25-model-1")
    assert a != bench.cell_dir(Path("kept"), 1, 2, "AMD EPYC (family 23, model 1)")
    assert a != bench.cell_dir(Path("kept"), 1, 1, "AMD EPYC (family 25, model 1)")
    assert bench.cell_dir(Path("kept"), 0, 1, "???").name == "seed0_threads1_cpu"


def test_a_network_change_is_part_of_a_cells_recipe(bench):
    from hcvae.pipeline import SHIPPED_TOUCH_CONFIG

    shipped = bench.recipe("touch", "pen-long", None)
    assert shipped["model"] == SHIPPED_TOUCH_CONFIG  # the shipped recipe's own network
    # the shipped network asked for again is the same recipe
    assert bench.recipe("touch", "pen-long", None, dict(SHIPPED_TOUCH_CONFIG)) == shipped
    # a change goes on top of the shipped network, field by field
    one_step = bench.recipe("touch", "pen-long", None, {"encoder_frames_per_step": 1})
    assert one_step == {**shipped, "model": {**SHIPPED_TOUCH_CONFIG, "encoder_frames_per_step": 1}}
    assert one_step != shipped
    assert bench.recipe("letters", "A", None, {"encoder_frames_per_step": 1}) == bench.recipe(
        "letters", "A", None
    )
    assert "model" not in bench.recipe("letters", "A", None)
    cell = _run(bench, 0, 1, 0.01, name="pen-long")
    cell["schedules"] = {"pen-long": one_step}
    with pytest.raises(ValueError, match="model"):  # either way round
        bench.check_recipes([cell], {"pen-long": shipped}, Path("r.json"))
    cell["schedules"] = {"pen-long": shipped}
    with pytest.raises(ValueError, match="model"):
        bench.check_recipes([cell], {"pen-long": one_step}, Path("r.json"))
    # a cell of the recipe before the network change (no "model") is another recipe too
    before = {k: v for k, v in shipped.items() if k != "model"}
    cell["schedules"] = {"pen-long": before}
    with pytest.raises(ValueError, match="model"):
        bench.check_recipes([cell], {"pen-long": shipped}, Path("r.json"))


@pytest.mark.parametrize(
    "args, words",
    [
        (
            ["--touch-config", '{"encoder_frames": 10}'],
            "unknown touch model field(s): encoder_frames",
        ),
        (["--touch-config", "[10]"], "--touch-config must be a JSON object"),
        (["--touch-config", "{nope"], "--touch-config is not JSON"),
        (["--seeds", "0,x"], "invalid literal for int()"),
        (["--models", "brush"], "unknown model 'brush'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, words, tmp_path, bench_refuses, capsys):
    bench_refuses("bench_robustness", args, words, tmp_path / "r.json", capsys)
