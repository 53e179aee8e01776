"""Robot demonstrations from LeRobot datasets written with pyarrow in LeRobot's own layouts
(v2.1: a parquet file per episode; v3.0: episodes sharing a file): the same recordings as
the CSV path on the same data, poses in each format or joints through the arm's model,
and one line for a missing column."""

import json

import numpy as np
import pytest

from hcvae.demonstrator import TOUCH_STYLES, touch_recording
from hcvae.device_logs import robot_log
from hcvae.importers import ROBOT_COLUMNS, RobotOptions, import_files, input_files
from hcvae_app.commands.import_recordings import main

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

STATE, WRENCH = "observation.state", "observation.wrench"
POSE_NAMES = ["x", "y", "z", "qw", "qx", "qy", "qz"]


@pytest.fixture(scope="module")
def episodes_rows():
    """Two robot logs of touches, their numbers as a LeRobot dataset stores them (float32)."""
    out = []
    for seed, angle in ((4, 0.0), (5, 45.0)):
        rec = touch_recording(TOUCH_STYLES["grinding-short"], angle, np.random.default_rng(seed))
        text, _ = robot_log(
            rec, np.random.default_rng(seed + 10), tilt_deg=10.0, wrench_frame="base",
            p_BO=(0.45, 0.0, 0.12),
        )  # fmt: skip
        rows = np.loadtxt(text.splitlines()[1:], delimiter=",")
        out.append(rows.astype(np.float32).astype(float))
    return out


def _table(rows, episode, first_index, state=None):
    n = len(rows)
    state = rows[:, 1:8] if state is None else state
    return pa.table(
        {
            STATE: pa.array(state.astype(np.float32).tolist(), type=pa.list_(pa.float32())),
            WRENCH: pa.array(
                rows[:, 8:14].astype(np.float32).tolist(), type=pa.list_(pa.float32())
            ),
            "timestamp": pa.array(rows[:, 0].astype(np.float32)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, episode, dtype=np.int64)),
            "index": pa.array(first_index + np.arange(n, dtype=np.int64)),
            "task_index": pa.array(np.zeros(n, dtype=np.int64)),
        }
    )


