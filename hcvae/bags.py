"""Robot demonstrations from ROS bags, read without ROS: ROS 2 bags (sqlite3 or MCAP) and
ROS 1 bags through the pure-Python `rosbags` library.

A bag's tool pose (``geometry_msgs/PoseStamped``), or its joint states
(``sensor_msgs/JointState``) turned into the tool pose by a forward kinematics the
caller gives (`drake_systems.station.FlangeKinematics` from the arm's URDF), and its
wrist wrench (``geometry_msgs/WrenchStamped``) come on their own topics at their own
rates. They are
synchronised on their header stamps: the pose is interpolated at each wrench stamp
inside the pose stream (positions linearly, orientations by slerp), so that the faster
sensor keeps every sample. The result is the robot log's columns (`ROBOT_COLUMNS`),
which the robot importer then treats as it treats a CSV log.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hcvae.recording import RecordingError

POSE_TYPES = ("geometry_msgs/msg/PoseStamped",)
WRENCH_TYPES = ("geometry_msgs/msg/WrenchStamped",)
JOINT_TYPES = ("sensor_msgs/msg/JointState",)
TF_STATIC = "/tf_static"


def is_bag(path: str | os.PathLike) -> bool:
    """A ROS 2 bag folder (its ``metadata.yaml``), or a ROS 1 ``.bag`` / an ``.mcap``."""
    p = Path(path)
    return (p.is_dir() and (p / "metadata.yaml").is_file()) or p.suffix in (".bag", ".mcap")


def read_bag(
    path: str | os.PathLike,
    *,
    wrench_topic: str,
    pose_topic: str | None = None,
    joint_topic: str | None = None,
    tool_pose=None,
    wrench_frame: str | None = None,
    tool_frame: str | None = None,
):
    """The robot log of a bag: (t [s], (T, 14) rows of `ROBOT_COLUMNS`, the wrench
    messages' indices, the frames) at the wrench's stamps within the pose stream.

    The tool pose comes from `pose_topic`, or from `joint_topic`'s joint states through
    `tool_pose` (joint names, (K, n) positions) -> (K, 7) rows of x, y, z, qw, qx, qy, qz.

    With `wrench_frame` "header", the wrench's frame is its messages' ``frame_id``
    (`wrench_frame_from_headers`): the pose's frame (the base), the tool's, or a frame
    ``/tf_static`` fixes on the tool, the wrench then turned into the tool's frame. The
    frames dict says what was found: the pose's and the wrench's frame ids, and the
    wrench's frame as the importer takes it ("base" or "tool").

    Raises:
        RecordingError: an unreadable bag, a topic missing or of another type, a stream
            too short, a wrench frame the headers and ``/tf_static`` do not place,
            naming the bag and the topic.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as e:  # rosbags raises its own kinds for each format's faults
        raise RecordingError(f"{path}: not a readable bag ({type(e).__name__}: {e})") from None
    try:
        if joint_topic is not None:
            poses = _joint_poses(reader, path, joint_topic, tool_pose)
            pose_topic = joint_topic
        else:
            # the bytes' order of the numbers, against the rows': a pose's quaternion is
            # stored x, y, z, w, the row has w first
            poses = _stream(reader, path, pose_topic, POSE_TYPES, _pose_row, (0, 1, 2, 6, 3, 4, 5))
        wrenches = _stream(reader, path, wrench_topic, WRENCH_TYPES, _wrench_row, tuple(range(6)))
        frames = {}
        if wrench_frame == "header":
            frames = wrench_frame_from_headers(
                reader, path, pose_topic if joint_topic is None else None, wrench_topic, tool_frame
            )
    finally:
        reader.close()
    X = frames.pop("X_tool_wrench", None)
    if X is not None:  # the wrench's frame fixed on the tool: into the tool's frame
        R, p = X
        force = wrenches[:, 1:4] @ R.T
        # the moment about the tool frame's origin: the sensor's, plus its origin's lever
        torque = wrenches[:, 4:7] @ R.T + np.cross(p, force)
        wrenches = np.c_[wrenches[:, :1], force, torque]
    t, rows, numbers = synchronised(
        path, poses, wrenches, pose_topic=pose_topic, wrench_topic=wrench_topic
    )
    return t, rows, numbers, frames


def _first_frame_id(reader, topic: str) -> str:
    connections = [c for c in reader.connections if c.topic == topic]
    for connection, _, raw in reader.messages(connections=connections):
        return reader.deserialize(raw, connection.msgtype).header.frame_id
    return ""


def _static_transforms(reader) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """``/tf_static``'s transforms (R_parent_child (3, 3), p_parent_child (3,)), by
    (parent, child)."""
    from scipy.spatial.transform import Rotation

    out = {}
    connections = [c for c in reader.connections if c.topic == TF_STATIC]
    for connection, _, raw in reader.messages(connections=connections):
        for tf in reader.deserialize(raw, connection.msgtype).transforms:
            q, p = tf.transform.rotation, tf.transform.translation
            out[(tf.header.frame_id, tf.child_frame_id)] = (
                Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix(),
                np.array([p.x, p.y, p.z]),
            )
    return out


def wrench_frame_from_headers(
    reader, path: Path, pose_topic: str | None, wrench_topic: str, tool_frame: str | None
) -> dict:
    """Where a bag's wrench is expressed, from its header's ``frame_id``: the pose's own
    frame (the base; joint states name none, so only a given `tool_frame` or
    ``/tf_static`` places it there), the `tool_frame`, or a frame ``/tf_static`` fixes on
    the tool (its parent there, or `tool_frame`), whose transform (``X_tool_wrench``:
    R, p) turns the wrench into the tool's frame."""
    wrench_id = _first_frame_id(reader, wrench_topic)
    pose_id = _first_frame_id(reader, pose_topic) if pose_topic else None
    found = {"pose_frame_id": pose_id, "wrench_frame_id": wrench_id}
    if not wrench_id:
        raise RecordingError(
            f"{path}: topic {wrench_topic}'s header names no frame: give --wrench-frame base or tool"
        )
    if pose_id is not None and wrench_id == pose_id:
        return {**found, "wrench_frame": "base"}
    if tool_frame is not None and wrench_id == tool_frame:
        return {**found, "wrench_frame": "tool", "tool_frame_id": tool_frame}
    static = _static_transforms(reader)
    parents = [(p, X) for (p, c), X in static.items() if c == wrench_id]
    if tool_frame is not None:
        parents = [(p, X) for p, X in parents if p == tool_frame]
    if len(parents) != 1:
        where = f" under {tool_frame}" if tool_frame else ""
        known = ", ".join(f"{p}->{c}" for p, c in static) or "none"
        raise RecordingError(
            f"{path}: the wrench's frame {wrench_id} is not the pose's ({pose_id}) and "
            f"{TF_STATIC} places it{where} in {len(parents)} ways (its transforms: {known}); "
            "give --tool-frame or --wrench-frame base|tool"
        )
    parent, X_tool_wrench = parents[0]
    return {
        **found,
        "wrench_frame": "tool",
        "tool_frame_id": parent,
        "X_tool_wrench": X_tool_wrench,
    }


def _joint_poses(reader, path: Path, topic: str, tool_pose) -> np.ndarray:
    """(K, 8) rows of (header stamp [s], the tool pose) from the joint states on `topic`,
    by `tool_pose`; each message's positions taken by name (the first message's order)."""
    connections = _connections(reader, path, topic, JOINT_TYPES)
    stamps, positions, names = [], [], None
    for connection, _, raw in reader.messages(connections=connections):
        msg = reader.deserialize(raw, connection.msgtype)
        if names is None:
            names = tuple(msg.name)
        given = dict(zip(msg.name, msg.position, strict=False))
        if len(msg.position) != len(msg.name) or any(n not in given for n in names):
            raise RecordingError(
                f"{path}: topic {topic}, message {len(stamps) + 1}: the joint states do not "
                f"give a position for each of {', '.join(names)}"
            )
        stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        positions.append([given[n] for n in names])
    if len(stamps) < 2:
        raise RecordingError(f"{path}: topic {topic} has {len(stamps)} message(s), too few")
    try:
        pose = tool_pose(names, np.asarray(positions, dtype=float))
    except ValueError as e:
        raise RecordingError(f"{path}: topic {topic}: {e}") from None
    return np.c_[np.asarray(stamps), pose]


def _connections(reader, path: Path, topic: str, types: tuple[str, ...]):
    """The bag's connections of `topic`, checked to be of one of `types`."""
    connections = [c for c in reader.connections if c.topic == topic]
    if not connections:
        topics = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise RecordingError(f"{path}: no topic {topic}; the bag has {topics}")
    if connections[0].msgtype not in types:
        raise RecordingError(
            f"{path}: topic {topic} is {connections[0].msgtype}, expected {' or '.join(types)}"
        )
    return connections


def _stream(reader, path: Path, topic: str, types: tuple[str, ...], row, order) -> np.ndarray:
    """(K, 1 + n) rows of (header stamp [s], the message's n numbers as `row` gives them)
    of `topic`; `order` says where each of them is among the message's float64s."""
    connections = _connections(reader, path, topic, types)
    rows = []
    fast = None  # the message's numbers read straight from its bytes, once checked
    for connection, _, raw in reader.messages(connections=connections):
        if fast is None:
            msg = reader.deserialize(raw, connection.msgtype)
            exact = (msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, *row(msg))
            fast = _unpacker(raw, connection, order) or False
            if fast and fast(raw) != exact:
                fast = False  # another layout than the plain one: deserialize each
            rows.append(exact)
        elif fast:
            rows.append(fast(raw))
        else:
            msg = reader.deserialize(raw, connection.msgtype)
            rows.append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec, *row(msg)))
    if len(rows) < 2:
        raise RecordingError(f"{path}: topic {topic} has {len(rows)} message(s), too few")
    return np.asarray(rows, dtype=float)


