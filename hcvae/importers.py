"""Importers: a pen tablet's log, or a robot's own log of kinesthetic teaching, to the
recording format of `hcvae.recording` (one file per demonstration).

Both write positions and forces in a work-surface frame W (the surface is z = 0, z points
out of it towards the tool, ``fz`` is positive when pressing), resampled to a regular
period, because training needs both. What each source gives and how W is found:

- **tablet** (`import_tablet`): ``t, x, y, p`` in device units. W is the tablet's own
  plane: x to the right, y up (``flip_y`` for devices whose y points down), z out of the
  screen; its origin is the centre of the bounding box of the file's pen-down samples.
  ``p = 0`` is pen up; ``fz = p * newtons_per_unit``. A tablet measures no height, tilt
  or friction: ``z``, ``roll, pitch, yaw`` and ``fx, fy`` are written as 0.
- **robot** (`import_robot`): the tool tip and its orientation in the robot's base frame
  B and the wrist wrench. W is fitted: the contact samples' best plane, its normal
  pointing to the side the tool comes from (`fit_surface`). W's x axis is B's x axis
  projected onto the plane (B's y where x is nearly normal to it); its origin is the
  contact samples' centroid.

Every problem of an input file is a `RecordingError` naming the file, and the row (the
header is row 1) and column where there is one. `import_files` reads and checks every
input before it writes anything, then writes each recording atomically, with an
`IMPORT_RECORD` beside them: the source, the options, the tool and each file's report.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from hcvae.bags import is_bag, read_bag
from hcvae.ink import is_ink, read_ink
from hcvae.lerobot import POSE_FORMATS, is_dataset, is_episode, read_episode
from hcvae.preprocess import CONTACT_THRESHOLD_N, MIN_STROKE_S
from hcvae.recording import COLUMNS, RecordingError, save_recording
from hcvae_common.atomic import atomic_write_text
from hcvae_common.runs import true_runs

IMPORT_RECORD = "import.json"
SOURCES = ("tablet", "robot")
TABLET_COLUMNS = ("t", "x", "y", "p")
WRENCH_FRAMES = ("base", "tool", "header")  # header: a bag's own (`hcvae.bags`)
ROBOT_COLUMNS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "tx", "ty", "tz")
TIME_UNITS = {"ms": 1e-3, "s": 1.0}
QUATERNION_TOLERANCE = 1e-2  # |‖q‖ - 1| beyond this is not a rotation, but a bad column
# The mean contact force on the tool may lean this far from the surface normal (friction
# up to mu = 1); more means the wrench is read in the wrong frame.
MAX_FORCE_ANGLE_DEG = 45.0
GAP_PERIODS = 3.0  # a clock gap longer than this many periods is a pause of the device
# The F statistic over which the quadric's better fit is curvature, not chance (F(3, N)
# exceeds 10 by chance with p < 1e-5 for the hundreds of contact samples of a file).
CURVED_F = 10.0
# Contact points whose third singular value is over this share of their second, and
# their second over this share of their first, form no plane (they spread in all three
# directions: a patch of a curved piece pressed all over): the mean contact force gives
# the reference normal instead of the plane fit's, which is arbitrary there
NOT_A_PLANE = 0.5
FORCE_SMOOTHING_S = 0.05  # the contact force's moving average, as a normal's evidence
MIN_SLIDING_M_S = 1e-3  # slower, the tool is not sliding: no friction is taken out
VELOCITY_SMOOTHING_S = 0.1  # the tip's velocity's moving average, for the friction's direction
# On a curved piece the quadric's normals are used where they agree with the contact
# force's (its friction taken out) this well, or within this many times the force
# normals' own scatter about their average over FORCE_SCATTER_S
QUADRIC_AGREES_DEG = 10.0
QUADRIC_AGREES_SCATTER = 2.0
FORCE_SCATTER_S = 0.25
# The sensor's bias is estimated from this many samples off the piece at least, found by
# their force, or (a bias hiding them) by the tool this far above the pressing samples
MIN_TARE_SAMPLES = 10
TARE_SAMPLES = 5000
LIFTED_M = 0.003
# A plausible sample period and motion span: outside them the units are wrong.
PERIOD_RANGE_S = (1e-4, 0.5)
SPAN_RANGE_M = (1e-3, 1.0)


@dataclass(frozen=True)
class Imported:
    """One imported demonstration: (T, 13) `data` in `hcvae.recording.COLUMNS` order, and
    a report of what was found (period, contact, the surface fit)."""

    source: str
    data: np.ndarray
    report: dict


def _fail(path: str, message: str, row: int | None = None, column: str | None = None):
    where = path + (f": row {row}" if row is not None else "")
    where += f", column '{column}'" if column is not None else ""
    return RecordingError(f"{where}: {message}")


# ----------------------------------------------------------------------------- CSV input


def read_columns(
    path: str | os.PathLike, names: Sequence[str], rename: Mapping[str, str] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Reads the columns `names` of a CSV file (`rename` maps a name to the file's
    header), delimited by ``,`` or ``;`` (detected from the header; with ``;``, a
    decimal comma is read too). Other columns are ignored.

    Returns (data (R, len(names)), the file's row number of each row).

    Raises:
        RecordingError: unreadable or empty file, a missing column or value, a value
            that is not a number, NaN or inf.
    """
    path = str(path)
    rename = dict(rename or {})
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            text = f.read()
    except OSError as e:
        raise _fail(path, f"cannot read: {e.strerror}") from None
    except UnicodeDecodeError:
        raise _fail(path, "not a text (CSV) file") from None
    first = text.split("\n", 1)[0]
    delimiter = ";" if first.count(";") > first.count(",") else ","
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    header = next(reader, None)
    if header is None or not any(h.strip() for h in header):
        raise _fail(path, "empty file (expected a header row)")
    header = [h.strip() for h in header]
    wanted = [rename.get(n, n) for n in names]
    missing = [w for w in wanted if w not in header]
    if missing:
        raise _fail(
            path, f"missing column(s) {', '.join(missing)} (the header has: {', '.join(header)})", 1
        )
    index = [header.index(w) for w in wanted]
    rows, numbers = [], []
    for number, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        rows.append(row)
        numbers.append(number)
    if len(rows) < 2:
        raise _fail(path, "fewer than 2 samples")
    data = np.empty((len(rows), len(names)))
    for j, (name, i) in enumerate(zip(wanted, index, strict=True)):
        cells = [r[i] if i < len(r) else "" for r in rows]
        if delimiter == ";":
            cells = [c.replace(",", ".") for c in cells]
        try:
            data[:, j] = np.array(cells, dtype=float)
        except ValueError:  # find the cell, for the message
            for k, c in enumerate(cells):
                try:
                    float(c)
                except ValueError:
                    what = "missing value" if not c.strip() else f"not a number: {c.strip()!r}"
                    raise _fail(path, what, numbers[k], name) from None
        bad = np.flatnonzero(~np.isfinite(data[:, j]))
        if bad.size:
            k = int(bad[0])
            raise _fail(path, f"value is {cells[k].strip()}", numbers[k], name)
    return data, np.asarray(numbers)


