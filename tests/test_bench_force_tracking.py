"""System level: bench/bench_force_tracking.py's test signal and its reading (the runs
themselves are the bench's)."""

import numpy as np
import pytest

from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from drake_systems.signals import Command, index


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_force_tracking")


def test_the_sinusoid_fit_reads_a_known_gain_and_phase(bench):
    t = np.arange(0.0, 2.0, 1e-3)
    rng = np.random.default_rng(0)
    f = 6.0
    cmd = 1.0 + 0.1 * np.sin(2 * np.pi * f * t)
    meas = 1.05 + 0.05 * np.sin(2 * np.pi * f * t - np.pi / 4) + 0.002 * rng.standard_normal(len(t))
    c, fit_c = bench.sinusoid_fit(t, cmd, f)
    m, fit_m = bench.sinusoid_fit(t, meas, f)
    h = m / c
    assert abs(h) == pytest.approx(0.5, rel=0.01)
    assert np.degrees(np.angle(h)) == pytest.approx(-45.0, abs=1.0)
    assert fit_c == pytest.approx(1.0) and 0.9 < fit_m < 1.0
    # a signal without that frequency is not read as it
    _, fit_other = bench.sinusoid_fit(t, 0.1 * np.sin(2 * np.pi * 11.0 * t), f)
    assert fit_other < 0.05


def test_the_test_command_holds_the_first_stroke_and_modulates_its_force(bench):
    plan = make_plan(Scenario(char="I", touch="pen-short"))
    command, t_sine = bench.sine_command(plan.command, 10.0)
    fz, stroke = index(Command, "fz"), index(Command, "stroke")
    t = np.arange(t_sine + 0.05, command.end_time, 1e-3)
    held = command.at_times(t)
    # the position held, no velocity, the stroke's index kept
    np.testing.assert_allclose(held[:, index(Command, "x")], held[0, index(Command, "x")])
    assert np.all(held[:, index(Command, "vx") : index(Command, "az") + 1] == 0.0)
    assert np.all(held[:, stroke] == plan.command.at(t_sine)[stroke]) and held[0, stroke] >= 0
    # the force: its value there with a 10 % sine of 10 Hz
    f0 = plan.command.at(t_sine)[fz]
    expected = f0 * (1 + 0.1 * np.sin(2 * np.pi * 10.0 * (t - t_sine)))
    np.testing.assert_allclose(held[:, fz], expected, atol=1e-3 * f0)
    # before it: the letter's own command
    before = np.arange(0.0, t_sine - 1e-3, 1e-2)
    np.testing.assert_allclose(command.at_times(before), plan.command.at_times(before))
    assert command.end_time - t_sine >= 0.5 + 2.0


def test_the_bench_refuses_a_bad_frequency(bench_refuses, tmp_path, capsys):
    bench_refuses(
        "bench_force_tracking", ["--frequencies", "6,-1"], "positive", tmp_path / "r.json", capsys
    )
