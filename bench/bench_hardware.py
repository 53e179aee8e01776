"""The hardware path in real time, against the stand-in robot: 'A' with pen-short on the
iiwa and the Panda through `hcvae-run --hardware --with-stand-in` (the controller and the
stand-in in one process, LCM's memq://, paced at real-time rate 1.0), and the same
scenario fully simulated with the same controller (Table II's force gain, as a hardware
run takes it).

For each arm: the share of control periods missed (a period is missed when the loop
reaches it more than one period behind real time, `hcvae_app.hardware.Pacing`), the
worst lateness, the worst status-to-command latency on the bus (a status seen to the next
command seen, wall clock), and the force and tip RMSE of both runs. Targets: missed
periods <= 1 %, force RMSE within 15 % of the simulated run's.

The reference for the paced runs is the machine's own scheduling: how often a loop that
only reads the clock sees it jump by more than one and three control periods
(`machine_stalls`). A loop that must answer every 1 ms misses at least those.

Then, unpaced, the same letter through the stand-in with the simulation's default force
gain (derived from the contact stiffness) kept: what the one period of delay the bus
adds does to it (`derived_gain_over_the_bus` in the file). And, fully simulated, the
letter with one control period of torque delay added after the controller (the
`actuation-delay:1` fault) at the derived force gain, Kf_z 1 and 0.5, and Table II's:
the delay margin (`delay_margin`).

Usage: .venv/bin/python bench/bench_hardware.py [--out bench/results/hardware.json]
    [--arms iiwa,panda] [--char A]
"""

from __future__ import annotations

import json
import sys
from datetime import UTC, datetime

from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text
from hcvae_common.cli import ArgumentParser

ARMS = ("iiwa", "panda")


def one(arm: str, char: str) -> dict:
    from hcvae_app.hardware import HardwareStop, run_hardware
    from hcvae_app.run import simulate

    row = {"arm": arm, "char": char, "touch": "pen-short"}
    plan = make_plan(Scenario(char=char, touch="pen-short", arm=arm))
    try:
        hw = run_hardware(plan, lcm_url="memq://", with_stand_in=True, progress=False).summary
        row["stop"] = None
    except HardwareStop as e:
        hw, row["stop"] = e.result.summary, str(e).split(";")[0]
    sim_plan = make_plan(Scenario(char=char, touch="pen-short", arm=arm, force_gain="table2"))
    sim = simulate(sim_plan, progress=False, record_html=False).summary
    h = hw["hardware"]
    row.update(
        control_periods=h["control_periods"],
        missed_period_share=h["missed_period_share"],
        worst_lateness_s=h["worst_lateness_s"],
        worst_status_to_command_latency_s=h["worst_status_to_command_latency_s"],
        real_time_factor=hw["real_time_factor"],
        force_rmse_n=hw.get("force_rmse_n"),
        simulated_force_rmse_n=sim["force_rmse_n"],
        position_rmse_xy_m=hw.get("position_rmse_xy_m"),
        simulated_position_rmse_xy_m=sim["position_rmse_xy_m"],
    )
    if row["force_rmse_n"] is not None:
        row["force_rmse_ratio"] = row["force_rmse_n"] / row["simulated_force_rmse_n"]
    # the derived force gain over the bus, unpaced
    try:
        derived = run_hardware(
            plan,
            lcm_url="memq://",
            with_stand_in=True,
            progress=False,
            realtime_rate=0.0,
            keep_force_gain=True,
        ).summary
        stop = None
    except HardwareStop as e:
        derived, stop = e.result.summary, str(e).split(";")[0]
    default = simulate(plan, progress=False, record_html=False).summary
    row["derived_gain_over_the_bus"] = {
        "kf_z": plan.gains.kf[2],
        "stop": stop,
        "force_rmse_n": derived.get("force_rmse_n"),
        "max_force_n": derived.get("max_force_n"),
        "force_tracking": derived.get("force_tracking"),
        # how fast the loop and the stand-in run together, unpaced: against real time
        "real_time_factor": derived.get("real_time_factor"),
        "simulated_force_rmse_n": default["force_rmse_n"],
    }
    return row