def _clean_clock(path: str, t: np.ndarray, raw: np.ndarray, numbers: np.ndarray, column: str):
    """A device's clock as real ones run: samples that share a timestamp (a millisecond
    clock repeats itself) merged into their mean; a clock that runs backwards (a restart)
    refused at its row, never reordered. Returns (t, raw, numbers, the median period [s],
    what was repaired). Mixed periods and dropped samples are the resampling's
    (`_resample`)."""
    dt = np.diff(t)
    back = np.flatnonzero(dt < 0)
    if back.size:
        k = int(back[0]) + 1
        raise _fail(
            path,
            f"time does not increase ({t[k - 1]:g} then {t[k]:g}): the clock restarts or runs "
            "backwards here; split the file at this row",
            numbers[k],
            column,
        )
    repaired = {}
    same = np.flatnonzero(dt == 0)
    if same.size:
        first = np.r_[0, np.flatnonzero(dt > 0) + 1]  # the first row of each distinct time
        groups = np.cumsum(np.r_[1, dt > 0]) - 1
        counts = np.bincount(groups)
        raw = np.stack([np.bincount(groups, weights=c) / counts for c in raw.T], axis=1)
        t, numbers = t[first], np.asarray(numbers)[first]
        repaired["repeated_timestamps_merged"] = int(same.size)
    if len(t) < 2:
        raise _fail(path, "fewer than two distinct times", column=column)
    t_unique = t
    dt = np.diff(t_unique)
    period = float(np.median(dt))
    lo, hi = PERIOD_RANGE_S
    if not lo <= period <= hi:
        raise _fail(
            path,
            f"median sample period {period:g} s is implausible (expected {lo:g} to {hi:g} s): "
            "is the time unit right (--time-unit)?",
        )
    fast, slow = np.percentile(dt, [10, 90])
    if slow > 1.5 * fast:
        repaired["mixed_periods_s"] = [float(fast), float(slow)]
    return t_unique, raw, numbers, period, repaired


def _clock_notes(repaired: dict) -> list[str]:
    """The data report's lines of what `_clean_clock` repaired."""
    notes = []
    if "repeated_timestamps_merged" in repaired:
        notes.append(
            f"{repaired['repeated_timestamps_merged']} samples shared a timestamp with the one "
            "before (a coarse clock) and were merged into their mean"
        )
    if "mixed_periods_s" in repaired:
        fast, slow = (p * 1e3 for p in repaired["mixed_periods_s"])
        notes.append(f"the clock mixes steps of about {fast:.3g} and {slow:.3g} ms: resampled")
    return notes


