"""The learning CLIs: a user's mistake is one line and exit code 2; nothing is lost."""

import subprocess
import sys

import pytest

from tests.conftest import ROOT


def _run(tool, *args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, str(ROOT / "tools" / tool), *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_generate_writes_a_plot(tmp_path):
    out = tmp_path / "A.png"
    r = _run("generate.py", "--char", "A", "--touch", "short", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000 and "3 strokes" in r.stdout


@pytest.mark.parametrize(
    "tool, args, words",
    [
        ("generate.py", ["--char", "Q"], "available: A, E, F, H, I, K, L, M, N, T, V, W, X, Y, Z"),
        ("generate.py", ["--touch", "brush"], "no touch model 'brush'"),
        ("train.py", ["--data", "/nonexistent/dir"], "no such data folder"),
        ("train.py", ["--model", "Q", "--schedule", "nope"], "unknown schedule 'nope'"),
    ],
)
def test_bad_input_is_one_line(tool, args, words, tmp_path):
    r = _run(tool, *args, "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr


def test_train_reports_a_malformed_recording(dataset, tmp_path):
    import shutil

    data = tmp_path / "data"
    shutil.copytree(dataset / "letters" / "I", data / "letters" / "I")
    bad = data / "letters" / "I" / "I_02.csv"
    rows = bad.read_text().splitlines()
    cells = rows[10].split(",")
    cells[9] = "nan"
    rows[10] = ",".join(cells)
    bad.write_text("\n".join(rows) + "\n")
    out = tmp_path / "models"
    out.mkdir()
    (out / "point_I.pt").write_bytes(b"the user's earlier model")
    r = _run("train.py", "--data", str(data), "--model", "I", "--out", str(out))
    assert r.returncode == 2
    assert "I_02.csv: row 11, column 'fz': value is nan" in r.stderr
    assert (out / "point_I.pt").read_bytes() == b"the user's earlier model"
