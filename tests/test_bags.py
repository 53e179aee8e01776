"""Robot demonstrations from ROS bags written by `rosbags`' own writers (ROS 2 sqlite3 and
MCAP, ROS 1): the same recording as the CSV path on the same data, streams at their own
rates, and one line for each broken bag."""

import numpy as np
import pytest

import hcvae.bags as bags
from hcvae.demonstrator import TOUCH_STYLES, touch_recording
from hcvae.device_logs import robot_log
from hcvae.importers import ROBOT_COLUMNS, RobotOptions, import_files
from hcvae.recording import RecordingError
from hcvae_app.commands.import_recordings import main

POSE, WRENCH = "/tool_pose", "/wrist_wrench"


@pytest.fixture(scope="module")
def log_rows():
    """A robot's log of a touch (the demonstrator's, drawn on a tilted plate), its
    stamps made what a bag's header holds (whole nanoseconds)."""
    rec = touch_recording(TOUCH_STYLES["grinding-short"], 0.0, np.random.default_rng(4))
    text, _ = robot_log(rec, np.random.default_rng(5), tilt_deg=10.0, wrench_frame="base")
    rows = np.loadtxt(text.splitlines()[1:], delimiter=",")
    ns = np.round(rows[:, 0] * 1e9).astype(np.int64)
    rows[:, 0] = ns // 10**9 + 1e-9 * (ns % 10**9)  # as the reader adds sec and nanosec
    return rows, ns


