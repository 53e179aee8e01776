"""Run a grid of scenarios on Ray: every combination of the values given, one table of
results (DIR/results.csv), heat maps of force RMSE and mark completeness.

Each axis takes a comma-separated list; --fault is repeatable, one grid value each
("none" for no fault; several faults in one value joined by "+"). A grid can also come
from a YAML or JSON file (--grid), which the flags given override. A sweep started again
with the same --out skips the runs already finished.

Examples:
    hcvae-sweep --char A,W --touch pen-short --height-offset-mm=-1,0,1,2 --force-control on,off --out runs/sweep
    hcvae-sweep --char A,W --fault none --fault sensor-noise:0.05 --fault tilt:2 --dob on,off --out runs/faults
    hcvae-sweep --grid study.yaml --out runs/study --address ray://head:10001
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hcvae_common.cli import run_cli


def _list(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--grid", type=Path, default=None, help="a YAML or JSON grid file")
    parser.add_argument("--char", default=None, help="letters, e.g. A,W")
    parser.add_argument("--touch", default=None, help="touch models, e.g. pen-short,grinding-long")
    parser.add_argument("--tool", default=None, help="pen, grinder, or auto (the touch's own)")
    parser.add_argument(
        "--height-offset-mm", default=None, help="e.g. =-1,0,1,2 (with =: the list starts with -)"
    )
    parser.add_argument("--force-control", default=None, help="on, off or on,off")
    parser.add_argument("--dob", default=None, help="on, off or on,off")
    parser.add_argument(
        "--surface-following",
        default=None,
        help="on, off or on,off: land slowly, integrate the force error and follow the "
        "estimated surface slope (for a work piece whose pose is not known exactly)",
    )
    parser.add_argument(
        "--friction-compensation",
        default=None,
        help="on, off or on,off: cancel the friction the wrist sensor reads (default on; "
        "off: the paper's law)",
    )
    parser.add_argument(
        "--fault", action="append", default=None, metavar="NAME:VALUE", help="repeatable"
    )
    parser.add_argument("--seeds", default=None, help="latent seeds, e.g. 0,1,2 (none: z = 0)")
    parser.add_argument("--touch-method", default=None, help="cvae, promp, dmp")
    parser.add_argument("--arm", default=None, help="arms, e.g. arm6,iiwa (or URDF/SDF paths)")
    parser.add_argument(
        "--surface",
        action="append",
        default=None,
        help="a work piece, repeatable: plate, tilted:DEG, cylinder:RADIUS_M, mesh:PATH.obj",
    )
    parser.add_argument("--out", type=Path, required=True, help="the sweep's folder")
    parser.add_argument("--address", default=None, help="join this Ray cluster (default: local)")
    parser.add_argument("--cpus", type=int, default=None, help="local Ray workers (default: cores)")
    args = parser.parse_args(argv)
    return run_cli(lambda: run(args))


def run(args: argparse.Namespace) -> None:
    from hcvae_app.sweep import AXES, Grid, run_sweep

    data = {}
    if args.grid is not None:
        grid = Grid.from_file(args.grid)
        data = {a: list(getattr(grid, a)) for a in AXES}
    for axis, value in (
        ("char", args.char),
        ("touch", args.touch),
        ("tool", args.tool),
        ("height_offset_mm", args.height_offset_mm),
        ("force_control", args.force_control),
        ("dob", args.dob),
        ("surface_following", args.surface_following),
        ("friction_compensation", args.friction_compensation),
        ("seed", args.seeds),
        ("touch_method", args.touch_method),
        ("arm", args.arm),
    ):
        if value is not None:
            data[axis] = _list(value)
    if args.fault is not None:
        data["fault"] = args.fault
    if args.surface is not None:
        data["surface"] = args.surface
    if args.cpus is not None and args.cpus < 1:
        raise ValueError("--cpus must be at least 1")
    grid = Grid.from_mapping(data)
    result = run_sweep(grid, args.out, address=args.address, num_cpus=args.cpus)
    failed = [r for r in result.rows if not r.get("completed")]
    print(
        f"{len(result.rows)} runs ({result.ran} run now, {result.skipped} already done) in "
        f"{result.wall_time_s / 60:.1f} min; {len(failed)} did not complete -> {args.out / 'results.csv'}"
    )
    for r in failed[:10]:
        print(f"  {r['char']} {r['touch']} {r['fault']}: {r['failure']}")


if __name__ == "__main__":
    sys.exit(main())
