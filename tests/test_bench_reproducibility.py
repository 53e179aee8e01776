"""bench/bench_reproducibility.py's bookkeeping: what it calls equal, and what it reads."""

import pytest
import torch

from hcvae.pipeline import train_models


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_reproducibility")


def test_weight_difference_is_exact(bench):
    a = {"w": torch.tensor([1.0, 2.0]), "b": torch.tensor([0.5])}
    assert bench.weight_difference(a, {k: v.clone() for k, v in a.items()}) == {
        "equal": True,
        "max_abs_difference": 0.0,
    }
    b = {"w": torch.tensor([1.0, 2.0 + 2**-20]), "b": torch.tensor([0.25])}
    assert bench.weight_difference(a, b) == {"equal": False, "max_abs_difference": 0.25}
    c = {"w": torch.tensor([1.0, 2.0 + 2**-20]), "b": torch.tensor([0.5])}
    assert bench.weight_difference(a, c) == {"equal": False, "max_abs_difference": 2**-20}


def test_two_folders_are_compared_checkpoint_by_checkpoint(bench, dataset, tmp_path):
    """The same training twice (one process, the same threads) is equal bit for bit;
    another seed is not; each side's provenance and figures are read from its folder."""
    folders = {}
    for label, seed in (("a", 0), ("again", 0), ("other", 1)):
        folders[label] = tmp_path / label
        train_models(
            out_dir=folders[label],
            data_dir=dataset,
            models=["A"],
            seed=seed,
            steps=3,
            workers=1,
            progress=False,
        )
    same = bench.compare_folders(folders["a"], folders["again"])
    assert list(same) == ["point_A"]
    assert same["point_A"]["equal"] and same["point_A"]["max_abs_difference"] == 0.0
    assert same["point_A"]["a_figures"] == same["point_A"]["b_figures"]
    assert set(same["point_A"]["a_figures"]) == {"endpoint_m"}
    assert same["point_A"]["a_trained_on"]["threads"] == torch.get_num_threads()
    other = bench.compare_folders(folders["a"], folders["other"])["point_A"]
    assert not other["equal"] and other["max_abs_difference"] > 0
    assert bench.compare_folders(folders["a"], tmp_path / "none") == {}  # nothing in both


def test_bad_arguments_are_refused(bench_refuses, tmp_path, capsys):
    out = tmp_path / "r.json"
    bench_refuses("bench_reproducibility", ["--threads", "1"], "two or more counts", out, capsys)
    bench_refuses(
        "bench_reproducibility",
        ["--compare", str(tmp_path / "x"), str(tmp_path)],
        "no such folder",
        out,
        capsys,
    )