def _resample(t: np.ndarray, values: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of (T, C) `values` at times `t` onto a grid of `period` from
    t[0]. Returns (grid, values on it, mask of grid points inside clock gaps)."""
    n = int(math.floor((t[-1] - t[0]) / period * (1 + 1e-9))) + 1
    grid = np.minimum(t[0] + np.arange(n) * period, t[-1])  # (rounding: never past the end)
    out = np.stack([np.interp(grid, t, values[:, c]) for c in range(values.shape[1])], axis=1)
    dt = np.diff(t)
    # a gap is a pause longer than a few of the slower periods: a clock that mixes 1 and
    # 5 ms steps drops no samples at its 5 ms ones
    gaps = np.flatnonzero(dt > GAP_PERIODS * np.percentile(dt, 90))
    in_gap = np.zeros(n, dtype=bool)
    for g in gaps:
        in_gap |= (grid > t[g]) & (grid < t[g + 1])
    return grid, out, in_gap


def _contact_runs(on: np.ndarray, period: float) -> list[slice]:
    """Runs of True at least MIN_STROKE_S long."""
    min_rows = max(1, int(round(MIN_STROKE_S / period)))
    return [slice(a, b) for a, b in true_runs(on) if b - a >= min_rows]


def _rows(t, pos, rpy, force_on_surface) -> np.ndarray:
    """(T, 13) recording rows; `force_on_surface` (T, 3) in W, its moment about W's origin."""
    moment = np.cross(pos, force_on_surface)
    f = force_on_surface
    return np.c_[t - t[0], pos, rpy, f[:, 0], f[:, 1], -f[:, 2], moment]


# ----------------------------------------------------------------------------- tablet


@dataclass(frozen=True)
class TabletOptions:
    """How to read a pen tablet's CSV.

    Args:
        columns: the file's names for ``t, x, y, p`` where they differ, e.g.
            (("t", "time"), ("p", "pressure")).
        time_unit: "ms" or "s".
        units_per_mm: device units per millimetre of x and y.
        newtons_per_unit: the pressure's scale to N; None scales each file so that its
            median pen-down pressure is 1 N (a pen's usual force), and says so.
        flip_y: the device's y points down.
        period_ms: the written period; None takes the file's median period.
    """

    columns: tuple[tuple[str, str], ...] = ()
    time_unit: str = "ms"
    units_per_mm: float = 1.0
    newtons_per_unit: float | None = None
    flip_y: bool = False
    period_ms: float | None = None

    def __post_init__(self):
        if self.time_unit not in TIME_UNITS:
            raise ValueError(f"unknown time unit {self.time_unit!r}; available: ms, s")
        for name, value in (("units_per_mm", self.units_per_mm), ("period_ms", self.period_ms)):
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        if self.newtons_per_unit is not None and not (
            math.isfinite(self.newtons_per_unit) and self.newtons_per_unit > 0
        ):
            raise ValueError(f"newtons_per_unit must be positive, got {self.newtons_per_unit}")
        unknown = [k for k, _ in self.columns if k not in TABLET_COLUMNS]
        if unknown:
            raise ValueError(
                f"--columns: unknown column {unknown[0]!r}; the tablet's are {', '.join(TABLET_COLUMNS)}"
            )


def import_tablet(path: str | os.PathLike, options: TabletOptions = TabletOptions()) -> Imported:
    """One tablet log to one recording (see the module's docstring for the frame)."""
    path = str(path)
    seconds, units_per_mm = TIME_UNITS[options.time_unit], options.units_per_mm
    if is_ink(path):  # InkML or SVC: its own units where it states them
        raw, numbers, stated = read_ink(path)
        seconds = stated.get("seconds_per_unit", seconds)
        units_per_mm = stated.get("units_per_mm", units_per_mm)
    else:
        raw, numbers = read_columns(path, TABLET_COLUMNS, dict(options.columns))
    t = raw[:, 0] * seconds
    names = dict(options.columns)
    t, raw, numbers, period_in, repaired = _clean_clock(path, t, raw, numbers, names.get("t", "t"))
    p = raw[:, 3]
    negative = np.flatnonzero(p < 0)
    if negative.size:
        raise _fail(
            path, f"negative pressure {p[negative[0]]:g}", numbers[negative[0]], names.get("p", "p")
        )
    down = p > 0
    if not down.any():
        raise _fail(path, "no contact: the pressure is 0 (pen up) in every sample")
    xy = raw[:, 1:3] * (1e-3 / units_per_mm)
    if options.flip_y:
        xy[:, 1] = -xy[:, 1]
    lo, hi = xy[down].min(axis=0), xy[down].max(axis=0)
    span = float(np.max(hi - lo))
    if not SPAN_RANGE_M[0] <= span <= SPAN_RANGE_M[1]:
        raise _fail(
            path,
            f"the pen-down motion spans {span * 1e3:.4g} mm at {units_per_mm:g} units "
            "per mm, which is no handwriting: pass the device's --units-per-mm",
        )
    xy -= (lo + hi) / 2
    notes = []
    if options.newtons_per_unit is None:
        scale = 1.0 / float(np.median(p[down]))
        notes.append(
            "pressure scaled so that the median pen-down pressure is 1 N "
            "(pass --newtons-per-unit for a calibrated force)"
        )
    else:
        scale = options.newtons_per_unit
    period = options.period_ms * 1e-3 if options.period_ms else period_in
    grid, values, in_gap = _resample(t, np.c_[xy, p * scale], period)
    fz = np.where(in_gap, 0.0, values[:, 2])  # no samples: the pen is away from the tablet
    # the pen is up where either neighbouring raw sample is, not half-pressed
    up = np.interp(grid, t, (~down).astype(float)) > 0
    fz[up] = 0.0
    pos = np.c_[values[:, :2], np.zeros(len(grid))]
    force = np.c_[np.zeros((len(grid), 2)), -fz]
    data = _rows(grid, pos, np.zeros((len(grid), 3)), force)
    weak = np.mean(fz[fz > 0] < CONTACT_THRESHOLD_N) if (fz > 0).any() else 0.0
    if weak > 0.05:
        notes.append(
            f"{weak:.0%} of the pen-down samples press less than the {CONTACT_THRESHOLD_N} N "
            "contact threshold, so training counts them as pen up"
        )
    report = {
        "rows": int(len(t)),
        "samples": int(len(grid)),
        "period_in_s": period_in,
        "period_s": period,
        "jitter_s": float(np.std(np.diff(t))),
        "pen_down_fraction": float(np.mean(fz > 0)),
        "newtons_per_unit": scale,
        "extent_mm": ((hi - lo) * 1e3).tolist(),
        "clock": repaired,
        "notes": notes + _clock_notes(repaired),
    }
    return Imported(source=path, data=data, report=report)


# ----------------------------------------------------------------------------- robot


@dataclass(frozen=True)
class RobotOptions:
    """How to read a robot's log of kinesthetic teaching.

    Args:
        wrench_frame: "base" or "tool": the frame the log's wrench is expressed in; for a
            bag also "header": its messages' frame_id, placed by the pose's frame and
            ``/tf_static`` (`hcvae.bags.wrench_frame_from_headers`).
        tool_frame: a bag's tool frame, where ``/tf_static`` places the wrench's frame
            in more than one way.
        force_on: "tool" (the force the surface applies on the tool, the default) or
            "surface" (the force the tool applies on the surface).
        surface_normal: the surface's normal in the base frame, pointing out of the
            surface towards the tool; None fits it (`fit_surface`).
        period_ms: the written period; None takes the file's median period.
        pose_topic, wrench_topic: a ROS bag's topics of the tool pose
            (geometry_msgs/PoseStamped, in the base frame) and the wrist wrench
            (geometry_msgs/WrenchStamped; its frame as `wrench_frame` says) (`hcvae.bags`).
        joint_topic, tool_pose: instead of `pose_topic`, a bag's joint states
            (sensor_msgs/JointState) and the forward kinematics that gives the tool pose
            in the base frame from them (`hcvae.bags.read_bag`).
        pose_column, pose_format, joint_column, wrench_column: a LeRobot dataset's
            columns of the tool pose (in `pose_format`, one of
            `hcvae.lerobot.POSE_FORMATS`) or the joint positions (with `tool_pose`), and
            of the wrench (`hcvae.lerobot`).
    """

    wrench_frame: str = "base"
    tool_frame: str | None = None
    force_on: str = "tool"
    surface_normal: tuple[float, float, float] | None = None
    period_ms: float | None = None
    pose_topic: str | None = None
    wrench_topic: str | None = None
    joint_topic: str | None = None
    tool_pose: Callable | None = field(default=None, compare=False, repr=False)
    pose_column: str | None = None
    pose_format: str = "xyz-quat-wxyz"
    joint_column: str | None = None
    wrench_column: str | None = None

    def __post_init__(self):
        for pose, joints in (("topic", "topic"), ("column", "column")):
            if getattr(self, f"joint_{joints}") and getattr(self, f"pose_{pose}"):
                raise ValueError(f"give the tool pose's {pose} or the joints' {joints}, not both")
        if (self.joint_topic or self.joint_column) and self.tool_pose is None:
            raise ValueError("joint positions need the arm's model: --arm URDF [--flange LINK]")
        if self.pose_format not in POSE_FORMATS:
            raise ValueError(
                f"unknown pose format {self.pose_format!r}; available: {', '.join(POSE_FORMATS)}"
            )
        if self.wrench_frame not in WRENCH_FRAMES:
            raise ValueError(
                f"unknown wrench frame {self.wrench_frame!r}; available: {', '.join(WRENCH_FRAMES)}"
            )
        if self.force_on not in ("tool", "surface"):
            raise ValueError(f"unknown --force-on {self.force_on!r}; available: tool, surface")
        if self.surface_normal is not None:
            n = np.asarray(self.surface_normal, dtype=float)
            if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
                raise ValueError(f"surface normal {self.surface_normal} is not a direction")
        if self.period_ms is not None and not (
            math.isfinite(self.period_ms) and self.period_ms > 0
        ):
            raise ValueError(f"period_ms must be positive, got {self.period_ms}")


@dataclass(frozen=True)
class SurfaceFit:
    """The work surface found in a robot log.

    Attributes:
        origin: W's origin in the base frame [m], the contact samples' centroid.
        rotation: R_BW (3, 3), columns W's x, y, z (the normal) in the base frame.
        method: "plane fit", "plane fit + force" (the contact points lie along a line,
            which does not fix the plane about it: the mean contact force does) or
            "given".
        rms_m, max_m: the contact samples' distance from the plane.
        quadric_rms_m: their distance from the best quadric surface.
        radius_m: the quadric's smallest radius of curvature (inf for a plane).
        force_angle_deg: the angle between the mean contact force on the tool and the
            normal.
        normal_uncertainty_deg: the plane fit's standard error of the normal's tilt, from
            the residual and the points' spread (None where the force fixed it).
        curvature_f: the F statistic of the quadric against the plane (3 more
            parameters): how much better than chance the curved surface fits.
        quadric: the quadric's coefficients (a, b, c, d, e, f) of its height
            a u^2 + b u v + c v^2 + d u + e v + f along the normal, in W.
    """

    origin: np.ndarray
    rotation: np.ndarray
    method: str
    rms_m: float
    max_m: float
    quadric_rms_m: float
    radius_m: float
    force_angle_deg: float
    normal_uncertainty_deg: float | None = None
    curvature_f: float = 0.0
    quadric: tuple[float, ...] = (0.0,) * 6

    @property
    def normal(self) -> np.ndarray:
        return self.rotation[:, 2]

    @property
    def looks_curved(self) -> bool:
        """The quadric fits far better than chance would make it (F > `CURVED_F`): a
        curved surface rather than noise about a flat one."""
        return self.rms_m > 5e-5 and self.curvature_f > CURVED_F

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(origin=self.origin.tolist(), rotation=self.rotation.tolist())
        d["quadric"] = list(self.quadric)
        d["normal"] = self.normal.tolist()
        d["radius_m"] = None if not math.isfinite(self.radius_m) else self.radius_m
        d["looks_curved"] = self.looks_curved
        return d


def _frame_about(normal: np.ndarray) -> np.ndarray:
    """R_BW with z = normal and x = the base x projected on the plane (base y where x is
    nearly normal to it)."""
    z = normal / np.linalg.norm(normal)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.c_[x, np.cross(z, x), z]


def fit_surface(
    contact_points: np.ndarray,
    contact_forces: np.ndarray,
    free_points: np.ndarray,
    normal: np.ndarray | None = None,
) -> SurfaceFit:
    """The work surface through (K, 3) contact points (base frame).

    The plane is the least-squares one (SVD). Its normal points to the side of the mean
    free (out-of-contact) point, where the tool approaches from, or, with none, along the
    mean force on the tool. Where the points lie along a line (the second singular value
    under 3x the third, e.g. one straight stroke), the plane's rotation about that line
    is taken from the mean contact force on the tool instead, whose component along the
    line (friction) is removed. Where they form no plane (they spread in all three
    directions, `NOT_A_PLANE`: a curved piece pressed all over), the mean contact force
    gives the normal ("force").
    """
    centroid = contact_points.mean(axis=0)
    centred = contact_points - centroid
    f_mean = contact_forces.mean(axis=0)
    spread = None
    if normal is not None:
        n, method = np.asarray(normal, float) / np.linalg.norm(normal), "given"
    else:
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        n, method, spread = vt[2], "plane fit", float(s[1])
        spread_3d = s[2] > NOT_A_PLANE * s[1] and s[1] > NOT_A_PLANE * s[0]
        if spread_3d and np.linalg.norm(f_mean) > 1e-9:
            n, method, spread = f_mean / np.linalg.norm(f_mean), "force", None
        elif s[1] < 3.0 * s[2]:
            spread = None
            along = vt[0]
            across_force = f_mean - (f_mean @ along) * along
            if np.linalg.norm(across_force) > 1e-9:
                n, method = across_force / np.linalg.norm(across_force), "plane fit + force"
        # the force on the tool points out of the piece: the normal "force" has its side
        if method == "force":
            side = 1.0
        else:
            side = (free_points.mean(axis=0) - centroid) @ n if len(free_points) else f_mean @ n
        if side < 0:
            n = -n
    rotation = _frame_about(n)
    local = centred @ rotation
    h = local[:, 2]
    u, v = local[:, 0], local[:, 1]
    design = np.c_[u * u, u * v, v * v, u, v, np.ones_like(u)]
    coef, *_ = np.linalg.lstsq(design, h, rcond=None)
    hessian = np.array([[2 * coef[0], coef[1]], [coef[1], 2 * coef[2]]])
    k = float(np.max(np.abs(np.linalg.eigvalsh(hessian))))
    cos = float(f_mean @ n / max(np.linalg.norm(f_mean), 1e-12))
    rms = float(np.sqrt(np.mean(h * h)))
    rss_plane, rss_quadric = float(h @ h), float(np.sum((h - design @ coef) ** 2))
    dof = max(1, len(h) - 6)
    f_stat = ((rss_plane - rss_quadric) / 3) / max(rss_quadric / dof, 1e-30)
    return SurfaceFit(
        origin=centroid,
        rotation=rotation,
        method=method,
        rms_m=rms,
        max_m=float(np.max(np.abs(h))),
        quadric_rms_m=float(np.sqrt(np.mean((h - design @ coef) ** 2))),
        radius_m=1.0 / k if k > 1e-9 else math.inf,
        force_angle_deg=math.degrees(math.acos(max(-1.0, min(1.0, cos)))),
        normal_uncertainty_deg=None if spread is None else math.degrees(rms / spread),
        curvature_f=float(f_stat),
        quadric=tuple(float(c) for c in coef),
    )


@dataclass(frozen=True)
class RobotSamples:
    """A robot log read and checked, in the base frame B, before the surface is known.

    Attributes:
        t: (T,) times; p_B: (T, 3) tip positions; R_BT: the tool orientations;
        f_tool: (T, 3) the force on the tool in B; contact: (T,) contact samples;
        free: (T,) samples clearly out of contact; threshold: the contact force.
    """

    source: str
    t: np.ndarray
    period: float
    p_B: np.ndarray
    R_BT: Rotation
    f_tool: np.ndarray
    contact: np.ndarray
    free: np.ndarray
    threshold: float
    clock: dict = field(default_factory=dict)  # what `_clean_clock` repaired
    tare: dict | None = None  # the sensor's bias, estimated off the piece (`read_robot_log`)
    frames: dict = field(default_factory=dict)  # a bag's frames, as its headers give them


def _log_rows(path: str, options: RobotOptions):
    """A robot log's rows of `ROBOT_COLUMNS`, their row numbers, the wrench's frame and
    what a bag's headers said of its frames: from a bag, a LeRobot episode or a CSV."""
    if is_bag(path):
        if not ((options.pose_topic or options.joint_topic) and options.wrench_topic):
            raise RecordingError(
                f"{path}: a bag needs --pose-topic (or --joint-topic) and --wrench-topic"
            )
        _, raw, numbers, frames = read_bag(
            path,
            pose_topic=options.pose_topic,
            wrench_topic=options.wrench_topic,
            joint_topic=options.joint_topic,
            tool_pose=options.tool_pose,
            wrench_frame=options.wrench_frame,
            tool_frame=options.tool_frame,
        )
        return raw, numbers, frames.get("wrench_frame", options.wrench_frame), frames
    if is_episode(path):
        if not ((options.pose_column or options.joint_column) and options.wrench_column):
            raise RecordingError(
                f"{path}: a LeRobot dataset needs --pose-column (or --joint-column) and "
                "--wrench-column"
            )
        raw, frame_index = read_episode(
            path,
            wrench_column=options.wrench_column,
            pose_column=options.pose_column,
            pose_format=options.pose_format,
            joint_column=options.joint_column,
            tool_pose=options.tool_pose,
        )
        numbers = frame_index + 1  # a frame is named by its frame_index, from 1 as rows are
    else:
        raw, numbers = read_columns(path, ROBOT_COLUMNS)
    return raw, numbers, options.wrench_frame, {}


def read_robot_log(path: str | os.PathLike, options: RobotOptions = RobotOptions()) -> RobotSamples:
    """Reads and checks one robot log, and finds its contact samples: where the force
    on the tool is at least max(`CONTACT_THRESHOLD_N`, 10 % of its 99th percentile) for
    `MIN_STROKE_S` or longer (a robot presses with several N, and its sensor's noise
    is larger than a pen's)."""
    path = str(path)
    raw, numbers, wrench_frame, frames = _log_rows(path, options)
    if wrench_frame == "header":
        raise RecordingError(f"{path}: --wrench-frame header is a ROS bag's; give base or tool")
    col = {c: i for i, c in enumerate(ROBOT_COLUMNS)}
    t = raw[:, col["t"]]
    t, raw, numbers, period, repaired = _clean_clock(path, t, raw, numbers, "t")
    q = raw[:, [col["qw"], col["qx"], col["qy"], col["qz"]]]
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_TOLERANCE)
    if bad.size:
        k = int(bad[0])
        raise _fail(
            path,
            f"the quaternion (qw, qx, qy, qz) has norm {norms[k]:.4g}, not 1",
            numbers[k],
            "qw",
        )
    R_BT = Rotation.from_quat(q[:, [1, 2, 3, 0]] / norms[:, None])  # scipy: scalar last
    f = raw[:, [col["fx"], col["fy"], col["fz"]]]
    f_B = R_BT.apply(f) if wrench_frame == "tool" else f
    f_tool = f_B if options.force_on == "tool" else -f_B
    f_tool, tare = _tared(f_tool, R_BT, raw[:, [col["x"], col["y"], col["z"]]], period)
    magnitude = np.linalg.norm(f_tool, axis=1)
    threshold = _contact_threshold(magnitude)
    runs = _contact_runs(magnitude >= threshold, period)
    if not runs:
        raise _fail(
            path, f"no contact: the force never stays over {threshold:.3g} N for {MIN_STROKE_S} s"
        )
    contact = np.zeros(len(t), dtype=bool)
    for r in runs:
        contact[r] = True
    return RobotSamples(
        source=path,
        t=t,
        period=period,
        p_B=raw[:, [col["x"], col["y"], col["z"]]],
        R_BT=R_BT,
        f_tool=f_tool,
        contact=contact,
        free=magnitude < 0.5 * threshold,
        threshold=threshold,
        clock=repaired,
        tare=tare,
        frames=frames,
    )