def _unpacker(raw: bytes, connection, order: tuple[int, ...]):
    """A reader of a stamped message's header stamp and its float64s (in `order`) straight
    from its bytes (ROS 2's little-endian CDR, or ROS 1's serialization), for a message
    laid out as `raw` is: deserializing each message in Python is most of a long bag's
    import (a few microseconds against tens). None where the layout is not the plain one.
    """
    import struct

    ext = getattr(connection, "ext", None)
    cdr = getattr(ext, "serialization_format", None) == "cdr"
    if cdr:
        if raw[:2] != b"\x00\x01":  # CDR little-endian encapsulation
            return None
        sec_at, length_at, body = 4, 12, 4
    else:  # ROS 1: seq, secs, nsecs, the frame id
        sec_at, length_at, body = 4, 12, 0
    (length,) = struct.unpack_from("<I", raw, length_at)
    start = length_at + 4 + length
    if cdr:
        start = body + (-(start - body) % 8) + (start - body)  # doubles align to 8 in CDR
    layout = struct.Struct(f"<{len(order)}d")
    if start + layout.size != len(raw):
        return None

    def unpack(data: bytes) -> tuple[float, ...]:
        sec, nanosec = struct.unpack_from("<iI", data, sec_at)
        values = layout.unpack_from(data, start)
        return (sec + 1e-9 * nanosec, *(values[i] for i in order))

    return unpack


