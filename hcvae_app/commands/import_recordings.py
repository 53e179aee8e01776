"""Import a pen tablet's or a robot's own logs into the recording format, one recording
per input file, for training (`hcvae-train --data`).

  tablet: CSV with t, x, y, p (pressure; 0 = pen up), in device units. Written in the
          tablet's plane: x right, y up, the origin at the centre of each file's pen-down
          bounding box.
  robot:  CSV of a kinesthetic-teaching log: t [s]; x, y, z [m] (the tool tip in the
          base frame); qw, qx, qy, qz (the tool's orientation); fx, fy, fz, tx, ty, tz
          (the wrist wrench). Written in the work surface's frame, a plane fitted to the
          contact samples (z along its normal, towards the tool; fz positive pressing).

Every input is checked before anything is written; a bad one exits with status 2 and a
line naming the file, row and column. Beside the recordings, import.json keeps the
options, the tool (--tool) and each file's report (period, contact, the surface fit).

Examples:
    hcvae-import tablet pad/*.csv --out my_data/letters/A --units-per-mm 100 --flip-y
    hcvae-import tablet log.csv --out my_data/touch/pen-mine --columns t=time,p=pressure
    hcvae-import robot teach/ --out my_data/touch/wipe --tool grinder --wrench-frame tool
"""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, UsageError, run_and_exit, run_cli


def _columns(text: str) -> tuple[tuple[str, str], ...]:
    pairs = []
    for item in text.split(","):
        ours, sep, theirs = item.partition("=")
        if not sep or not ours.strip() or not theirs.strip():
            raise UsageError(f"--columns: expected ours=theirs pairs like t=T,x=X, got {item!r}")
        pairs.append((ours.strip(), theirs.strip()))
    return tuple(pairs)


def _normal(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--surface-normal: expected nx,ny,nz, got {text!r}") from None
    if len(values) != 3:
        raise UsageError(f"--surface-normal: expected 3 numbers nx,ny,nz, got {text!r}")
    return values


def _parser() -> ArgumentParser:
    """The command's arguments."""
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="source", required=True, metavar="{tablet,robot}")
    common = ArgumentParser(add_help=False)
    common.add_argument("inputs", nargs="+", help="CSV files, or folders of them")
    common.add_argument("--out", type=Path, required=True, help="folder for the recordings")
    common.add_argument("--tool", default=None, help="pen or grinder: the tool demonstrated with")
    common.add_argument(
        "--strict",
        action="store_true",
        help="refuse the whole import on the first bad file (default: import the good files "
        "and name each bad one, exit 2)",
    )
    common.add_argument(
        "--period-ms", type=float, default=None, help="written period (default: the median)"
    )
    tablet = sub.add_parser("tablet", parents=[common], help="a pen tablet's CSV")
    tablet.add_argument(
        "--columns", default="", help="rename columns: t=T,x=X,y=Y,p=P (the file's names)"
    )
    tablet.add_argument("--time-unit", default="ms", choices=("ms", "s"))
    tablet.add_argument("--units-per-mm", type=float, default=1.0, help="device units per mm")
    tablet.add_argument(
        "--newtons-per-unit",
        type=float,
        default=None,
        help="pressure to fz [N per unit] (default: the median pen-down pressure is 1 N)",
    )
    tablet.add_argument("--flip-y", action="store_true", help="the device's y points down")
    robot = sub.add_parser("robot", parents=[common], help="a robot's kinesthetic-teaching log")
    _robot_arguments(robot)
    return parser


