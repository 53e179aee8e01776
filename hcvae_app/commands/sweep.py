"""Run a grid of scenarios on Ray: every combination of the values given, one table of
results (DIR/results.csv), pictures of force RMSE and mark completeness across it.

Every scenario field is an axis (the flags below, the same as hcvae-run's); each takes a
comma-separated list, and --fault, --surface and --text are repeatable, one grid value
each ("none" for no fault; several faults in one value joined by "+"). A grid can also
come from a YAML or JSON file (--grid), which the flags given override; the axes not
named keep the base scenario's value (--scenario). A sweep started again with the same
--out skips the runs already finished.

Examples:
    hcvae-sweep --char A,W --touch pen-short --height-offset-mm=-1,0,1,2 --force-control on,off --out runs/sweep
    hcvae-sweep --char A,W --fault none --fault sensor-noise:0.05 --fault tilt:2 --dob on,off --out runs/faults
    hcvae-sweep --grid study.yaml --out runs/study --address ray://head:10001
    hcvae-sweep --scenario base.yaml --seed none,0,1 --out runs/seeds
    hcvae-sweep --out runs/faults --replot        # its pictures again, from its table
"""

from __future__ import annotations

import argparse
from dataclasses import fields
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, run_and_exit, run_cli

# The axes whose values may hold commas: one value per flag, the flag repeated
_ONE_VALUE_PER_FLAG = ("text", "surface", "model_dir", "fault", "base_pose", "work_piece")


def main(argv: list[str] | None = None) -> int:
    from drake_systems.scenario import Scenario
    from hcvae_common.typed import flag_names

    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--grid", type=Path, default=None, help="a YAML or JSON grid file")
    parser.add_argument(
        "--scenario",
        type=Path,
        default=None,
        metavar="FILE.yaml",
        help="the base scenario every row starts from (default: the defaults)",
    )
    parser.add_argument(
        "--scenario-text", default=None, metavar="YAML", help="base scenario fields in YAML"
    )
    axes = parser.add_argument_group(
        "axes",
        "each a comma-separated list of values (on/off for a switch; none for no "
        "value); the flags marked repeatable take one value each",
    )
    names = flag_names(Scenario)
    for field in fields(Scenario):
        if field.name not in names:
            continue
        one = field.name in _ONE_VALUE_PER_FLAG
        axes.add_argument(
            names[field.name],
            dest=field.name,
            action="append",
            default=None,
            help=("repeatable; " if one else "") + field.metadata.get("help", ""),
        )
    axes.add_argument(
        "--fault",
        action="append",
        default=None,
        metavar="NAME:VALUE",
        help="repeatable, one grid value each: none, or NAME:VALUE (several joined by +)",
    )
    parser.add_argument("--out", type=Path, required=True, help="the sweep's folder")
    parser.add_argument(
        "--replot",
        action="store_true",
        help="only draw --out's pictures again from its results.csv and grid.json",
    )
    parser.add_argument("--address", default=None, help="join this Ray cluster (default: local)")
    parser.add_argument("--cpus", type=int, default=None, help="local Ray workers (default: cores)")
    parser.add_argument(
        "--max-runs",
        type=int,
        default=None,
        help="refuse a grid of more runs than this (default: 10000)",
    )
    args = parser.parse_args(argv)
    return run_cli(lambda: run(args))


def replot(out: Path) -> None:
    from hcvae_app.sweep import Grid, plot_sweep, read_table

    table, grid_file = out / "results.csv", out / "grid.json"
    for path in (table, grid_file):
        if not path.is_file():
            raise FileNotFoundError(f"--replot: no {path.name} in {out}")
    grid = Grid.from_file(grid_file)
    for path in plot_sweep(read_table(table, grid), grid, out):
        print(f"-> {path}")


def run(args: argparse.Namespace) -> None:
    from drake_systems.scenario import Scenario
    from hcvae_app.sweep import AXES, MAX_RUNS, Grid, run_sweep

    if args.replot:
        return replot(args.out)
    from hcvae_common.typed import flag_names, load_yaml_file, load_yaml_text

    base = Scenario()
    if args.scenario is not None:
        base = load_yaml_file(Scenario, args.scenario, defaults=base)
    if args.scenario_text is not None:
        base = load_yaml_text(Scenario, args.scenario_text, defaults=base)
    data = {}
    if args.grid is not None:
        grid = Grid.from_file(args.grid, base)
        data = {a: list(v) for a, v in grid.values.items()}
    flags = {**flag_names(Scenario), "fault": "--fault"}
    for axis in AXES:
        given = getattr(args, axis, None)
        if given is None:
            continue
        if not all(isinstance(t, str) and t.strip() for t in given):  # e.g. --seed=--
            raise ValueError(f"{flags[axis]}: give a value")
        if axis in _ONE_VALUE_PER_FLAG:
            data[axis] = given
        else:
            data[axis] = [v.strip() for text in given for v in text.split(",") if v.strip()]
    if args.cpus is not None and not 1 <= args.cpus <= 1024:
        raise ValueError(f"--cpus: expected 1 to 1024 workers, got {args.cpus}")
    max_runs = MAX_RUNS if args.max_runs is None else args.max_runs
    if max_runs < 1:
        raise ValueError(f"--max-runs: expected at least 1, got {max_runs}")
    grid = Grid.from_mapping(data, base)
    varying = grid.varying()
    print(
        f"the grid: {grid.size():,} runs"
        + (f" over {', '.join(f'{a} ({len(grid.axis(a))})' for a in varying)}" if varying else ""),
        flush=True,
    )
    result = run_sweep(grid, args.out, address=args.address, num_cpus=args.cpus, max_runs=max_runs)
    failed = [r for r in result.rows if not r.get("completed")]
    print(
        f"{len(result.rows)} runs ({result.ran} run now, {result.skipped} already done) in "
        f"{result.wall_time_s / 60:.1f} min; {len(failed)} did not complete -> {args.out / 'results.csv'}"
    )
    for r in failed[:10]:
        print(f"  {r['char']} {r['touch']} {r['fault']}: {r['failure']}")


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