def _pose_row(msg) -> tuple[float, ...]:
    p, q = msg.pose.position, msg.pose.orientation
    return (p.x, p.y, p.z, q.w, q.x, q.y, q.z)


def _wrench_row(msg) -> tuple[float, ...]:
    f, m = msg.wrench.force, msg.wrench.torque
    return (f.x, f.y, f.z, m.x, m.y, m.z)


def synchronised(path, poses: np.ndarray, wrenches: np.ndarray, *, pose_topic, wrench_topic):
    """The pose stream (stamp, x, y, z, qw, qx, qy, qz) at the wrench stream's stamps
    (stamp, fx, fy, fz, tx, ty, tz) inside it: (t, (T, 14) log rows, the wrench
    messages' indices)."""
    from scipy.spatial.transform import Rotation, Slerp

    for name, stream in ((pose_topic, poses), (wrench_topic, wrenches)):
        back = np.flatnonzero(np.diff(stream[:, 0]) < 0)
        if back.size:
            k = int(back[0]) + 1
            raise RecordingError(
                f"{path}: topic {name}, message {k + 1}: the header stamp runs backwards "
                f"({stream[k - 1, 0]:.6f} then {stream[k, 0]:.6f} s)"
            )
    t_pose = poses[:, 0]
    inside = (wrenches[:, 0] >= t_pose[0]) & (wrenches[:, 0] <= t_pose[-1])
    if inside.sum() < 2:
        raise RecordingError(
            f"{path}: the {wrench_topic} stamps do not overlap the {pose_topic} stamps "
            f"({wrenches[0, 0]:.3f}-{wrenches[-1, 0]:.3f} against {t_pose[0]:.3f}-{t_pose[-1]:.3f} s)"
        )
    t = wrenches[inside, 0]
    norms = np.linalg.norm(poses[:, 4:8], axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-2):
        k = int(np.argmax(np.abs(norms - 1.0) > 1e-2))
        raise RecordingError(
            f"{path}: topic {pose_topic}, message {k + 1}: the orientation has norm {norms[k]:.4g}, "
            "not 1"
        )
    # poses that share a stamp merged into their mean, as the importer merges a log's rows
    # that share a time (`hcvae.importers._clean_clock`): slerp and interp want distinct
    # key times
    groups = np.cumsum(np.r_[1, np.diff(t_pose) > 0]) - 1
    counts = np.bincount(groups)
    poses = np.stack([np.bincount(groups, weights=c) / counts for c in poses.T], axis=1)
    t_pose = poses[:, 0]
    position = np.stack([np.interp(t, t_pose, poses[:, c]) for c in (1, 2, 3)], axis=1)
    q = poses[:, 4:8]
    norms = np.linalg.norm(q, axis=1)
    rotations = Rotation.from_quat(q[:, [1, 2, 3, 0]] / norms[:, None])  # scalar last
    xyzw = Slerp(t_pose, rotations)(t).as_quat()
    wxyz = xyzw[:, [3, 0, 1, 2]]
    rows = np.c_[t, position, wxyz, wrenches[inside, 1:7]]
    return t, rows, np.flatnonzero(inside) + 1
