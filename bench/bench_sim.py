"""Quality and speed of the simulated station.

- tracking: the pen, force control on, height offset 0: force RMSE while drawing, tip
  position RMSE in x and y, maximum force against the safety limit;
- speed: the whole diagram's real-time factor (a plain run), and the share of wall time
  spent inside our Python systems' callbacks (a second run, with them wrapped in timers);
- the controller's update alone, its inputs cached, and the plant kinematics inside it;
- Fig. 17: "W" with the grinding tool at height offsets -1, 0, +1, +2 mm, with and
  without force control: mark completeness, contact fraction, mean and max force.

Usage: .venv/bin/python bench/bench_sim.py [--skip-fig17] [--out bench/results/sim.json]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path

from drake_systems import (
    contact_force_reader,
    impedance_dob_controller,
    touch_trajectory_source,
    wrist_force_sensor,
)
from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae.pipeline import machine_description
from hcvae_app.run import SimulationFailure, simulate
from hcvae_app.speed import plant_alone_rtf
from hcvae_common.atomic import atomic_write_text

CALLBACKS = [
    (impedance_dob_controller.ImpedanceDobController, "_update"),
    (contact_force_reader.ContactForceReader, "_calc_contact"),
    (wrist_force_sensor.WristForceSensor, "_calc_wrench"),
    (touch_trajectory_source.TouchTrajectorySource, "_calc_command"),
]
SPENT: dict[str, float] = defaultdict(float)  # inclusive, per callback
OUTERMOST = [0.0]  # time in callbacks not called from another callback (no double count)
DEPTH = [0]


def _timed(name, fn):
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        DEPTH[0] += 1
        try:
            return fn(*args, **kwargs)
        finally:
            DEPTH[0] -= 1
            dt = time.perf_counter() - t0
            SPENT[name] += dt
            if DEPTH[0] == 0:
                OUTERMOST[0] += dt

    return wrapper


def tracking_and_speed(char: str) -> dict:
    """Tracking and the real-time factor from a plain run; the Python share from a second
    run with the callbacks wrapped in timers (which slow it: its RTF is given apart)."""
    scenario = Scenario(char=char, touch="pen-short", tool="pen")
    plain = simulate(make_plan(scenario), progress=False, record_html=False).summary
    SPENT.clear()
    OUTERMOST[0] = 0.0
    originals = [(cls, name, getattr(cls, name)) for cls, name in CALLBACKS]
    for cls, name, fn in originals:
        setattr(cls, name, _timed(f"{cls.__name__}.{name}", fn))
    try:
        r = simulate(make_plan(scenario), progress=False, record_html=False)
    finally:
        for cls, name, fn in originals:
            setattr(cls, name, fn)
    s = r.summary
    # includes the C++ work (e.g. contact results) that the callbacks' input evaluations trigger
    python_s = OUTERMOST[0]
    return {
        "char": char,
        "force_rmse_n": s["force_rmse_n"],
        "force_tracking": s["force_tracking"],
        "position_rmse_x_m": s["position_rmse_x_m"],
        "position_rmse_y_m": s["position_rmse_y_m"],
        "max_force_n": s["max_force_n"],
        "safety_force_n": s["safety_force_n"],
        "contact_fraction": s["contact_fraction"],
        "simulated_time_s": s["simulated_time_s"],
        "wall_time_s": s["wall_time_s"],
        "real_time_factor": plain["real_time_factor"],
        "timed_run_real_time_factor": s["real_time_factor"],
        "python_share": python_s / s["wall_time_s"],
        "python_us_per_step": {k: v / s["samples"] * 1e6 for k, v in sorted(SPENT.items())},
    }


def controller_profile(repeats: int = 3000) -> dict:
    """Microseconds per call of ImpedanceDobController's update with its inputs cached
    (mid-stroke on "I"), and of the plant kinematics that the update calls."""
    import numpy as np
    from pydrake.multibody.tree import JacobianWrtVariable
    from pydrake.systems.analysis import Simulator

    from drake_systems.chain_kinematics import chain_kinematics
    from drake_systems.diagram import build_diagram

    diagram, h = build_diagram(make_plan(Scenario(char="I", touch="pen-short")))
    sim = Simulator(diagram)
    sim.AdvanceTo(1.0)
    ctl = h.controller
    context = ctl.GetMyContextFromRoot(sim.get_context())
    state = ctl.AllocateDiscreteVariables()
    plant, pc, world, tip = ctl._plant, ctl._plant_context, ctl._world, ctl._tip
    qv = np.concatenate((ctl.state_input.Eval(context)[:6], np.zeros(6)))
    origin = np.zeros(3)

    def kinematics():  # what the update computes, through the plant's own calls
        plant.SetPositionsAndVelocities(pc, qv)
        plant.CalcRelativeTransform(pc, world, tip)
        plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, tip, origin, world, world)
        plant.CalcBiasSpatialAcceleration(pc, JacobianWrtVariable.kV, tip, origin, world, world)
        plant.CalcGravityGeneralizedForces(pc)

    chain = ctl._chain

    def compiled():  # the same, as the update computes it (drake_systems.chain_kinematics)
        chain_kinematics(qv[:6], qv[6:], *chain.arrays)

    def per_call_us(fn) -> float:
        fn()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - t0) / repeats * 1e6

    return {
        "update_us": per_call_us(lambda: ctl._update(context, state)),
        "kinematics_drake_us": per_call_us(kinematics),
        "kinematics_compiled_us": per_call_us(compiled),
    }


def fig17(touch: str) -> list[dict]:
    rows = []
    for force_control in (True, False):
        for offset in (-1.0, 0.0, 1.0, 2.0):
            sc = Scenario(
                char="W",
                touch=touch,
                tool="grinder",
                height_offset_mm=offset,
                force_control=force_control,
            )
            try:
                s = simulate(make_plan(sc), progress=False, record_html=False).summary
            except SimulationFailure as e:  # a run over the safety limit is a result here
                s = e.result.summary
            rows.append(
                {
                    "force_control": force_control,
                    "height_offset_mm": offset,
                    **{
                        k: s.get(k)
                        for k in (
                            "contact_fraction",
                            "mark_completeness",
                            "mean_force_n",
                            "max_force_n",
                            "force_rmse_n",
                            "completed",
                            "failure",
                        )
                    },
                }
            )
            print(rows[-1], flush=True)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/sim.json"))
    parser.add_argument("--skip-fig17", action="store_true")
    parser.add_argument("--fig17-touch", default="grinding-long")
    args = parser.parse_args()
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_sim.py" + (" --skip-fig17" if args.skip_fig17 else ""),
        "plant_alone_rtf_before": plant_alone_rtf(),
    }
    result["tracking"] = [tracking_and_speed(c) for c in ("A", "W")]
    result["plant_alone_rtf_after"] = plant_alone_rtf()
    # the diagram against the plant alone, the mean of the two references of this run
    reference = (result["plant_alone_rtf_before"] + result["plant_alone_rtf_after"]) / 2
    for t in result["tracking"]:
        t["rtf_ratio_to_plant_alone"] = t["real_time_factor"] / reference
    print(
        f"plant alone in contact (the machine's reference): RTF {result['plant_alone_rtf_before']:.2f} "
        f"before, {result['plant_alone_rtf_after']:.2f} after"
    )
    for t in result["tracking"]:
        print(
            f"{t['char']}: force RMSE {t['force_rmse_n']:.3f} N, position RMSE x {t['position_rmse_x_m'] * 1e3:.3f} mm "
            f"y {t['position_rmse_y_m'] * 1e3:.3f} mm, max force {t['max_force_n']:.2f} N, RTF {t['real_time_factor']:.2f}, "
            f"({t['rtf_ratio_to_plant_alone']:.2f} of the plant alone), "
            f"Python share {t['python_share']:.0%}",
            flush=True,
        )
        print("   us/step:", {k: round(v, 1) for k, v in t["python_us_per_step"].items()})
    result["controller_profile"] = controller_profile()
    print(
        "controller update, inputs cached: {update_us:.1f} us; its kinematics compiled "
        "{kinematics_compiled_us:.1f} us, through the plant {kinematics_drake_us:.1f} us".format(
            **result["controller_profile"]
        )
    )
    if not args.skip_fig17:
        result["fig17"] = fig17(args.fig17_touch)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
