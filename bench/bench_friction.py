"""What the work piece's friction costs each arm (why the light xArm 6 loses force
accuracy) and what the friction compensation buys: 'A' with pen-short at 0 mm
offset on the plate, on each arm, with the plate's friction as it is and times 0.01
(`--fault friction:0.01`), each with the friction compensation off (the paper's law) and
on (`Scenario.friction_compensation`), and optionally under other DOB cut-offs; with
`--grinder`, also 'W' with grinding-long (3-4 N, where the compensation costs force).

For each run: the force RMSE along the normal and the uv RMSE over the strokes (the
targets: 0.1 N, 0.5 mm), and the correlation of the force error with the
command's velocity along u. For each arm: its task-space mobility J M^-1 J^T at the
tip, averaged over the run's drawing poses: the normal-tangential term (how much a
sideways force at the tip accelerates it along the normal, per kg) and the normal one.

Usage: .venv/bin/python bench/bench_friction.py [--arms arm6,xarm6,panda,iiwa]
    [--dob-cutoffs 40] [--grinder] [--out bench/results/friction.json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from drake_systems.plan import make_plan
from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text

ARMS = ("arm6", "xarm6", "panda", "iiwa")
# (friction factor, compensation): the paper's law with and without the friction, and
# the compensation on the plate as it is
CASES = ((1.0, False), (0.01, False), (1.0, True))
LETTERS = {"pen-short": "A", "grinding-long": "W"}


def mobility(scenario, log, every: int = 200) -> dict:
    """The mean over the drawing samples (one in `every`) of the tip's translational
    mobility J M^-1 J^T [1/kg]: its normal-tangential and its normal term."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_systems.plan import make_plan

    plan = make_plan(scenario)
    plant, models = plan.control_plant, plan.control_models
    context = plant.CreateDefaultContext()
    n = plant.num_positions()
    rows = np.flatnonzero(log["stroke"] >= 0)[::every]
    q_all = np.column_stack([log[f"q{j + 1}"] for j in range(n)])
    coupling, normal = [], []
    for i in rows:
        plant.SetPositions(context, q_all[i])
        M = plant.CalcMassMatrix(context)
        J = plant.CalcJacobianSpatialVelocity(
            context,
            JacobianWrtVariable.kV,
            models.tip_frame,
            np.zeros(3),
            plant.world_frame(),
            plant.world_frame(),
        )[3:]
        L = J @ np.linalg.solve(M, J.T)  # on the plate, the normal is the world z
        coupling.append(np.hypot(L[2, 0], L[2, 1]))
        normal.append(L[2, 2])
    return {
        "normal_tangential_mobility_per_kg": float(np.mean(coupling)),
        "normal_mobility_per_kg": float(np.mean(normal)),
    }


def one(
    arm: str, friction: float, dob_cutoff_hz: float, compensation: bool, touch: str = "pen-short"
) -> dict:
    from drake_systems.scenario import ControllerGains, Faults, Scenario
    from hcvae_app.run import simulate

    scenario = Scenario(
        char=LETTERS[touch],
        touch=touch,
        arm=arm,
        gains=replace(ControllerGains(), dob_cutoff_hz=dob_cutoff_hz),
        faults=Faults(friction_factor=friction),
        friction_compensation=compensation,
    )
    r = simulate(make_plan(scenario), progress=False, record_html=False)
    m, log = r.summary, r.log
    drawing = log["stroke"] >= 0
    error = (log["fz"] - log["fz_cmd"])[drawing]
    speed_u = np.gradient(log["u_cmd"], log["t"])[drawing]
    return {
        "arm": arm,
        "touch": touch,
        "friction_factor": friction,
        "friction_compensation": compensation,
        "dob_cutoff_hz": dob_cutoff_hz,
        "force_rmse_n": m["force_rmse_n"],
        "uv_rmse_mm": m["position_rmse_xy_m"] * 1e3,
        "force_error_corr_with_u_speed": float(np.corrcoef(error, speed_u)[0, 1]),
        "_scenario": scenario,
        "_log": log,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", default=",".join(ARMS))
    parser.add_argument("--dob-cutoffs", default="40", help="DOB cut-offs [Hz], comma-separated")
    parser.add_argument("--grinder", action="store_true", help="also 'W' with grinding-long")
    parser.add_argument("--out", type=Path, default=Path("bench/results/friction.json"))
    args = parser.parse_args()
    arms = args.arms.split(",")
    cutoffs = [float(c) for c in args.dob_cutoffs.split(",")]
    touches = ["pen-short"] + (["grinding-long"] if args.grinder else [])
    runs, arm_mobility = [], {}
    for arm in arms:
        for touch in touches:
            for cutoff in cutoffs:
                for friction, compensation in CASES:
                    r = one(arm, friction, cutoff, compensation, touch)
                    if arm not in arm_mobility:
                        arm_mobility[arm] = mobility(r["_scenario"], r["_log"])
                    runs.append({k: v for k, v in r.items() if not k.startswith("_")})
                    print(
                        f"{arm:6s} {touch:13s} DOB {cutoff:5.0f} Hz friction x{friction:<5g} "
                        f"compensation {'on ' if compensation else 'off'}  "
                        f"force {r['force_rmse_n']:.3f} N  uv {r['uv_rmse_mm']:.2f} mm  "
                        f"corr(force error, u speed) {r['force_error_corr_with_u_speed']:+.2f}",
                        flush=True,
                    )
        mob = arm_mobility[arm]
        print(
            f"{arm:6s} mobility: normal-tangential "
            f"{mob['normal_tangential_mobility_per_kg']:.3f} 1/kg, "
            f"normal {mob['normal_mobility_per_kg']:.3f} 1/kg",
            flush=True,
        )
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_friction.py --arms "
        + args.arms
        + f" --dob-cutoffs {args.dob_cutoffs}"
        + (" --grinder" if args.grinder else ""),
        "runs": runs,
        "mobility": arm_mobility,
    }
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
