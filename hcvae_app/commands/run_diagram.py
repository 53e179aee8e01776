"""Write a letter or a text on the simulated arm: the learned stroke order and touch, replayed with
impedance/DOB control on a hydroelastic plate at 1 ms.

Writes scenario.yaml, log.csv, summary.json, diagram.svg, plate.png, forces.png and
replay.html to --out.

Examples:
    hcvae-run --char A --touch short          # or: python tools/run_diagram.py ...
    hcvae-run --char A --meshcat              # watch it live in Meshcat
    python tools/run_diagram.py --char A --touch short
    python tools/run_diagram.py --char W --touch grinding-short --height-offset-mm 1
    python tools/run_diagram.py --char W --touch grinding-short --no-force-control
    python tools/run_diagram.py --char W --touch pen-short --touch-method promp
    python tools/run_diagram.py --char A --fault tilt:2 --fault sensor-noise:0.05 --no-dob
    python tools/run_diagram.py --text "HELLO WORLD" --size-mm 30
    python tools/run_diagram.py --char A --arm iiwa --surface cylinder:0.1
    python tools/run_diagram.py --char A --arm my_robot.urdf --flange tool0 --surface tilted:20
    hcvae-run --char A --arm panda --hardware --with-stand-in  # the hardware path, no robot
    hcvae-run --char A --arm iiwa --hardware                   # the iiwa's driver on LCM
    hcvae-run --scenario runs/A-pen-short/scenario.yaml        # the same run again
    hcvae-run --scenario my.yaml --scenario-text '{force_gain: table2, gains: {kf: [0, 0, 0.3, 0, 0, 0]}}'
    hcvae-run --char A --force-gain table2                     # the paper's Table II
"""

from __future__ import annotations

import argparse
import sys
import time
from functools import partial
from pathlib import Path

from hcvae_app.scenario_cli import add_scenario_arguments, scenario_from_args
from hcvae_common.cli import ArgumentParser, run_and_exit, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder, replaced whole (default: runs/<text>-<touch>, then what "
        "differs from the defaults: arm, work piece, tool, seed, faults; never over "
        "another scenario's run)",
    )
    parser.add_argument("--no-html", action="store_true", help="skip the Meshcat replay.html")
    parser.add_argument(
        "--meshcat",
        action="store_true",
        help="watch the run live: serve Meshcat on localhost (its URL is printed) and run "
        "in real time",
    )
    parser.add_argument(
        "--no-fit-check",
        action="store_true",
        help="draw even where the touch does not fit the letter, plate or tool (the summary says so)",
    )
    hardware = parser.add_argument_group("a robot over LCM (iiwa or panda; docs: README)")
    hardware.add_argument(
        "--hardware",
        action="store_true",
        help="run on the robot that speaks its Drake driver's messages on --lcm-url, in "
        "real time, instead of simulating",
    )
    hardware.add_argument(
        "--lcm-url",
        default="",
        metavar="URL",
        help="the robot's LCM bus (default: LCM's own, UDP multicast; memq:// in-process)",
    )
    hardware.add_argument(
        "--with-stand-in",
        action="store_true",
        help="with --hardware: the stand-in robot (hcvae-hardware-sim) in this process on "
        "memq://, for trying the hardware path without a robot",
    )
    args = parser.parse_args(argv)
    if args.with_stand_in and not args.hardware:
        parser.error("--with-stand-in: it goes with --hardware")
    if args.meshcat and args.hardware:
        parser.error("--meshcat: a simulated run's view; a hardware run has no simulated scene")
    return run_cli(lambda: run(args), extra_errors=_run_errors())


def _run_errors():
    from drake_systems.hardware import HardwareError
    from hcvae_app.run import SimulationFailure

    return (SimulationFailure, HardwareError)


def run(args: argparse.Namespace) -> None:
    """Runs the scenario the arguments describe and reports it on stdout."""
    from drake_systems.plan import make_plan
    from hcvae_app.run import simulate
    from hcvae_app.run_folder import run_folder, run_name
    from hcvae_common.typed import dump_yaml

    scenario = scenario_from_args(args)
    plan = make_plan(scenario)  # every user error of the scenario, before anything is built
    out = args.out
    if out is None:  # never over another scenario's run (hcvae_app.run_folder)
        name = run_name(scenario, plan.touch.name, hardware=args.hardware)
        out = run_folder(name, dump_yaml(scenario))
    if args.hardware:
        from hcvae_app.hardware import run_hardware

        result = run_hardware(
            plan,
            lcm_url="memq://" if args.with_stand_in else args.lcm_url,
            with_stand_in=args.with_stand_in,
            out_dir=out,
            fit_check=not args.no_fit_check,
        )
        hw = result.summary["hardware"]
        print(
            f"ran {result.summary['simulated_time_s']:.2f} s on {hw['driver']}"
            + (" (the stand-in)" if args.with_stand_in else "")
            + f": missed {hw['missed_period_share']:.1%} of the control periods, worst "
            f"status-to-command latency {1e3 * (hw['worst_status_to_command_latency_s'] or 0):.1f} ms"
        )
    else:
        live = None
        if args.meshcat:
            from pydrake.geometry import StartMeshcat

            live = StartMeshcat()
            print(f"watch it at {live.web_url()}", flush=True)
            interactive = sys.stdin.isatty()
            if interactive:  # the run waits for the page, and the page for the user
                print("waiting for a browser on that page ...", flush=True)
                while live.GetNumActiveConnections() == 0:
                    time.sleep(0.1)
        result = simulate(
            plan,
            out_dir=out,
            record_html=not args.no_html,
            fit_check=not args.no_fit_check,
            live=live,
        )
        if live is not None and interactive:
            input("the run is done; press Enter to close the view ")
    s = result.summary
    print(
        f"{'ran' if args.hardware else 'simulated'} {s['simulated_time_s']:.2f} s in {s['wall_time_s']:.1f} s "
        f"(real-time factor {s['real_time_factor']:.2f}); force RMSE {s['force_rmse_n']:.3f} N, "
        f"position RMSE {s['position_rmse_xy_m'] * 1e3:.3f} mm, contact {s['contact_fraction']:.0%}, "
        f"max force {s['max_force_n']:.2f} N -> {out}"
    )
    drawing = s.get("drawing")
    if drawing is not None and drawing["measures"]["chamfer_m"] is not None:
        m = drawing["measures"]
        print(
            f"drawing: {len(drawing['paths'])} path(s) in {len(drawing['strokes'])} stroke(s), "
            f"{drawing['size_mm'][0]:.1f} x {drawing['size_mm'][1]:.1f} mm; the marks lie "
            f"{m['chamfer_m'] * 1e3:.2f} mm from its paths (chamfer, {m['chamfer_ratio']:.1%} "
            f"of its size), completeness {m['completeness']:.0%}, precision {m['precision']:.0%}"
        )
    for line in s["warnings"] + s.get("notes", []):
        print(f"note: {line}")


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