def _write_dataset(root, tables, version="v2.1", state_names=POSE_NAMES):
    """A LeRobot dataset: meta/info.json, meta/episodes, the frames in parquet."""
    (root / "meta").mkdir(parents=True)
    info = {
        "codebase_version": version,
        "robot_type": "arm6",
        "fps": 100,
        "total_episodes": len(tables),
        "features": {
            STATE: {
                "dtype": "float32",
                "shape": [None if state_names is None else len(state_names)],
                "names": state_names,
            },
            WRENCH: {
                "dtype": "float32",
                "shape": [6],
                "names": ["fx", "fy", "fz", "tx", "ty", "tz"],
            },
            "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        },
    }
    data = root / "data" / "chunk-000"
    data.mkdir(parents=True)
    if version.startswith("v2"):
        info["data_path"] = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
        for k, t in enumerate(tables):
            pq.write_table(t, data / f"episode_{k:06d}.parquet")
        lines = [
            json.dumps({"episode_index": k, "length": t.num_rows}) for k, t in enumerate(tables)
        ]
        (root / "meta" / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    else:
        info["data_path"] = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
        pq.write_table(pa.concat_tables(tables[::-1]), data / "file-000.parquet")  # any order
        episodes = root / "meta" / "episodes" / "chunk-000"
        episodes.mkdir(parents=True)
        pq.write_table(
            pa.table(
                {"episode_index": list(range(len(tables))), "length": [t.num_rows for t in tables]}
            ),
            episodes / "file-000.parquet",
        )
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    return root


def _write_csvs(folder, episodes):
    folder.mkdir()
    paths = []
    for k, rows in enumerate(episodes):
        paths.append(folder / f"episode_{k:06d}.csv")
        lines = [",".join(ROBOT_COLUMNS)] + [",".join(repr(float(v)) for v in r) for r in rows]
        paths[-1].write_text("\n".join(lines) + "\n")
    return paths


def _same(a, b):
    assert [p.name for p in a.files] == [p.name for p in b.files]
    for x, y in zip(a.files, b.files, strict=True):
        np.testing.assert_allclose(
            np.loadtxt(x, delimiter=",", skiprows=1), np.loadtxt(y, delimiter=",", skiprows=1),
            rtol=0, atol=1e-9,
        )  # fmt: skip


OPTIONS = RobotOptions(wrench_frame="base", pose_column=STATE, wrench_column=WRENCH)


@pytest.mark.parametrize("version", ["v2.1", "v3.0"])
def test_a_dataset_gives_the_recordings_its_csvs_give(tmp_path, episodes_rows, version):
    tables, first = [], 0
    for k, rows in enumerate(episodes_rows):
        tables.append(_table(rows, k, first))
        first += len(rows)
    dataset = _write_dataset(tmp_path / "teach", tables, version)
    assert [p.name for p in input_files([dataset])] == ["episode_000000", "episode_000001"]
    csvs = _write_csvs(tmp_path / "csv", episodes_rows)
    from_csv = import_files("robot", csvs, tmp_path / "a", RobotOptions(wrench_frame="base"))
    from_dataset = import_files("robot", [dataset], tmp_path / "b", OPTIONS)
    _same(from_dataset, from_csv)
    # one episode alone, by its name
    one = import_files("robot", [dataset / "episode_000001"], tmp_path / "c", OPTIONS)
    assert [p.name for p in one.files] == ["episode_000001.csv"]


@pytest.mark.parametrize("fmt", ["xyz-quat-xyzw", "xyz-rotvec", "xyz-rpy"])
def test_each_pose_format_gives_the_same_recording(tmp_path, episodes_rows, fmt):
    from scipy.spatial.transform import Rotation

    rows = episodes_rows[0]
    r = Rotation.from_quat(rows[:, [5, 6, 7, 4]])
    state = {
        "xyz-quat-xyzw": np.c_[rows[:, 1:4], rows[:, [5, 6, 7, 4]]],
        "xyz-rotvec": np.c_[rows[:, 1:4], r.as_rotvec()],
        "xyz-rpy": np.c_[rows[:, 1:4], r.as_euler("xyz")],
    }[fmt]
    dataset = _write_dataset(tmp_path / "d", [_table(rows, 0, 0, state)], state_names=None)
    # the CSV of the same numbers: the pose as the dataset's float32 state gives it
    s32 = state.astype(np.float32).astype(float)
    back = {
        "xyz-quat-xyzw": lambda s: Rotation.from_quat(s[:, 3:7]),
        "xyz-rotvec": lambda s: Rotation.from_rotvec(s[:, 3:6]),
        "xyz-rpy": lambda s: Rotation.from_euler("xyz", s[:, 3:6]),
    }[fmt](s32).as_quat()
    csv_rows = np.c_[rows[:, :1], s32[:, :3], back[:, 3], back[:, :3], rows[:, 8:]]
    csvs = _write_csvs(tmp_path / "csv", [csv_rows])
    a = import_files("robot", csvs, tmp_path / "a", RobotOptions(wrench_frame="base"))
    options = RobotOptions(
        wrench_frame="base", pose_column=STATE, pose_format=fmt, wrench_column=WRENCH
    )
    _same(import_files("robot", [dataset], tmp_path / "b", options), a)


def test_joint_positions_through_the_arm_and_the_feature_names(tmp_path, episodes_rows):
    """Joint positions, named in meta/info.json in another order than the arm's: the
    tool pose by forward kinematics, the same recording as the CSV of those poses."""
    from drake_systems.reach import Q_SEED, solve_tip_ik
    from drake_systems.station import FlangeKinematics

    rows = episodes_rows[0]
    kinematics = FlangeKinematics("arm6")
    q, qs = Q_SEED.copy(), []
    for r in rows:
        q = solve_tip_ik(kinematics._plant, kinematics._flange, r[1:4], q, tolerance_m=1e-7)
        qs.append(q)
    q = np.array(qs).astype(np.float32).astype(float)
    names = ["joint2", "joint1", "joint3", "joint6", "joint5", "joint4"]
    order = [int(n[-1]) - 1 for n in names]
    dataset = _write_dataset(tmp_path / "d", [_table(rows, 0, 0, q[:, order])], state_names=names)
    poses = kinematics(list(kinematics.joints), q)
    csvs = _write_csvs(tmp_path / "csv", [np.c_[rows[:, :1], poses, rows[:, 8:]]])
    a = import_files("robot", csvs, tmp_path / "a", RobotOptions(wrench_frame="base"))
    options = RobotOptions(
        wrench_frame="base", joint_column=STATE, wrench_column=WRENCH, tool_pose=kinematics
    )
    _same(import_files("robot", [dataset], tmp_path / "b", options), a)


def test_the_cli_and_its_refusals(tmp_path, episodes_rows, capsys):
    dataset = _write_dataset(tmp_path / "teach", [_table(episodes_rows[0], 0, 0)])
    out = tmp_path / "o"
    base = ["robot", str(dataset), "--wrench-frame", "base", "--out", str(out)]
    assert main([*base, "--pose-column", f"{STATE}[0:7]", "--wrench-column", WRENCH]) == 0
    assert (out / "episode_000000.csv").is_file()
    capsys.readouterr()
    for args, why in [
        (["--pose-column", STATE], "needs --pose-column (or --joint-column) and --wrench-column"),
        (
            ["--pose-column", "observation.pose", "--wrench-column", WRENCH],
            "no column observation.pose",
        ),
        (["--pose-column", f"{STATE}[0:6]", "--wrench-column", WRENCH], "has 6 values a frame"),
        (["--joint-column", STATE, "--wrench-column", WRENCH], "needs the arm's model"),
    ]:
        code = main([*base[:-1], str(tmp_path / "x"), *args])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and why in err[0], (args, err)
        assert not (tmp_path / "x").exists()


def _faulty(rows, fault):
    """A robot log's rows with a real clock's fault: repeated stamps, a stretch at twice
    the period (samples dropped), or the clock restarting."""
    rows = rows.copy()
    if fault == "duplicates":
        rows[50::40, 0] = rows[49::40, 0][: len(rows[50::40])]
    elif fault == "mixed":
        keep = np.ones(len(rows), dtype=bool)
        keep[100:200:2] = False
        rows = rows[keep]
    else:  # restart
        rows[150:, 0] -= rows[150, 0]
    return rows


@pytest.mark.parametrize("fault", ["duplicates", "mixed"])
def test_clock_faults_give_the_recording_the_csv_gives(tmp_path, episodes_rows, fault):
    rows = _faulty(episodes_rows[0], fault)
    dataset = _write_dataset(tmp_path / "d", [_table(rows, 0, 0)])
    csvs = _write_csvs(tmp_path / "csv", [rows])
    a = import_files("robot", csvs, tmp_path / "a", RobotOptions(wrench_frame="base"))
    b = import_files("robot", [dataset], tmp_path / "b", OPTIONS)
    _same(b, a)
    report = next(iter(b.reports.values()))
    assert report["clock"] == next(iter(a.reports.values()))["clock"] and report["clock"]


def test_a_restarted_clock_is_refused_as_in_the_csv(tmp_path, episodes_rows):
    from hcvae.recording import RecordingError

    rows = _faulty(episodes_rows[0], "restart")
    dataset = _write_dataset(tmp_path / "d", [_table(rows, 0, 0)])
    with pytest.raises(RecordingError, match="restarts"):
        import_files("robot", [dataset], tmp_path / "b", OPTIONS, strict=True)