def _write_csv(path, rows):
    lines = [",".join(ROBOT_COLUMNS)] + [",".join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")


def _messages(store, rows, ns):
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Pose, Point, Quat = (
        T["geometry_msgs/msg/Pose"],
        T["geometry_msgs/msg/Point"],
        T["geometry_msgs/msg/Quaternion"],
    )
    Wrench, Vector3 = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/Vector3"]
    header_fields = Header.__dataclass_fields__

    def header(k):
        stamp = Time(sec=int(ns[k] // 10**9), nanosec=int(ns[k] % 10**9))
        extra = {"seq": k} if "seq" in header_fields else {}
        return Header(stamp=stamp, frame_id="base", **extra)

    for k, r in enumerate(rows):
        _, x, y, z, qw, qx, qy, qz, fx, fy, fz, tx, ty, tz = r
        pose = T["geometry_msgs/msg/PoseStamped"](
            header=header(k),
            pose=Pose(position=Point(x=x, y=y, z=z), orientation=Quat(x=qx, y=qy, z=qz, w=qw)),
        )
        wrench = T["geometry_msgs/msg/WrenchStamped"](
            header=header(k),
            wrench=Wrench(force=Vector3(x=fx, y=fy, z=fz), torque=Vector3(x=tx, y=ty, z=tz)),
        )
        yield int(ns[k]), pose, wrench


def _write_bag(path, rows, ns, kind="sqlite3", pose_every=1, received_ns=None):
    """The log as a bag: its stamps in the headers, received at `received_ns` (default:
    the stamps; a bag's own times only increase)."""
    received = ns if received_ns is None else received_ns
    from rosbags.typesys import Stores, get_typestore

    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        store = get_typestore(Stores.ROS1_NOETIC)
        writer, serialize = Writer(path), store.serialize_ros1
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        store = get_typestore(Stores.ROS2_HUMBLE)
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer, serialize = Writer(path, version=8, storage_plugin=plugin), store.serialize_cdr
    with writer:
        pc = writer.add_connection(POSE, "geometry_msgs/msg/PoseStamped", typestore=store)
        wc = writer.add_connection(WRENCH, "geometry_msgs/msg/WrenchStamped", typestore=store)
        for k, (_, pose, wrench) in enumerate(_messages(store, rows, ns)):
            t = int(received[k])
            if k % pose_every == 0:
                writer.write(pc, t, serialize(pose, "geometry_msgs/msg/PoseStamped"))
            writer.write(wc, t, serialize(wrench, "geometry_msgs/msg/WrenchStamped"))
    return path


OPTIONS = RobotOptions(wrench_frame="base", pose_topic=POSE, wrench_topic=WRENCH)


def _same_recording(a, b):
    """Two imports (`ImportSummary`) wrote the same single recording."""
    np.testing.assert_allclose(
        np.loadtxt(a.files[0], delimiter=",", skiprows=1),
        np.loadtxt(b.files[0], delimiter=",", skiprows=1),
        rtol=0,
        atol=1e-9,
    )


@pytest.mark.parametrize(
    "kind, name", [("sqlite3", "bag2"), ("mcap", "bag2mcap"), ("ros1", "teach.bag")]
)
def test_a_bag_gives_the_recording_its_csv_gives(tmp_path, log_rows, kind, name):
    rows, ns = log_rows
    _write_csv(tmp_path / "teach.csv", rows)
    bag = _write_bag(tmp_path / name, rows, ns, kind)
    from_csv = import_files("robot", [tmp_path / "teach.csv"], tmp_path / "a", OPTIONS)
    from_bag = import_files("robot", [bag], tmp_path / "b", OPTIONS)
    assert len(from_csv.files) == len(from_bag.files) == 1
    _same_recording(from_bag, from_csv)


def test_streams_at_their_own_rates_are_synchronised_on_their_stamps(tmp_path, log_rows):
    """Poses at half the wrench's rate: the pose is interpolated at each wrench
    stamp, so the recording follows the same path within the interpolation's error."""
    rows, ns = log_rows
    _write_csv(tmp_path / "teach.csv", rows)
    bag = _write_bag(tmp_path / "slow_pose", rows, ns, pose_every=2)
    a = import_files("robot", [tmp_path / "teach.csv"], tmp_path / "a", OPTIONS)
    b = import_files("robot", [bag], tmp_path / "b", OPTIONS)
    x, y = (np.loadtxt(s.files[0], delimiter=",", skiprows=1) for s in (a, b))
    n = min(len(x), len(y))
    assert abs(len(x) - len(y)) <= 3  # the pose stream may end a message earlier
    assert np.abs(x[:n, 1:4] - y[:n, 1:4]).max() < 5e-4  # within the interpolation's error


def test_a_bag_with_a_missing_or_wrong_topic_is_one_line(tmp_path, log_rows, capsys):
    rows, ns = log_rows
    bag = _write_bag(tmp_path / "bag", rows, ns)
    with pytest.raises(
        RecordingError, match=r"no topic /pose; the bag has /tool_pose, /wrist_wrench"
    ):
        import_files(
            "robot", [bag], tmp_path / "o", RobotOptions(pose_topic="/pose", wrench_topic=WRENCH)
        )
    with pytest.raises(
        RecordingError, match="topic /wrist_wrench is geometry_msgs/msg/WrenchStamped, expected"
    ):
        import_files(
            "robot", [bag], tmp_path / "o", RobotOptions(pose_topic=WRENCH, wrench_topic=WRENCH)
        )
    code = main(["robot", str(bag), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        code == 2
        and len(err) == 1
        and "a bag needs --pose-topic (or --joint-topic) and --wrench-topic" in err[0]
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind", ["sqlite3", "ros1"])
def test_the_bytes_fast_path_reads_what_deserializing_reads(tmp_path, log_rows, kind, monkeypatch):
    """A plain stamped message's numbers are read straight from its bytes (checked
    against rosbags' deserializer on the first message); the same rows as deserializing
    every message."""

    rows, ns = log_rows
    bag = _write_bag(tmp_path / ("b.bag" if kind == "ros1" else "b"), rows, ns, kind)
    from rosbags.highlevel import AnyReader

    calls = []
    real, deserialize = bags._unpacker, AnyReader.deserialize
    monkeypatch.setattr(AnyReader, "deserialize", lambda *a: calls.append(1) or deserialize(*a))
    fast = bags.read_bag(bag, pose_topic=POSE, wrench_topic=WRENCH)
    assert len(calls) == 2  # the first message of each topic, to check the layout
    monkeypatch.setattr(bags, "_unpacker", lambda *a: None)
    slow = bags.read_bag(bag, pose_topic=POSE, wrench_topic=WRENCH)
    np.testing.assert_array_equal(fast[1], slow[1])
    # a message of another length than the plain layout's gets no fast path
    connection = type("C", (), {"ext": type("E", (), {"serialization_format": "cdr"})()})()
    assert real(b"\x00\x01\x00\x00" + bytes(20), connection, tuple(range(6))) is None


JOINTS = "/joint_states"


@pytest.fixture(scope="module")
def joint_rows():
    """A robot log of a touch within arm6's reach, and the joint positions that put its
    flange on each logged tool position (inverse kinematics, the flange pointing down)."""
    from drake_systems.reach import Q_SEED, solve_tip_ik
    from drake_systems.station import FlangeKinematics

    rec = touch_recording(TOUCH_STYLES["grinding-short"], 0.0, np.random.default_rng(4))
    text, _ = robot_log(
        rec, np.random.default_rng(5), tilt_deg=10.0, wrench_frame="base", p_BO=(0.45, 0.0, 0.12)
    )
    rows = np.loadtxt(text.splitlines()[1:], delimiter=",")
    ns = np.round(rows[:, 0] * 1e9).astype(np.int64)
    rows[:, 0] = ns // 10**9 + 1e-9 * (ns % 10**9)
    kinematics = FlangeKinematics("arm6")
    q, qs = Q_SEED.copy(), []
    for r in rows:
        q = solve_tip_ik(kinematics._plant, kinematics._flange, r[1:4], q, tolerance_m=1e-7)
        qs.append(q)
    return rows, ns, np.array(qs), kinematics


def _write_joint_bag(path, rows, ns, q, names, kind="sqlite3"):
    """Joint states (the arm's joints in `names`' order, and a gripper's) and the wrench."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    order = [int(n[-1]) - 1 for n in names]  # joint1 .. joint6 -> their columns of q
    with Writer(path, version=8, storage_plugin=plugin) as writer:
        jc = writer.add_connection(JOINTS, "sensor_msgs/msg/JointState", typestore=store)
        wc = writer.add_connection(WRENCH, "geometry_msgs/msg/WrenchStamped", typestore=store)
        for (t, _, wrench), qk in zip(_messages(store, rows, ns), q, strict=True):
            state = T["sensor_msgs/msg/JointState"](
                header=wrench.header,
                name=[*names, "gripper_finger"],
                position=np.r_[qk[order], 0.02],
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(jc, t, store.serialize_cdr(state, "sensor_msgs/msg/JointState"))
            writer.write(wc, t, store.serialize_cdr(wrench, "geometry_msgs/msg/WrenchStamped"))
    return path


@pytest.mark.parametrize("kind", ["sqlite3", "mcap"])
def test_joint_states_give_the_tool_pose_by_forward_kinematics(tmp_path, joint_rows, kind):
    """A bag of joint states alone (in another order than the arm's, with a gripper's),
    with the arm's model: the same recording as a CSV of the flange's poses."""
    rows, ns, q, kinematics = joint_rows
    names = ["joint3", "joint1", "joint2", "joint6", "joint5", "joint4"]
    bag = _write_joint_bag(tmp_path / "joints", rows, ns, q, names, kind)
    poses = kinematics(list(kinematics.description.joints), q)
    # the kinematics puts the flange where inverse kinematics put it: on the logged path
    assert np.abs(poses[:, :3] - rows[:, 1:4]).max() < 1e-5
    _write_csv(tmp_path / "teach.csv", np.c_[rows[:, :1], poses, rows[:, 8:]])
    joint_options = RobotOptions(
        wrench_frame="base", joint_topic=JOINTS, wrench_topic=WRENCH, tool_pose=kinematics
    )
    a = import_files("robot", [tmp_path / "teach.csv"], tmp_path / "a", OPTIONS)
    b = import_files("robot", [bag], tmp_path / "b", joint_options)
    _same_recording(b, a)


def test_joint_states_through_the_cli(tmp_path, joint_rows, capsys):
    import json

    rows, ns, q, _ = joint_rows
    names = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"]
    bag = _write_joint_bag(tmp_path / "joints", rows, ns, q, names)
    common = ["robot", str(bag), "--wrench-topic", WRENCH, "--wrench-frame", "base"]
    out = tmp_path / "o"
    assert main([*common, "--joint-topic", JOINTS, "--arm", "arm6", "--out", str(out)]) == 0
    record = json.loads((out / "import.json").read_text())
    assert record["options"]["tool_pose"]["flange"] == "flange"
    capsys.readouterr()
    # without the arm, or with a joint the states do not give: one line, exit 2
    assert main([*common, "--joint-topic", JOINTS, "--out", str(tmp_path / "x")]) == 2
    assert "needs the arm's model" in capsys.readouterr().err
    short = _write_joint_bag(tmp_path / "short", rows, ns, q[:, :5], names[:5])
    code = main(["robot", str(short), "--wrench-topic", WRENCH, "--joint-topic", JOINTS,
                 "--arm", "arm6", "--out", str(tmp_path / "y"), "--strict"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "also needs joint6" in err[0], err


SENSOR_OFFSET = np.array([0.01, -0.02, 0.05])  # the sensor frame's origin in the tool's


def _write_framed_bag(path, rows, ns, *, wrench_id, R_TS=None, static=()):
    """Poses in "base"; the wrench in `wrench_id`: the tool's wrench as a sensor whose
    frame is R_TS, at `SENSOR_OFFSET`, in the tool's reads it, where given;
    /tf_static's transforms `static` (each at `SENSOR_OFFSET`)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    from scipy.spatial.transform import Rotation

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    Vector3, Quat = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    with Writer(path, version=8) as writer:
        pc = writer.add_connection(POSE, "geometry_msgs/msg/PoseStamped", typestore=store)
        wc = writer.add_connection(WRENCH, "geometry_msgs/msg/WrenchStamped", typestore=store)
        sc = writer.add_connection("/tf_static", "tf2_msgs/msg/TFMessage", typestore=store)
        transforms = []
        for parent, child, R in static:
            q = Rotation.from_matrix(R).as_quat()
            transforms.append(
                T["geometry_msgs/msg/TransformStamped"](
                    header=T["std_msgs/msg/Header"](
                        stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=parent
                    ),
                    child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=Vector3(
                            x=SENSOR_OFFSET[0], y=SENSOR_OFFSET[1], z=SENSOR_OFFSET[2]
                        ),
                        rotation=Quat(x=q[0], y=q[1], z=q[2], w=q[3]),
                    ),
                )
            )
        message = T["tf2_msgs/msg/TFMessage"](transforms=transforms)
        writer.write(sc, int(ns[0]), store.serialize_cdr(message, "tf2_msgs/msg/TFMessage"))
        for t, pose, wrench in _messages(store, rows, ns):
            wrench.header.frame_id = wrench_id
            if R_TS is not None:
                w = wrench.wrench
                f_T = np.array([w.force.x, w.force.y, w.force.z])
                m_T = np.array([w.torque.x, w.torque.y, w.torque.z])
                # about the sensor's origin, in its frame
                f, m = R_TS.T @ f_T, R_TS.T @ (m_T - np.cross(SENSOR_OFFSET, f_T))
                w.force, w.torque = Vector3(x=f[0], y=f[1], z=f[2]), Vector3(x=m[0], y=m[1], z=m[2])
            writer.write(pc, t, store.serialize_cdr(pose, "geometry_msgs/msg/PoseStamped"))
            writer.write(wc, t, store.serialize_cdr(wrench, "geometry_msgs/msg/WrenchStamped"))
    return path


def test_the_wrench_frame_from_the_headers_and_tf_static(tmp_path):
    """--wrench-frame header: a wrench in the pose's frame is the base's; one in a
    sensor frame that /tf_static fixes on the tool is turned into the tool's. Each gives
    the recording its CSV gives in that frame; a frame nothing places is one line."""
    from scipy.spatial.transform import Rotation

    rec = touch_recording(TOUCH_STYLES["grinding-short"], 0.0, np.random.default_rng(4))
    results = {}
    for frame in ("base", "tool"):
        text, _ = robot_log(rec, np.random.default_rng(5), tilt_deg=10.0, wrench_frame=frame)
        rows = np.loadtxt(text.splitlines()[1:], delimiter=",")
        ns = np.round(rows[:, 0] * 1e9).astype(np.int64)
        rows[:, 0] = ns // 10**9 + 1e-9 * (ns % 10**9)
        _write_csv(tmp_path / f"{frame}.csv", rows)
        results[frame] = import_files(
            "robot", [tmp_path / f"{frame}.csv"], tmp_path / f"csv_{frame}",
            RobotOptions(wrench_frame=frame),
        )  # fmt: skip
        R_TS = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
        bag = _write_framed_bag(
            tmp_path / f"bag_{frame}", rows, ns,
            wrench_id="base" if frame == "base" else "ft_sensor",
            R_TS=None if frame == "base" else R_TS,
            static=[] if frame == "base" else [("tool0", "ft_sensor", R_TS), ("base", "camera", np.eye(3))],
        )  # fmt: skip
        options = RobotOptions(wrench_frame="header", pose_topic=POSE, wrench_topic=WRENCH)
        got = import_files("robot", [bag], tmp_path / f"b_{frame}", options)
        _same_recording(got, results[frame])
        # the wrench as read, the moment too, is the tool's (the recording's moment is
        # its own, about W's origin: it does not show the log's)
        read = bags.read_bag(bag, pose_topic=POSE, wrench_topic=WRENCH, wrench_frame="header")
        np.testing.assert_allclose(read[1][:, 8:14], rows[:, 8:14], rtol=0, atol=1e-9)
        frames = next(iter(got.reports.values()))["frames"]
        assert frames["wrench_frame"] == frame
        if frame == "tool":
            assert frames["tool_frame_id"] == "tool0" and frames["wrench_frame_id"] == "ft_sensor"
    # a sensor frame /tf_static does not place
    bag = _write_framed_bag(tmp_path / "lost", rows, ns, wrench_id="ft_sensor", static=[])
    options = RobotOptions(wrench_frame="header", pose_topic=POSE, wrench_topic=WRENCH)
    with pytest.raises(RecordingError, match="the wrench's frame ft_sensor is not the pose's"):
        import_files("robot", [bag], tmp_path / "o", options, strict=True)


@pytest.mark.parametrize("fault", ["duplicates", "mixed", "restart"])
def test_clock_faults_in_a_bag(tmp_path, log_rows, fault):
    """A bag's stamps with a real clock's faults: repeated stamps and a stretch at twice
    the period give the recording the CSV of the same rows gives; stamps that run back
    are refused, naming the message."""
    rows, ns = (a.copy() for a in log_rows)
    received = ns.copy()
    if fault == "duplicates":
        ns[50::40] = ns[49::40][: len(ns[50::40])]
    elif fault == "mixed":
        keep = np.ones(len(ns), dtype=bool)
        keep[100:200:2] = False
        rows, ns, received = rows[keep], ns[keep], received[keep]
    else:
        ns[150:] -= ns[150] - ns[0]
    rows[:, 0] = ns // 10**9 + 1e-9 * (ns % 10**9)
    bag = _write_bag(tmp_path / "bag", rows, ns, received_ns=received)
    if fault == "restart":
        with pytest.raises(RecordingError, match="message 151: the header stamp runs backwards"):
            import_files("robot", [bag], tmp_path / "b", OPTIONS, strict=True)
        return
    _write_csv(tmp_path / "teach.csv", rows)
    a = import_files("robot", [tmp_path / "teach.csv"], tmp_path / "a", OPTIONS)
    b = import_files("robot", [bag], tmp_path / "b", OPTIONS)
    _same_recording(b, a)
    assert next(iter(b.reports.values()))["clock"]  # the repair is reported
