"""bench/bench_train_step.py's bookkeeping: which networks it times, how, and its errors.
(Its figures are timings; tests never time things.)"""

import numpy as np
import pytest

from hcvae.models import TouchCVAEConfig
from hcvae.preprocess import touch_demos
from hcvae.recording import load_folder


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_train_step")


def test_each_network_is_timed_in_every_round(bench, dataset):
    demos = touch_demos(load_folder(dataset / "touch" / "pen-short"))
    small = {"hidden": 16, "layers": 1}
    times, configs = bench.step_times(
        demos, [{"encoder_frames_per_step": 10}], steps=3, rounds=2, base=small
    )
    assert [c.encoder_frames_per_step for c in configs] == [1, 10]
    assert {(c.hidden, c.layers) for c in configs} == {(16, 1)}
    assert [len(t["step_s"]) for t in times] == [2, 2]
    assert [len(t["fixed_s"]) for t in times] == [2, 2]
    assert all(np.isfinite(per["step_s"]).all() for per in times)  # no timing checked
    # Table I's network unless a base is given (no rounds: nothing trained)
    times, (table_one,) = bench.step_times(demos, [], steps=2, rounds=0)
    assert table_one == TouchCVAEConfig(seq_len=demos.trajectories.shape[1])
    assert times == [{"step_s": [], "fixed_s": []}]


def test_the_summary_gives_medians_and_ratios_to_table_one(bench):
    times = [
        {"step_s": [0.5, 0.7, 0.6], "fixed_s": [20.0, 22.0, 21.0]},
        {"step_s": [0.3, 0.2, 0.4], "fixed_s": [14.0, 14.0, 15.0]},
    ]
    table, change = bench.summarize(times, [{"encoder_frames_per_step": 10}])
    assert table["change"] == {} and change["change"] == {"encoder_frames_per_step": 10}
    assert (table["step_s_median"], change["step_s_median"]) == (0.6, 0.3)
    assert change["step_speedup_vs_table_one"] == pytest.approx(2.0)
    assert change["fixed_speedup_vs_table_one"] == pytest.approx(21.0 / 14.0)
    assert table["step_speedup_vs_table_one"] == 1.0


@pytest.mark.parametrize(
    "args, words",
    [
        (["--touch-config", "{nope"], "bench_train_step: --touch-config is not JSON"),
        (["--touch-config", "[1]"], "must be a JSON object"),
        (["--touch-config", '{"encoder_frames_per_step": 3}'], "not a multiple"),
        (["--rounds", "0"], "--rounds must be at least 1"),
        (["--steps", "1"], "--steps must be at least 2"),
        (["--touch", "brush"], "unknown touch 'brush'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, words, tmp_path, bench_refuses, capsys):
    bench_refuses("bench_train_step", args, words, tmp_path / "t.json", capsys)
