"""The stand-in robot: the scenario's arm (iiwa or panda), tool, work piece and wrist
force/torque sensor in Drake, answering on LCM with exactly its driver's messages at
the driver's rates, in real time (drake_systems.hardware).

Develop against it without a robot, or check a setup before the robot moves: start it,
then run `hcvae-run --hardware` with the same scenario and bus in another process.

Examples:
    hcvae-hardware-sim --arm panda --char A                 # on LCM's default bus
    hcvae-hardware-sim --arm iiwa --lcm-url udpm://239.255.76.67:7667?ttl=0
"""

from __future__ import annotations

import argparse
from functools import partial

from hcvae_app.scenario_cli import add_scenario_arguments, scenario_from_args
from hcvae_common.cli import ArgumentParser, run_and_exit, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument("--lcm-url", default="", metavar="URL", help="the bus (default: LCM's)")
    parser.add_argument(
        "--duration-s",
        type=float,
        default=None,
        help="how long to run [s] (default: until interrupted)",
    )
    args = parser.parse_args(argv)
    if args.duration_s is not None and not args.duration_s > 0:
        parser.error(f"--duration-s: must be positive, got {args.duration_s}")
    return run_cli(lambda: run(args), extra_errors=_errors())


def _errors():
    from drake_systems.hardware import HardwareError

    return (HardwareError,)


def run(args: argparse.Namespace) -> None:
    from drake_systems.plan import make_plan
    from hcvae_app.hardware import run_stand_in

    plan = make_plan(scenario_from_args(args))
    print(f"stand-in {plan.cell.arm.name} on {args.lcm_url or 'LCM default bus'}", flush=True)
    t = run_stand_in(plan, lcm_url=args.lcm_url, duration_s=args.duration_s)
    print(f"ran {t:.2f} s")


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
