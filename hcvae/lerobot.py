"""Robot demonstrations from a local LeRobot dataset, read with pyarrow.

A LeRobot dataset is a folder with ``meta/info.json`` and its frames in parquet files
under ``data/``: one file per episode (``data/chunk-000/episode_000000.parquet``, the v2
layout) or several episodes a file (``data/chunk-000/file-000.parquet``, v3). Each frame
has a ``timestamp`` [s] within its episode, its ``episode_index`` and ``frame_index``,
and the dataset's features, each a list of numbers (``observation.state``, ...).

The user names the columns: the tool pose (``--pose-column``, in the format
``--pose-format`` names) or the joint positions (``--joint-column``, with the arm's model
for the forward kinematics), and the wrench (``--wrench-column``: fx, fy, fz and
optionally the torques). A column is a feature's name with an optional slice of its
values, ``observation.state[0:7]``. Each episode is one recording, named
``episode_000003``; the dataset folder stands for all of them, ``DATASET/episode_000003``
for one. The result is the robot log's columns (`ROBOT_COLUMNS` of `hcvae.importers`),
which the robot importer then treats as it treats a CSV log.
"""

from __future__ import annotations

import functools
import json
import os
import re
from pathlib import Path

import numpy as np

from hcvae.recording import RecordingError

POSE_FORMATS = ("xyz-quat-wxyz", "xyz-quat-xyzw", "xyz-rotvec", "xyz-rpy")
_EPISODE = re.compile(r"episode_(\d+)$")
_COLUMN = re.compile(r"^(?P<name>[^\[\]]+?)(\[(?P<a>\d*):(?P<b>\d*)\])?$")


def is_dataset(path: str | os.PathLike) -> bool:
    """A LeRobot dataset's folder: it holds ``meta/info.json``."""
    return (Path(path) / "meta" / "info.json").is_file()


def is_episode(path: str | os.PathLike) -> bool:
    """``DATASET/episode_000003``: one episode of a LeRobot dataset."""
    p = Path(path)
    return bool(_EPISODE.match(p.name)) and is_dataset(p.parent)


def episodes(dataset: str | os.PathLike) -> list[Path]:
    """``DATASET/episode_NNNNNN`` for each episode of the dataset, in order."""
    index = _read(Path(dataset), ("episode_index",))["episode_index"]
    return [Path(dataset) / f"episode_{int(k):06d}" for k in np.unique(index)]


def parse_column(spec: str) -> tuple[str, slice]:
    """A column spec, ``feature`` or ``feature[a:b]``: its feature and slice.

    Raises:
        ValueError: a spec that is neither.
    """
    m = _COLUMN.match(spec.strip())
    if not m:
        raise ValueError(f"column {spec!r}: expected FEATURE or FEATURE[A:B]")
    a, b = m.group("a"), m.group("b")
    return m.group("name"), slice(int(a) if a else None, int(b) if b else None)


def read_episode(
    path: str | os.PathLike,
    *,
    wrench_column: str,
    pose_column: str | None = None,
    pose_format: str = "xyz-quat-wxyz",
    joint_column: str | None = None,
    tool_pose=None,
) -> tuple[np.ndarray, np.ndarray]:
    """One episode (``DATASET/episode_NNNNNN``) as robot log rows: ((T, 14) rows of t,
    x, y, z, qw, qx, qy, qz, fx, fy, fz, tx, ty, tz, (T,) the frame indices), its frames
    in their order.

    The pose is `pose_column`'s, in `pose_format`, or `tool_pose` (joint names, (T, n)
    positions) -> (T, 7) of `joint_column`'s joint positions; the joint names are the
    feature's ``names`` in ``meta/info.json`` where it gives them.

    Raises:
        RecordingError: a missing column or one of the wrong width, an unknown format,
            naming the dataset and the column.
    """
    path = Path(path)
    root = path.parent
    index = int(_EPISODE.match(path.name).group(1))
    specs = {"wrench": wrench_column, "pose": pose_column, "joints": joint_column}
    parsed = {k: parse_column(v) for k, v in specs.items() if v is not None}
    names = tuple(
        sorted({"timestamp", "episode_index", "frame_index", *(f for f, _ in parsed.values())})
    )
    frames = _read(root, names)
    on = frames["episode_index"] == index
    if not on.any():
        raise RecordingError(f"{root}: no episode {index}")
    order = np.argsort(frames["frame_index"][on], kind="stable")

    def values(key: str) -> np.ndarray:
        feature, cut = parsed[key]
        return frames[feature][on][order][:, cut]

    t = frames["timestamp"][on][order].astype(float)
    wrench = values("wrench")
    if wrench.shape[1] not in (3, 6):
        raise RecordingError(
            f"{root}: --wrench-column {wrench_column} has {wrench.shape[1]} values a frame; "
            "a wrench is fx, fy, fz and optionally tx, ty, tz"
        )
    if wrench.shape[1] == 3:
        wrench = np.c_[wrench, np.zeros_like(wrench)]
    if joint_column is not None:
        q = values("joints")
        joint_names = _feature_names(root, parsed["joints"])
        if joint_names is None:
            joint_names = tuple(getattr(tool_pose, "joints", ()))
        if len(joint_names) != q.shape[1]:
            raise RecordingError(
                f"{root}: --joint-column {joint_column} has {q.shape[1]} values a frame and "
                f"names {len(joint_names)} joints"
            )
        try:
            pose = tool_pose(joint_names, q)
        except ValueError as e:
            raise RecordingError(f"{root}: --joint-column {joint_column}: {e}") from None
    else:
        pose = _pose(root, values("pose"), pose_column, pose_format)
    rows = np.c_[t, pose, wrench]
    return rows, frames["frame_index"][on][order].astype(int)