def _tared(f_tool: np.ndarray, R_BT: Rotation, p_B: np.ndarray, period: float):
    """The force on the tool with the sensor's bias taken out, and the bias's report
    (None where too few samples are off the piece to tell it)."""
    # the sensor's bias (its reading with nothing touching the tool), a constant in its own
    # frame: the median of the samples clearly off the piece, taken out
    _, free = _contact_and_free(f_tool, period)
    if free.sum() < MIN_TARE_SAMPLES:  # a bias over half the contact force hides them
        free = _lifted(p_B, f_tool)
    tare = None
    if free.sum() >= MIN_TARE_SAMPLES:
        # the median of at most TARE_SAMPLES of them, evenly spaced: a long log's million
        # samples tell the bias no better, at a second's rotations
        some = np.flatnonzero(free)
        some = some[:: max(1, len(some) // TARE_SAMPLES)]
        bias_T = np.median(R_BT[some].inv().apply(f_tool[some]), axis=0)
        f_tool = f_tool - R_BT.apply(bias_T)
        tare = {
            "bias_n": bias_T.tolist(),
            "frame": "tool",
            "magnitude_n": float(np.linalg.norm(bias_T)),
            "samples": int(len(some)),
        }
    return f_tool, tare


def _lifted(p_B: np.ndarray, f_tool: np.ndarray) -> np.ndarray:
    """The samples clearly off the piece by where the tool is: over `LIFTED_M` above the
    samples pressing hardest (the strongest third of the force), along their mean force
    direction (out of the piece). For a sensor whose bias hides the samples off the
    piece among the contact ones."""
    magnitude = np.linalg.norm(f_tool, axis=1)
    pressing = magnitude >= np.percentile(magnitude, 67)
    up = f_tool[pressing].mean(axis=0)
    up /= max(float(np.linalg.norm(up)), 1e-12)
    height = p_B @ up
    return height > np.median(height[pressing]) + LIFTED_M


def _contact_threshold(magnitude: np.ndarray) -> float:
    """The contact force of a log: max(`CONTACT_THRESHOLD_N`, 10 % of its 99th percentile)."""
    return max(CONTACT_THRESHOLD_N, 0.1 * float(np.percentile(magnitude, 99)))


def _contact_and_free(f_tool: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """The contact samples (runs over the contact force) and those clearly off the
    piece (under half of it)."""
    magnitude = np.linalg.norm(f_tool, axis=1)
    threshold = _contact_threshold(magnitude)
    contact = np.zeros(len(magnitude), dtype=bool)
    for r in _contact_runs(magnitude >= threshold, period):
        contact[r] = True
    return contact, magnitude < 0.5 * threshold


def fit_robot_surface(
    samples: Sequence[RobotSamples], options: RobotOptions = RobotOptions()
) -> SurfaceFit:
    """The surface of the contact samples of one or more logs (`fit_surface`).

    Raises:
        RecordingError: the force on the tool points into the fitted surface (a wrong
            ``force_on`` or ``wrench_frame``).
    """
    fit = fit_surface(
        np.concatenate([s.p_B[s.contact] for s in samples]),
        np.concatenate([s.f_tool[s.contact] for s in samples]),
        np.concatenate([s.p_B[s.free] for s in samples]),
        None if options.surface_normal is None else np.asarray(options.surface_normal, float),
    )
    names = ", ".join(s.source for s in samples)
    if fit.method != "given" and fit.force_angle_deg > 90.0:
        raise RecordingError(
            f"{names}: the contact force on the tool points into the surface "
            f"({fit.force_angle_deg:.0f} deg from its normal): check --force-on and --wrench-frame"
        )
    if fit.method == "plane fit" and fit.force_angle_deg > MAX_FORCE_ANGLE_DEG:
        raise RecordingError(
            f"{names}: the mean contact force is {fit.force_angle_deg:.0f} deg from the fitted "
            f"surface's normal, which would take a friction coefficient over "
            f"{math.tan(math.radians(fit.force_angle_deg)):.1f}: check --wrench-frame "
            "(or give --surface-normal)"
        )
    return fit


def robot_recording(
    samples: RobotSamples, fit: SurfaceFit, options: RobotOptions = RobotOptions()
) -> Imported:
    """One robot log's recording in the surface frame W of `fit`, resampled; on a
    curved piece, in the local surface's frame at each sample (`local_surface`)."""
    R_BW = fit.rotation
    p_W = (samples.p_B - fit.origin) @ R_BW
    f_W = samples.f_tool @ R_BW  # on the tool, in W
    R_WT = Rotation.from_matrix(R_BW.T) * samples.R_BT
    local = None
    if fit.looks_curved and fit.method != "given":
        local = local_surface(samples, fit, p_W, f_W, R_WT)
        p_W, f_W, R_WT = local.p, local.f, local.R_LT
    t = samples.t
    period = options.period_ms * 1e-3 if options.period_ms else samples.period
    grid, values, in_gap = _resample(t, np.c_[p_W, f_W], period)
    rpy = Slerp(t, R_WT)(grid).as_euler("XYZ")  # intrinsic X-Y-Z, as the format says
    data = _rows(grid, values[:, :3], rpy, -values[:, 3:])
    notes = []
    if fit.looks_curved and local is None:
        notes.append(
            f"the work piece looks curved: the contact points are {fit.rms_m * 1e3:.2f} mm RMS "
            f"from the plane, {fit.quadric_rms_m * 1e3:.2f} mm from a curved surface of radius "
            f"about {fit.radius_m * 1e3:.0f} mm; positions and fz are written in the given "
            "plane's frame, which is only an approximation there"
        )
    elif local is not None:
        notes.append(
            f"the work piece is curved (radius about {fit.radius_m * 1e3:.0f} mm): positions "
            f"are written along its surface and fz along its normal at each sample; the "
            f"normals are the {local.normal_from}"
        )
    if fit.force_angle_deg > 30.0 and local is None:
        notes.append(
            f"the mean contact force is {fit.force_angle_deg:.0f} deg from the surface normal "
            "(strong friction, or a wrong --wrench-frame)"
        )
    if fit.normal_uncertainty_deg is not None and fit.normal_uncertainty_deg > 0.5:
        notes.append(
            f"the contact points fix the surface's normal only to about "
            f"{fit.normal_uncertainty_deg:.1f} deg (noise against their spread): "
            "consider --shared-surface or --surface-normal"
        )
    if samples.tare is not None and samples.tare["magnitude_n"] > 0.5 * samples.threshold:
        notes.append(
            f"the sensor read {samples.tare['magnitude_n']:.2f} N off the piece: taken as its "
            "bias and removed"
        )
    if in_gap.any():
        notes.append(f"{int(in_gap.sum())} samples interpolated across clock gaps")
    fz = data[:, COLUMNS.index("fz")]
    pressing = fz >= samples.threshold
    report = {
        "rows": int(len(t)),
        "samples": int(len(grid)),
        "period_in_s": samples.period,
        "period_s": period,
        "jitter_s": float(np.std(np.diff(t))),
        "contact_threshold_n": samples.threshold,
        "contact_fraction": float(np.mean(pressing)),
        "contact_force_n": {
            "median": float(np.median(fz[pressing])) if pressing.any() else 0.0,
            "max": float(np.max(fz)),
        },
        "surface": fit.to_dict(),
        "normal": local.report() if local is not None else {"from": _normal_evidence(fit)},
        "tare": samples.tare,
        "frames": samples.frames,
        "clock": samples.clock,
        "notes": notes + _clock_notes(samples.clock),
    }
    return Imported(source=samples.source, data=data, report=report)


def _normal_evidence(fit: SurfaceFit) -> str:
    """Which evidence gave a single plane's normal, in words."""
    return {
        "given": "given (--surface-normal)",
        "plane fit": "the plane fitted to the contact points",
        "plane fit + force": "the plane fitted to the contact points, turned about their "
        "line by the mean contact force",
        "force": "the mean contact force (the contact points form no plane)",
    }[fit.method]


@dataclass(frozen=True)
class LocalSurface:
    """A robot log on a curved piece in the local surface frame L at each sample: its
    normal, and tangents from W's x and y (`local_surface`).

    Attributes:
        p: (T, 3) positions: u, v along the surface (unrolled from the steps between
            samples), the height along the normal.
        f: (T, 3) the force on the tool in L.
        R_LT: the tool's orientations in L.
        normal_from: the evidence the normals came from.
        agreement_deg: the median angle, over the contact samples, between the normals
            and each other evidence (the smoothed contact force, the tool's axis).
    """

    p: np.ndarray
    f: np.ndarray
    R_LT: Rotation
    normal_from: str
    agreement_deg: dict

    def report(self) -> dict:
        return {"from": self.normal_from, "agreement_deg": self.agreement_deg}


def _angles_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.einsum("ij,ij->i", a, b) / (
        np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + 1e-12
    )
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _quadric_normal_spread_deg(fit: SurfaceFit, local: np.ndarray) -> np.ndarray:
    """(K,) the standard error [deg] of the fitted quadric's normal at the contact points
    `local` (K, 3) in W, from the least-squares covariance of its coefficients: a few
    noisy strokes fix the surface's height along them but leave its slope across them
    free."""
    u, v, h = local.T
    design = np.c_[u * u, u * v, v * v, u, v, np.ones_like(u)]
    dof = max(1, len(h) - 6)
    sigma2 = fit.quadric_rms_m**2 * len(h) / dof
    cov = sigma2 * np.linalg.pinv(design.T @ design)
    zeros, ones = np.zeros_like(u), np.ones_like(u)
    du = np.c_[2 * u, v, zeros, ones, zeros, zeros]  # d height / d u, per coefficient
    dv = np.c_[zeros, u, 2 * v, zeros, ones, zeros]
    var = np.einsum("ki,ij,kj->k", du, cov, du) + np.einsum("ki,ij,kj->k", dv, cov, dv)
    return np.degrees(np.sqrt(var))


def _smoothed(x: np.ndarray, period: float, seconds: float = FORCE_SMOOTHING_S) -> np.ndarray:
    """(T, C) `x` averaged over `seconds` (at least one sample)."""
    width = max(1, int(round(seconds / period)))
    kernel = np.ones(width) / width
    return np.stack([np.convolve(x[:, k], kernel, mode="same") for k in range(x.shape[1])], 1)


def force_normals(samples: RobotSamples, p_W: np.ndarray, f_W: np.ndarray) -> np.ndarray:
    """(T, 3) the surface normal at each sample from the contact force on the tool: its
    direction (smoothed over `FORCE_SMOOTHING_S`) with its component along the tip's
    velocity (smoothed over `VELOCITY_SMOOTHING_S`) taken out: the friction, which
    opposes the sliding; what is left is the normal force. Held from the nearest contact
    sample out of contact."""
    velocity = _smoothed(np.gradient(p_W, samples.t, axis=0), samples.period, VELOCITY_SMOOTHING_S)
    speed = np.linalg.norm(velocity, axis=1, keepdims=True)
    along = np.where(speed > MIN_SLIDING_M_S, velocity / np.maximum(speed, 1e-12), 0.0)
    f = _smoothed(f_W, samples.period)
    normal = f - np.einsum("ki,ki->k", f, along)[:, None] * along
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    on = np.flatnonzero(samples.contact)
    return normal[on[np.clip(np.searchsorted(on, np.arange(len(normal))), 0, len(on) - 1)]]


def local_surface(samples: RobotSamples, fit: SurfaceFit, p_W, f_W, R_WT) -> LocalSurface:
    """The samples (in W: positions `p_W`, forces on the tool `f_W`, orientations
    `R_WT`) in the local surface frame at each sample, on a piece the quadric of `fit`
    describes better than its plane (`SurfaceFit.looks_curved`).

    The normal at each sample, from the evidence that holds:
    - the fitted quadric's at its (u, v), where it agrees with the contact force's
      direction with the friction taken out (`force_normals`): their median angle within
      `QUADRIC_AGREES_DEG`, or within `QUADRIC_AGREES_SCATTER` times the force normals'
      own scatter (about their average over `FORCE_SCATTER_S`), which noisy positions
      make wide through the velocity;
    - that force's direction where the quadric disagrees beyond that: no quadric
      describes the piece (a rim wrapped far around), or the contact points leave it
      free (a ring of wiping passes through many quadrics).

    On the quadric, each sample is moved onto it along the normal, so that a lifted
    tool's travel is not stretched by its height, and the height is the distance from
    it. u and v are the steps between samples along the tangents there, summed from the
    first: a stroke keeps its length along the surface (a cylinder's unrolled picture).
    fz is the force along the normal. The report gives the quadric normals' standard
    error and the median angles between the normal taken and each evidence (the
    quadric's, the force's, the tool's axis)."""
    contact = samples.contact
    spread = float(np.median(_quadric_normal_spread_deg(fit, p_W[contact])))
    u, v, w = p_W.T
    a, b, c, d, e, f0 = fit.quadric
    quadric = np.c_[-(2 * a * u + b * v + d), -(b * u + 2 * c * v + e), np.ones_like(u)]
    quadric /= np.linalg.norm(quadric, axis=1, keepdims=True)
    force = force_normals(samples, p_W, f_W)
    apart = float(np.median(_angles_deg(quadric[contact], force[contact])))
    own = _smoothed(force, samples.period, FORCE_SCATTER_S)
    scatter = float(np.median(_angles_deg(force[contact], own[contact])))
    if apart <= max(QUADRIC_AGREES_DEG, QUADRIC_AGREES_SCATTER * scatter):
        n = quadric
        height = (w - (a * u * u + b * u * v + c * v * v + d * u + e * v + f0)) * n[:, 2]
        on_surface = p_W - height[:, None] * n
        normal_from = f"quadric fitted to the contact points ({fit.quadric_rms_m * 1e3:.2f} mm RMS)"
    else:
        n, height, on_surface = force, w, p_W
        why = f"the quadric's normals are {apart:.0f} deg from it: no quadric describes the piece"
        normal_from = f"contact force with the friction taken out ({why})"
    t1 = np.array([1.0, 0.0, 0.0]) - n[:, 0:1] * n  # W's x on the tangent plane
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    R_WL = np.stack([t1, t2, n], axis=2)  # columns: the tangents and the normal
    step = np.diff(on_surface, axis=0)
    mid = 0.5 * (R_WL[1:] + R_WL[:-1])
    du = np.einsum("ki,ki->k", step, mid[:, :, 0])
    dv = np.einsum("ki,ki->k", step, mid[:, :, 1])
    start = on_surface[0, :2]
    p_L = np.c_[start[0] + np.r_[0.0, np.cumsum(du)], start[1] + np.r_[0.0, np.cumsum(dv)], height]
    f_L = np.einsum("kji,kj->ki", R_WL, f_W)
    R_LT = Rotation.from_matrix(np.transpose(R_WL, (0, 2, 1))) * R_WT
    axis = R_WT.apply([0.0, 0.0, 1.0])[contact]
    agreement = {
        "quadric_standard_error": spread,
        "force_scatter": scatter,
        "quadric": float(np.median(_angles_deg(n[contact], quadric[contact]))),
        "contact_force": float(np.median(_angles_deg(n[contact], force[contact]))),
        "tool_axis": float(
            np.median(np.minimum(_angles_deg(n[contact], axis), _angles_deg(n[contact], -axis)))
        ),
    }
    return LocalSurface(p_L, f_L, R_LT, normal_from, agreement)


def import_robot(path: str | os.PathLike, options: RobotOptions = RobotOptions()) -> Imported:
    """One robot log to one recording, in the frame of the surface fitted to it."""
    samples = read_robot_log(path, options)
    return robot_recording(samples, fit_robot_surface([samples], options), options)


# ----------------------------------------------------------------------------- folders


def _options_record(options) -> dict:
    """The import's options as its record keeps them: a forward kinematics as what it
    says of itself (its ``summary()``: the arm and the flange)."""
    out = {}
    for f in fields(options):
        value = getattr(options, f.name)
        if callable(value):
            value = value.summary() if hasattr(value, "summary") else repr(value)
        out[f.name] = value
    return out


def read_import_record(folder: str | os.PathLike) -> dict:
    """The `IMPORT_RECORD` of a folder of recordings, or {} where there is none."""
    path = Path(folder) / IMPORT_RECORD
    if not path.is_file():
        return {}
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise RecordingError(f"{path}: unreadable import record ({e})") from None
    return record if isinstance(record, dict) else {}


def input_files(inputs: Sequence[str | os.PathLike]) -> list[Path]:
    """The files named: a CSV, an ink file (InkML, SVC), a ROS bag (a ROS 2 bag's folder,
    a ``.bag`` or ``.mcap``), a LeRobot dataset's folder standing for its episodes (or
    one of them, ``DATASET/episode_000003``), a folder standing for its CSV and ink
    files."""
    from hcvae.lerobot import episodes

    files: list[Path] = []
    for item in inputs:
        p = Path(item)
        if is_bag(p) or is_episode(p):
            files.append(p)
        elif is_dataset(p):
            files += episodes(p)
        elif p.is_dir():
            found = sorted(f for s in ("*.csv", "*.inkml", "*.svc") for f in p.glob(s))
            if not found:
                raise RecordingError(f"{p}: no .csv, .inkml or .svc files in this folder")
            files += found
        elif p.is_file():
            files.append(p)
        else:
            raise RecordingError(f"{p}: no such file or folder")
    stems = [f.stem for f in files]
    twice = sorted({s for s in stems if stems.count(s) > 1})
    if twice:
        raise RecordingError(f"two input files are both named {twice[0]}.csv; rename one")
    return files


@dataclass(frozen=True)
class ImportSummary:
    out_dir: Path
    files: list[Path] = field(default_factory=list)
    reports: dict = field(default_factory=dict)
    refused: dict = field(default_factory=dict)  # file name -> the one line why


def import_files(
    source: str,
    inputs: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike,
    options: TabletOptions | RobotOptions | None = None,
    *,
    tool: str | None = None,
    shared_surface: bool = False,
    strict: bool = False,
) -> ImportSummary:
    """Imports every input file of `source` ("tablet" or "robot") into `out_dir`.

    Every file is read and checked first, and gets its own verdict: a file that cannot be
    imported is named with its reason in ``refused`` and written nowhere, the others are
    imported (`strict`: the first bad file refuses the whole import). Only then is
    anything written, each recording atomically (`save_recording`), and then
    `IMPORT_RECORD`, which keeps the tool (for a touch's checkpoint, see
    `hcvae.pipeline.touch_tool`) and each file's report.

    Raises:
        RecordingError: a bad file where `strict`, or where no file could be imported.
    """
    if source not in SOURCES:
        raise ValueError(f"unknown source {source!r}; available: {', '.join(SOURCES)}")
    if tool is not None:
        from hcvae.tool import check_tool

        check_tool(tool)
    if options is None:
        options = TabletOptions() if source == "tablet" else RobotOptions()
    files = input_files(inputs)
    refused: dict[str, str] = {}

    def each(function, items):
        done = []
        for item in items:
            try:
                done.append(function(item))
            except RecordingError as e:
                if strict:
                    raise
                refused[Path(getattr(item, "source", item)).name] = str(e)
        return done

    if source == "tablet":
        imported = each(lambda f: import_tablet(f, options), files)
    else:
        samples = each(lambda f: read_robot_log(f, options), files)
        if shared_surface and samples:
            fit = fit_robot_surface(samples, options)
            imported = [robot_recording(s, fit, options) for s in samples]
        else:
            imported = each(
                lambda s: robot_recording(s, fit_robot_surface([s], options), options), samples
            )
    if not imported:
        raise RecordingError(next(iter(refused.values())))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for item in imported:
        target = out / f"{Path(item.source).stem}.csv"
        save_recording(target, item.data)
        written.append(target)
    reports = {Path(i.source).name: i.report for i in imported}
    previous = read_import_record(out)
    record = {
        "source": source,
        "options": _options_record(options),
        "shared_surface": shared_surface,
        "tool": tool if tool is not None else previous.get("tool"),
        "files": {**previous.get("files", {}), **reports},
    }
    atomic_write_text(out / IMPORT_RECORD, json.dumps(record, indent=2) + "\n")
    return ImportSummary(out_dir=out, files=written, reports=reports, refused=refused)