def _robot_arguments(robot) -> None:
    """The robot importer's arguments: the wrench's frame and force, the surface, and the
    columns, topics and arm of logs that are not our CSV."""
    robot.add_argument(
        "--wrench-frame",
        default="base",
        choices=("base", "tool", "header"),
        help="the frame the wrench is expressed in; header (a ROS bag): its messages' "
        "frame_id, the pose's frame or one /tf_static fixes on the tool",
    )
    robot.add_argument(
        "--tool-frame",
        default=None,
        help="with --wrench-frame header: the tool's frame, where /tf_static places the "
        "wrench's frame in more than one way",
    )
    robot.add_argument(
        "--force-on",
        default="tool",
        choices=("tool", "surface"),
        help="whose force the log's wrench is: on the tool (from the surface, default) or on the surface",
    )
    robot.add_argument(
        "--surface-normal",
        default=None,
        help="nx,ny,nz in the base frame, towards the tool (default: fitted)",
    )
    robot.add_argument(
        "--shared-surface",
        action="store_true",
        help="all files were recorded on one work piece: fit one surface to them all",
    )
    robot.add_argument(
        "--pose-topic",
        default=None,
        help="a ROS bag's tool pose topic (geometry_msgs/PoseStamped, base frame)",
    )
    robot.add_argument(
        "--pose-column",
        default=None,
        help="a LeRobot dataset's tool pose column, FEATURE or FEATURE[A:B] (base frame)",
    )
    robot.add_argument(
        "--pose-format",
        default="xyz-quat-wxyz",
        help="its values: xyz-quat-wxyz, xyz-quat-xyzw, xyz-rotvec or xyz-rpy (default "
        "xyz-quat-wxyz)",
    )
    robot.add_argument(
        "--joint-column",
        default=None,
        help="instead of --pose-column: a LeRobot dataset's joint positions [rad], the tool "
        "pose by forward kinematics of --arm (joints named as meta/info.json names them, "
        "else in the arm's order)",
    )
    robot.add_argument(
        "--wrench-column",
        default=None,
        help="a LeRobot dataset's wrench column: fx, fy, fz [, tx, ty, tz]",
    )
    robot.add_argument(
        "--joint-topic",
        default=None,
        help="instead of --pose-topic: a ROS bag's joint states (sensor_msgs/JointState), "
        "the tool pose by forward kinematics of --arm",
    )
    robot.add_argument(
        "--arm",
        default=None,
        help="with --joint-topic: the arm's URDF or SDF (or arm6, xarm6, panda, iiwa)",
    )
    robot.add_argument(
        "--flange",
        default=None,
        help="with --joint-topic: the arm's link whose pose is the tool's (default: the "
        "chain's last link)",
    )
    robot.add_argument(
        "--wrench-topic",
        default=None,
        help="a ROS bag's wrist wrench topic (geometry_msgs/WrenchStamped)",
    )


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    return run_cli(lambda: run(args))


def run(args: argparse.Namespace) -> int:
    from hcvae.importers import RobotOptions, TabletOptions, import_files

    if args.source == "tablet":
        options = TabletOptions(
            columns=_columns(args.columns) if args.columns else (),
            time_unit=args.time_unit,
            units_per_mm=args.units_per_mm,
            newtons_per_unit=args.newtons_per_unit,
            flip_y=args.flip_y,
            period_ms=args.period_ms,
        )
        shared = False
    else:
        tool_pose = None
        joints = args.joint_topic or args.joint_column
        if joints is not None:
            flag = "--joint-topic" if args.joint_topic else "--joint-column"
            if args.arm is None:
                raise ValueError(f"{flag} needs the arm's model: --arm URDF [--flange LINK]")
            from drake_systems.station import FlangeKinematics

            tool_pose = FlangeKinematics(args.arm, args.flange)
        elif args.arm is not None or args.flange is not None:
            raise ValueError(
                "--arm and --flange give the tool pose of --joint-topic or --joint-column"
            )
        options = RobotOptions(
            wrench_frame=args.wrench_frame,
            tool_frame=args.tool_frame,
            force_on=args.force_on,
            surface_normal=_normal(args.surface_normal) if args.surface_normal else None,
            pose_topic=args.pose_topic,
            wrench_topic=args.wrench_topic,
            joint_topic=args.joint_topic,
            tool_pose=tool_pose,
            pose_column=args.pose_column,
            pose_format=args.pose_format,
            joint_column=args.joint_column,
            wrench_column=args.wrench_column,
            period_ms=args.period_ms,
        )
        shared = args.shared_surface
    summary = import_files(
        args.source,
        args.inputs,
        args.out,
        options,
        tool=args.tool,
        shared_surface=shared,
        strict=args.strict,
    )
    for name, report in summary.reports.items():
        line = f"{name}: {report['samples']} samples at {report['period_s'] * 1e3:.2f} ms"
        if "surface" in report:
            s = report["surface"]
            line += (
                f"; surface normal ({', '.join(f'{v:.3f}' for v in s['normal'])}) by {s['method']}, "
                f"residual {s['rms_m'] * 1e3:.2f} mm RMS ({s['max_m'] * 1e3:.2f} max)"
            )
            line += f"; contact force median {report['contact_force_n']['median']:.2f} N"
        else:
            line += (
                f"; pen down {report['pen_down_fraction']:.0%}, extent "
                + " x ".join(f"{v:.1f}" for v in report["extent_mm"])
                + " mm"
            )
        print(line)
        for note in report["notes"]:
            print(f"  note: {note}")
    print(f"wrote {len(summary.files)} recording(s) -> {summary.out_dir}")
    if summary.refused:
        for message in summary.refused.values():
            print(f"error: {message}", file=sys.stderr)
        return 2  # the good files are written; the refused ones named above
    return 0


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
