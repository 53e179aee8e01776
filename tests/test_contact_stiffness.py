"""Model level: the contact stiffness probed in Drake's hydroelastic contact, and the
normal force gain derived from it."""

import math

import numpy as np
import pytest

from drake_systems.contact_stiffness import (
    FORCE_LOOP_DAMPING,
    ContactProbeError,
    _Probe,
    contact_stiffness,
    derived_force_gain,
)
from drake_systems.scenario import ControllerGains, Scenario
from drake_systems.surfaces import PRESSURE_GRADIENT_PA_PER_M

PEN_TIP_RADIUS_M = 0.005  # models_urdf/tools/pen.urdf's tip sphere


def test_the_probed_force_follows_a_sphere_in_a_linear_pressure_field():
    """A rigid sphere of radius r pressed d into a pressure field rising at g per metre
    takes F = pi g r d^2 (d << r). Drake's tip is the sphere's inscribed mesh (a 2 mm
    resolution on a 5 mm tip), which presses less: the probe reads at most the sphere's
    force, its vertex-first shape much less at the first tenth of a millimetre, and
    within a factor 4 of it from 1 N on."""
    probe = _Probe("pen", "plate")
    assert probe.force(-1e-4) == 0.0  # above the plate: no contact
    depths = (1e-4, 2e-4, 3e-4, 6e-4, 1e-3)
    forces = [probe.force(d) for d in depths]
    assert all(np.diff(forces) > 0)
    for d, f in zip(depths, forces, strict=True):
        sphere = math.pi * PRESSURE_GRADIENT_PA_PER_M * PEN_TIP_RADIUS_M * d**2
        assert 0 < f <= 1.05 * sphere
        if d >= 3e-4:
            assert f > sphere / 4


def test_the_stiffness_is_the_slope_at_the_asked_force():
    pen = contact_stiffness("pen", "plate", 1.0)
    analytic = 2 * math.sqrt(math.pi * PRESSURE_GRADIENT_PA_PER_M * PEN_TIP_RADIUS_M * 1.0)
    assert 0.6 * analytic < pen.stiffness_n_per_m < 1.4 * analytic
    assert 1e-4 < pen.depth_m < 6e-4
    # a sphere stiffens as it presses: 4x the force, about 2x the stiffness
    ratio = contact_stiffness("pen", "plate", 4.0).stiffness_n_per_m / pen.stiffness_n_per_m
    assert 1.6 < ratio < 2.5
    # the grinder's larger burr is stiffer at the same force; a cylinder of 0.1 m is
    # locally almost the plate
    assert contact_stiffness("grinder", "plate", 1.0).stiffness_n_per_m > pen.stiffness_n_per_m
    cylinder = contact_stiffness("pen", "cylinder:0.1", 1.0).stiffness_n_per_m
    assert cylinder == pytest.approx(pen.stiffness_n_per_m, rel=0.1)


def test_a_force_the_probe_cannot_reach_is_refused():
    with pytest.raises(ContactProbeError, match="positive force"):
        contact_stiffness("pen", "plate", 0.0)
    with pytest.raises(ContactProbeError, match="does not reach"):
        contact_stiffness("pen", "plate", 1e6)


def test_the_derived_gain_places_the_loop_s_damping():
    kp, kd = ControllerGains().kp[2], ControllerGains().kd[2]
    k_c = 9000.0
    kf = derived_force_gain(kp, kd, k_c)
    zeta = kd / (2 * math.sqrt(kp + kf * k_c))
    assert zeta == pytest.approx(FORCE_LOOP_DAMPING)
    # a stiffer contact, a smaller gain: the loop's stiffness Kf k_c stays the same
    assert derived_force_gain(kp, kd, 2 * k_c) * 2 * k_c == pytest.approx(kf * k_c)
    # an impedance already that quick needs no force gain
    assert derived_force_gain(1e5, kd, k_c) == 0.0


def test_a_scenario_chooses_its_force_gain_by_name():
    assert Scenario().force_gain == "contact"
    with pytest.raises(ValueError, match="force_gain: unknown force gain 'paper'"):
        Scenario(force_gain="paper")
    # gains.kf written by hand is Table II's rule; the derived one would overwrite it
    custom = ControllerGains(kf=(0, 0, 0.3, 0, 0, 0))
    with pytest.raises(ValueError, match="force_gain: .*table2"):
        Scenario(gains=custom)
    assert Scenario(gains=custom, force_gain="table2").gains.kf[2] == 0.3


def test_the_plan_derives_the_gain_at_the_touch_s_force():
    from drake_systems.plan import make_plan

    pen = make_plan(Scenario(char="I", touch="pen-short"))
    rule = pen.force_gain
    assert rule["rule"] == "contact" and 0.5 < rule["probed_force_n"] < 2.0
    assert pen.gains.kf[2] == pytest.approx(rule["kf_z"]) and 1.0 < rule["kf_z"] < 4.0
    table = make_plan(Scenario(char="I", touch="pen-short", force_gain="table2"))
    assert table.gains.kf[2] == 0.15 and table.force_gain == {"rule": "table2", "kf_z": 0.15}
    off = make_plan(Scenario(char="I", touch="pen-short", force_control=False))
    assert off.gains.kf[2] == 0.0 and off.force_gain["rule"] == "off"
    # the grinder presses harder with a stiffer burr: a smaller gain, the same loop
    grinder = make_plan(Scenario(char="I", touch="grinding-short"))
    assert grinder.force_gain["probed_force_n"] > rule["probed_force_n"]
    assert grinder.gains.kf[2] < pen.gains.kf[2]


def test_the_rule_gives_table_ii_s_gain_or_the_probed_one():
    """scenario_force_gain: "table2" and force control off keep gains.kf; "contact"
    derives Kf_z at the mean of the commanded forces in contact only, and, with no force
    commanded, falls back to Table II's and says why."""
    from drake_systems.contact_stiffness import scenario_force_gain

    gains, fz = ControllerGains(), np.array([0.0, 0.5, 1.5, 0.0])
    kw = dict(tool="pen", surface="plate", fz_command=fz)
    same, why = scenario_force_gain(gains, rule="table2", force_control=True, **kw)
    assert same is gains and why == {"rule": "table2", "kf_z": 0.15}
    same, why = scenario_force_gain(gains, rule="contact", force_control=False, **kw)
    assert same is gains and why["rule"] == "off"
    derived, why = scenario_force_gain(gains, rule="contact", force_control=True, **kw)
    probed = contact_stiffness("pen", "plate", 1.0)  # the mean of 0.5 and 1.5 N
    assert why["probed_force_n"] == 1.0 and why["rule"] == "contact"
    assert derived.kf[2] == pytest.approx(
        derived_force_gain(gains.kp[2], gains.kd[2], probed.stiffness_n_per_m)
    )
    assert derived.kf[:2] == gains.kf[:2] and derived.kp == gains.kp
    kw["fz_command"] = np.zeros(4)
    same, why = scenario_force_gain(gains, rule="contact", force_control=True, **kw)
    assert same is gains and why["why"] == "no force commanded"