def machine_stalls(seconds: float = 5.0) -> dict:
    """The machine's own scheduling gaps, the reference for the paced runs: a Python loop
    that only reads the clock, and how often it saw the clock jump by more than one and
    three control periods (the VM's host taking the core away). A loop that must answer
    every 1 ms cannot miss fewer periods than this."""
    import time

    t0 = last = time.perf_counter()
    gaps = []
    while (now := time.perf_counter()) - t0 < seconds:
        if now - last > 1e-3:
            gaps.append(now - last)
        last = now
    return {
        "seconds": seconds,
        "gaps_over_1ms_per_s": sum(g > 1e-3 for g in gaps) / seconds,
        "gaps_over_3ms_per_s": sum(g > 3e-3 for g in gaps) / seconds,
        "worst_gap_s": max(gaps, default=0.0),
    }


def _n(value) -> str:
    return "none" if value is None else f"{value:.4f} N"


DELAY_GAINS = ("contact", "1.0", "0.5", "table2")


def delay_margin(arm: str, char: str) -> list[dict]:
    """The letter, simulated, with one period of torque delay, at each of `DELAY_GAINS`."""
    from dataclasses import replace

    from drake_systems.scenario import ControllerGains, Faults
    from hcvae_app.run import SimulationFailure, simulate

    rows = []
    base = Scenario(char=char, touch="pen-short", arm=arm, safety_force_n=1e4)
    base = replace(base, faults=Faults.parse(["actuation-delay:1"]))
    for gain in DELAY_GAINS:
        scenario = replace(base, force_gain="table2" if gain != "contact" else "contact")
        if gain not in ("contact", "table2"):
            kf = (0.0, 0.0, float(gain), 0.0, 0.0, 0.0)
            scenario = replace(scenario, gains=replace(ControllerGains(), kf=kf))
        plan = make_plan(scenario)
        try:
            s = simulate(plan, progress=False, record_html=False, fit_check=False).summary
        except SimulationFailure as e:
            s = e.result.summary
        rows.append(
            {
                "arm": arm,
                "gain": gain,
                "kf_z": plan.gains.kf[2],
                "force_rmse_n": s.get("force_rmse_n"),
                "max_force_n": s.get("max_force_n"),
                "position_rmse_xy_m": s.get("position_rmse_xy_m"),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench/results/hardware.json")
    ap.add_argument("--arms", default=",".join(ARMS))
    ap.add_argument("--char", default="A")
    args = ap.parse_args(argv)
    arms = args.arms.split(",")
    unknown = [a for a in arms if a not in ARMS]
    if unknown:
        print(
            f"error: --arms: no Drake driver for {unknown}; known: {', '.join(ARMS)}",
            file=sys.stderr,
        )
        return 2
    stalls = machine_stalls()
    print(
        f"the machine: {stalls['gaps_over_1ms_per_s']:.0f} clock gaps over 1 ms a second, "
        f"{stalls['gaps_over_3ms_per_s']:.0f} over 3 ms, the worst {1e3 * stalls['worst_gap_s']:.1f} ms",
        flush=True,
    )
    rows = []
    for arm in arms:
        rows.append(r := one(arm, args.char))
        print(
            f"{arm:6s} missed {r['missed_period_share']:.2%} of {r['control_periods']} periods, "
            f"worst late {1e3 * r['worst_lateness_s']:.1f} ms, worst latency "
            f"{1e3 * (r['worst_status_to_command_latency_s'] or 0):.1f} ms; force RMSE "
            f"{_n(r['force_rmse_n'])} against {_n(r['simulated_force_rmse_n'])} simulated"
            + (f"; {r['stop']}" if r["stop"] else ""),
            flush=True,
        )
        d = r["derived_gain_over_the_bus"]
        print(
            f"{arm:6s} derived Kf {d['kf_z']:.2f} over the bus: force RMSE "
            f"{_n(d['force_rmse_n'])} (simulated {_n(d['simulated_force_rmse_n'])}), "
            f"max {_n(d['max_force_n'])}, real-time factor {d['real_time_factor']:.2f}"
            + (f"; {d['stop']}" if d["stop"] else ""),
            flush=True,
        )
    margin = []
    for arm in arms:
        for r in delay_margin(arm, args.char):
            margin.append(r)
            print(
                f"{arm:6s} one period of torque delay, Kf {r['kf_z']:.2f} ({r['gain']}): "
                f"force RMSE {_n(r['force_rmse_n'])}, max {_n(r['max_force_n'])}",
                flush=True,
            )
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "delay_margin": margin,
        "machine_stalls": stalls,
        "machine": machine_description(),
        "command": "bench/bench_hardware.py",
        "rows": rows,
    }
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