def _pose(root: Path, v: np.ndarray, column: str, fmt: str) -> np.ndarray:
    """(T, 7) x, y, z, qw, qx, qy, qz from a pose column in `fmt`."""
    from scipy.spatial.transform import Rotation

    widths = {"xyz-quat-wxyz": 7, "xyz-quat-xyzw": 7, "xyz-rotvec": 6, "xyz-rpy": 6}
    if fmt not in widths:
        raise RecordingError(f"unknown --pose-format {fmt!r}; available: {', '.join(POSE_FORMATS)}")
    if v.shape[1] != widths[fmt]:
        raise RecordingError(
            f"{root}: --pose-column {column} has {v.shape[1]} values a frame; {fmt} has "
            f"{widths[fmt]}"
        )
    if fmt == "xyz-quat-wxyz":
        return v
    if fmt == "xyz-quat-xyzw":
        return np.c_[v[:, :3], v[:, 6], v[:, 3:6]]
    r = (
        Rotation.from_rotvec(v[:, 3:6])
        if fmt == "xyz-rotvec"
        else Rotation.from_euler("xyz", v[:, 3:6])
    )
    xyzw = r.as_quat()
    return np.c_[v[:, :3], xyzw[:, 3], xyzw[:, :3]]


def _feature_names(root: Path, column: tuple[str, slice]) -> tuple[str, ...] | None:
    """The names ``meta/info.json`` gives a feature's values (sliced), or None."""
    feature, cut = column
    spec = _info(str(root.resolve())).get("features", {}).get(feature, {})
    names = spec.get("names")
    if isinstance(names, dict):  # LeRobot also writes {"motors": [...]}
        names = next(iter(names.values()), None)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        return None
    return tuple(names[cut])


@functools.cache
def _info(root: str) -> dict:
    try:
        return json.loads((Path(root) / "meta" / "info.json").read_text())
    except (OSError, ValueError) as e:
        raise RecordingError(f"{root}: unreadable meta/info.json ({e})") from None


def _read(root: Path, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    """`_frames` of the dataset as its files are now (their sizes and times are part of
    the cache's key: a dataset written again is read again)."""
    files = sorted((root / "data").rglob("*.parquet"))
    if not files:
        raise RecordingError(f"{root}: no parquet files under data/")
    stamp = tuple((str(f), f.stat().st_size, f.stat().st_mtime_ns) for f in files)
    return _frames(str(root.resolve()), columns, stamp)


@functools.lru_cache(maxsize=8)
def _frames(root: str, columns: tuple[str, ...], files: tuple) -> dict[str, np.ndarray]:
    """The dataset's frames, each of its parquet `files` (path, size, time) read for
    `columns`: each column as an array ((N,) numbers, or (N, k) for a feature of lists).
    Read once per import for all its episodes."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise RecordingError(
            "a LeRobot dataset is read with pyarrow: pip install 'hcvae-drake[lerobot]' "
            "(or pip install pyarrow)"
        ) from None
    _info(root)  # a dataset without its info is refused first
    tables = []
    for f, _, _ in files:
        schema = pq.read_schema(f)
        missing = [c for c in columns if c not in schema.names]
        if missing:
            raise RecordingError(f"{f}: no column {missing[0]}; it has {', '.join(schema.names)}")
        tables.append(pq.read_table(f, columns=list(columns)))
    table = pa.concat_tables(tables)
    out = {}
    for c in columns:
        col = table.column(c).combine_chunks()
        if (
            pa.types.is_list(col.type)
            or pa.types.is_large_list(col.type)
            or pa.types.is_fixed_size_list(col.type)
        ):
            flat = col.flatten().to_numpy(zero_copy_only=False).astype(float)
            if len(col) and flat.size % len(col):
                raise RecordingError(f"{root}: column {c} has lists of different lengths")
            out[c] = flat.reshape(len(col), -1)
        else:
            out[c] = col.to_numpy(zero_copy_only=False).astype(float)
    return out
