"""Write a letter or a text on the simulated arm: the learned stroke order and touch, replayed with
impedance/DOB control on a hydroelastic plate at 1 ms.

Writes log.csv, summary.json, diagram.svg, plate.png, forces.png and replay.html to --out.

Examples:
    hcvae-run --char A --touch short          # or: python tools/run_diagram.py ...
    python tools/run_diagram.py --char A --touch short
    python tools/run_diagram.py --char W --touch grinding-short --height-offset-mm 1
    python tools/run_diagram.py --char W --touch grinding-short --no-force-control
    python tools/run_diagram.py --char W --touch pen-short --touch-method promp
    python tools/run_diagram.py --char A --fault tilt:2 --fault sensor-noise:0.05 --no-dob
    python tools/run_diagram.py --text "HELLO WORLD" --size-mm 30
    python tools/run_diagram.py --char A --arm iiwa --surface cylinder:0.1
    python tools/run_diagram.py --char A --arm my_robot.urdf --flange tool0 --surface tilted:20
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_systems.scenario import HEIGHT_OFFSET_RANGE_MM
from hcvae_common.cli import run_cli


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--char", default="A", help="the letter (a stroke-order model)")
    parser.add_argument(
        "--text",
        default=None,
        help='a text to write instead of --char, e.g. "HELLO WORLD": its characters in lines '
        "that fit the plate",
    )
    parser.add_argument(
        "--size-mm",
        type=float,
        default=None,
        help="the letter height [mm] (default: a letter at its model's size, a text at 40 mm "
        "or smaller to fit the plate)",
    )
    parser.add_argument(
        "--touch", default="short", help="the touch model (short = pen-short, long = pen-long, ...)"
    )
    parser.add_argument(
        "--touch-method",
        default="cvae",
        help="the touch model's kind: cvae (CVAE_traj), or the baselines promp or dmp",
    )
    parser.add_argument(
        "--tool", default=None, help="pen or grinder (default: the touch's own tool)"
    )
    lo, hi = HEIGHT_OFFSET_RANGE_MM
    parser.add_argument(
        "--height-offset-mm",
        type=float,
        default=0.0,
        help=f"commanded height offset [mm], from {lo:g} to {hi:g} (positive: higher)",
    )
    parser.add_argument(
        "--no-force-control", action="store_true", help="control without force information"
    )
    parser.add_argument(
        "--no-dob",
        action="store_true",
        help="switch the disturbance observer off (impedance on the nominal inertias alone)",
    )
    parser.add_argument(
        "--surface-following",
        action="store_true",
        help="for a work piece whose pose is not known exactly: land slowly, integrate the "
        "force error and follow the surface's estimated slope (off: the paper's law)",
    )
    parser.add_argument(
        "--no-friction-compensation",
        action="store_true",
        help="leave the work piece's friction that the wrist sensor reads uncompensated "
        "(the paper's law)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME:VALUE",
        help="a fault of the real cell, repeatable: sensor-noise:N_RMS, sensor-bias:N, "
        "sensor-delay:MS, tilt:DEG, friction:FACTOR, tool-mass:FACTOR, link-mass:FACTOR, "
        "torque-limit:NM (or none)",
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="sample z_point and z_traj (default: z = 0)"
    )
    parser.add_argument(
        "--solver",
        default="auto",
        help="contact solver: auto (TAMSI, unless the arm's joint damping needs SAP: then "
        "lagged), tamsi, sap, similar or lagged",
    )
    parser.add_argument(
        "--arm",
        default="arm6",
        help="the arm: arm6 (shipped), xarm6, panda or iiwa (pybullet_data), or a URDF/SDF path "
        "of any 6- or 7-DOF arm",
    )
    parser.add_argument(
        "--flange",
        default=None,
        help="the arm's link the tool is welded to (default: the last link of its chain)",
    )
    parser.add_argument(
        "--base-pose",
        default="0,0,0,0,0,0",
        metavar="X,Y,Z,ROLL,PITCH,YAW",
        help="where the arm's root is welded [m, rad] (default: the origin)",
    )
    parser.add_argument(
        "--surface",
        default="plate",
        help="the work piece: plate, tilted:DEG, cylinder:RADIUS_M or mesh:PATH.obj",
    )
    parser.add_argument(
        "--work-piece",
        default=None,
        metavar="X,Y,Z",
        help="the work piece's centre in the world [m] (default: arm6's shipped place, or a "
        "place in the arm's dexterous workspace)",
    )
    parser.add_argument(
        "--models",
        default=None,
        help="folder of checkpoints, searched before the shipped ones (default: the shipped ones)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: runs/<char>-<touch>)"
    )
    parser.add_argument("--no-html", action="store_true", help="skip the Meshcat replay.html")
    parser.add_argument(
        "--no-fit-check",
        action="store_true",
        help="draw even where the touch does not fit the letter, plate or tool (the summary says so)",
    )
    args = parser.parse_args(argv)

    from hcvae_app.run import SimulationFailure

    return run_cli(lambda: run(args), extra_errors=(SimulationFailure,))


def _numbers(text: str, count: int, flag: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{flag} {text}: expected {count} comma-separated numbers") from None
    if len(values) != count:
        raise ValueError(f"{flag} {text}: expected {count} comma-separated numbers")
    return values


def run(args: argparse.Namespace) -> None:
    """Runs the scenario the arguments describe and reports it on stdout."""
    from drake_systems.scenario import Faults, Scenario
    from hcvae_app.run import simulate

    scenario = Scenario(
        char=args.char,
        touch=args.touch,
        tool=args.tool,
        height_offset_mm=args.height_offset_mm,
        force_control=not args.no_force_control,
        contact_solver=args.solver,
        seed=args.seed,
        model_dir=args.models,
        touch_method=args.touch_method,
        dob=not args.no_dob,
        surface_following=args.surface_following,
        friction_compensation=not args.no_friction_compensation,
        faults=Faults.parse(args.fault),
        text=args.text,
        size_mm=args.size_mm,
        arm=args.arm,
        flange=args.flange,
        base_pose=_numbers(args.base_pose, 6, "--base-pose"),
        surface=args.surface,
        work_piece=None
        if args.work_piece is None
        else _numbers(args.work_piece, 3, "--work-piece"),
    )
    suffix = "" if args.touch_method == "cvae" else f"-{args.touch_method}"
    out = args.out or Path("runs") / f"{scenario.label}-{args.touch}{suffix}"
    result = simulate(
        scenario, out_dir=out, record_html=not args.no_html, fit_check=not args.no_fit_check
    )
    s = result.summary
    print(
        f"simulated {s['simulated_time_s']:.2f} s in {s['wall_time_s']:.1f} s "
        f"(real-time factor {s['real_time_factor']:.2f}); force RMSE {s['force_rmse_n']:.3f} N, "
        f"position RMSE {s['position_rmse_xy_m'] * 1e3:.3f} mm, contact {s['contact_fraction']:.0%}, "
        f"max force {s['max_force_n']:.2f} N -> {out}"
    )
    for line in s["warnings"] + s.get("notes", []):
        print(f"note: {line}")


if __name__ == "__main__":
    sys.exit(main())
