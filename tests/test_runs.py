"""hcvae_common.runs: the runs and the spacing every path and log reader shares."""

import numpy as np

from hcvae_common.runs import spaced, true_runs, value_runs


def test_runs_of_true_and_of_equal_values():
    assert true_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 3), (4, 5)]
    assert true_runs(np.zeros(3, bool)) == [] and true_runs(np.ones(2, bool)) == [(0, 2)]
    assert value_runs(np.array([-1, 0, 0, 1, -1, -1])) == [(0, 1), (1, 3), (3, 4), (4, 6)]
    assert value_runs(np.array([])) == []


def test_spaced_keeps_the_ends_and_drops_what_is_too_close():
    x = np.c_[np.linspace(0.0, 1.0, 101), np.zeros(101)]  # 0.01 apart
    keep = spaced(x, 0.1)
    assert keep[0] == 0 and keep[-1] == 100
    steps = np.diff(x[keep, 0])
    assert np.all(steps[:-1] >= 0.1 - 1e-12) and len(keep) == 11
    assert spaced(x[:1], 0.1).tolist() == [0]
