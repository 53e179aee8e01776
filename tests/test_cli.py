"""The command-line tools, run as a user runs them: a user's mistake is one line and exit
code 2, nothing already on disk is lost, and what a run writes matches the library."""

import importlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_systems.plan import make_plan

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {
    "run_diagram": "hcvae-run",
    "generate": "hcvae-generate",
    "train": "hcvae-train",
    "show_diagram": "hcvae-show-diagram",
    "reproduce_paper": "hcvae-reproduce",
    "import_recordings": "hcvae-import",
    "inspect_data": "hcvae-inspect",
    "sweep": "hcvae-sweep",
}


def _run(command, *args, env=None):
    """Runs `command` (a module of hcvae_app.commands) as `python -m`, from the repo root."""
    return subprocess.run(
        [sys.executable, "-m", f"hcvae_app.commands.{command}", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env=env,
    )


def _one_error_line(r, words):
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr[-2000:]
    assert "Traceback" not in r.stderr


@pytest.mark.slow  # a subprocess per command, 5-10 s each (make test-slow)
@pytest.mark.parametrize("module, script", COMMANDS.items())
def test_entry_points_and_tools_are_installed(module, script):
    """Each CLI is an installed entry point, and tools/<name>.py runs the same main()."""
    entry = Path(sys.executable).parent / script
    assert entry.is_file(), f"{script} is not installed; pip install -e . installs it"
    r = subprocess.run([str(entry), "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage:" in r.stdout, r.stderr
    tool = subprocess.run(
        [sys.executable, str(ROOT / "tools" / f"{module}.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/",  # the tool needs no sys.path edit and no particular working directory
    )
    assert tool.returncode == 0 and tool.stdout.startswith(f"usage: {module}.py"), tool.stderr


def test_generate_writes_a_plot(tmp_path):
    out = tmp_path / "A.png"
    r = _run("generate", "--char", "A", "--touch", "short", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000 and "3 strokes" in r.stdout


@pytest.mark.parametrize(
    "command, args, words",
    [
        ("generate", ["--char", "q"], "glyphs available: A B C D E F G H I J K L M N O P Q R"),
        ("generate", ["--text", "HI q"], "no stroke-order model for character 'q'"),
        ("generate", ["--text", "  "], "the text is empty"),
        ("generate", ["--text", "HI", "--size-mm", "500"], "it fits at up to"),
        ("generate", ["--touch", "brush"], "no touch model 'brush'"),
        ("train", ["--data", "/nonexistent/dir"], "no such data folder"),
        ("train", ["--model", "Q", "--schedule", "nope"], "unknown schedule 'nope'"),
        ("train", ["--touch-config", "{frames: 10"], "--touch-config is not JSON"),
        ("train", ["--touch-config", "wide"], "nor a network name: shipped, table-1"),
        ("train", ["--touch-config", "[10]"], "--touch-config must be a JSON object"),
        ("train", ["--touch-config", '{"hidden": "wide"}'], "hidden must be an integer"),
        ("train", ["--touch-config", '{"encoder_frames_per_step": 2.5}'], "must be an integer"),
        ("train", ["--touch-config", '{"encoder_frames_per_step": 7}'], "not a multiple"),
        (
            "train",
            ["--method", "dmp", "--touch-config", '{"hidden": 64}'],
            "is for CVAE_traj, not method 'dmp'",
        ),
        ("run_diagram", ["--char", "q"], "no stroke-order model for character 'q'; glyphs"),
        ("run_diagram", ["--text", "HELLO world"], "no stroke-order model for character 'w'"),
        ("run_diagram", ["--text", ""], "the text is empty"),
        ("run_diagram", ["--text", "HELLO WORLD", "--size-mm", "90"], "fits at up to"),
        ("run_diagram", ["--text", "HI", "--size-mm", "-5"], "the letter size must be positive"),
        ("run_diagram", ["--touch", "soft"], "no touch model 'soft'; available"),
        ("run_diagram", ["--tool", "brush"], "unknown tool 'brush'; available: pen, grinder"),
        ("run_diagram", ["--height-offset-mm", "nan"], "--height-offset-mm: expected a number"),
        ("run_diagram", ["--height-offset-mm", "inf"], "outside the accepted range [-10, 10] mm"),
        ("run_diagram", ["--height-offset-mm", "-30"], "height offset -30.0 mm is outside"),
        ("run_diagram", ["--height-offset-mm", "600"], "height offset 600.0 mm is outside"),
        ("show_diagram", ["--char", "?"], "no stroke-order model for character '?'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(command, args, words, tmp_path, capsys):
    """Each CLI's main() in this process (the subprocess tests below run them as a user
    does): one error line, exit 2, no traceback, nothing written."""
    main = importlib.import_module(f"hcvae_app.commands.{command}").main
    out = tmp_path / ("x.svg" if command == "show_diagram" else "x")
    code = main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert not (tmp_path / "x").exists() or command == "train"


@pytest.mark.parametrize(
    "command, args, words",
    [
        ("run_diagram", ["--out", "/proc/forbidden"], "cannot write there"),
        ("run_diagram", ["--height-offset-mm", "nan", "--out", "/tmp/x"], "expected a number"),
        ("show_diagram", ["--out", "/tmp/d.pdf"], "must be .svg or .png"),
    ],
)
def test_bad_input_as_a_user_runs_it(command, args, words):
    """The same, in a fresh process: nothing reaches Drake's C++, no traceback."""
    _one_error_line(_run(command, *args), words)


def test_train_reports_a_malformed_recording(dataset, tmp_path):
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
    r = _run("train", "--data", str(data), "--model", "I", "--out", str(out))
    _one_error_line(r, "I_02.csv: row 11, column 'fz': value is nan")
    assert (out / "point_I.pt").read_bytes() == b"the user's earlier model"


def _path_without_dot(tmp_path) -> dict:
    """An environment whose PATH has this Python's folder but no `dot` and no
    graphviz-pure (as on a machine with neither)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    os.symlink(sys.executable, bin_dir / "python")
    return {**os.environ, "PATH": f"{bin_dir}:/usr/bin:/bin"}


def test_show_diagram_with_no_dot_on_path_uses_the_pip_dot(tmp_path):
    """With no system `dot`, the pip-installed graphviz-pure beside this Python lays the
    diagram out: an SVG of the hierarchy, without root or a system package."""
    env = _path_without_dot(tmp_path)
    assert shutil.which("dot", path=env["PATH"]) is None
    out = tmp_path / "d.svg"
    r = _run("show_diagram", "--char", "T", "--out", str(out), env=env)
    assert r.returncode == 0, r.stderr
    svg = out.read_text()
    assert "<svg" in svg[:500]
    for name in ("stroke_order", "touch", "impedance_dob_controller", "contact_force_reader"):
        assert name in svg, name


def test_run_with_no_layout_program_writes_the_dot_source(tmp_path, monkeypatch):
    """Where no layout program exists at all, a run still completes and writes every
    other file; the diagram is its Graphviz source, with a one-line note."""
    from drake_systems.scenario import Scenario
    from hcvae_app import graphviz
    from hcvae_app.run import simulate

    monkeypatch.setattr(graphviz, "find_dot", lambda: None)
    out = tmp_path / "run"
    result = simulate(
        make_plan(Scenario(char="I", touch="pen-short")), out_dir=out, progress=False, record_html=False,
        duration_s=0.5,
    )  # fmt: skip
    assert (out / "diagram.dot").read_text().startswith("digraph")
    assert not (out / "diagram.svg").exists()
    for name in ("log.csv", "summary.json", "plate.png", "forces.png"):
        assert (out / name).stat().st_size > 500, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["diagram"] == "diagram.dot"
    assert len(summary["notes"]) == 1 and "no Graphviz 'dot' found" in summary["notes"][0]
    assert result.summary["notes"] == summary["notes"]


@pytest.mark.slow  # a whole seeded run through the CLI (make test-slow)
def test_seeded_run_commands_what_generate_letter_generates(tmp_path):
    """`hcvae-run --seed N` draws the letter that generate_letter(seed=N) generates: the
    same stroke points (summary.json) and the same 1 ms command (log.csv)."""
    from drake_systems.station import p_WPlate
    from hcvae.generate import generate_letter
    from hcvae.robot_command import to_robot_command

    out = tmp_path / "seeded"
    r = _run("run_diagram", "--char", "I", "--touch", "short", "--seed", "3", "--no-html",
             "--out", str(out))  # fmt: skip
    assert r.returncode == 0, r.stderr
    letter = generate_letter("I", "short", seed=3)
    summary = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(summary["stroke_points"], letter.points, rtol=0, atol=1e-12)
    assert summary["scenario"]["seed"] == 3
    command = to_robot_command(letter.strokes)
    log = np.genfromtxt(out / "log.csv", delimiter=",", names=True)
    assert len(log) == len(command.t)
    np.testing.assert_allclose(log["t"], command.t, atol=1e-9)
    # log.csv keeps 6 significant digits: 1 um at the plate, 1e-6 N of a newton's force
    np.testing.assert_allclose(log["x_cmd"], command.position[:, 0] + p_WPlate[0], atol=1e-6)
    np.testing.assert_allclose(log["y_cmd"], command.position[:, 1] + p_WPlate[1], atol=1e-6)
    np.testing.assert_allclose(log["fz_cmd"], command.force, atol=1e-5)
    np.testing.assert_array_equal(log["stroke"], command.stroke)
    # and another seed draws another letter
    other = generate_letter("I", "short", seed=4)
    assert np.abs(other.points - letter.points).max() > 1e-4


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, tool",
    [
        (["--char", "A", "--touch", "short"], "pen"),  # `make demo`
        (["--char", "W", "--touch", "grinding-short"], "grinder"),
    ],
)
def test_main_job_end_to_end(args, tool, tmp_path):
    """The main job as a user runs it, every file written, the replay included; the pen
    tracks within the targets of docs/BENCHMARKS.md (force RMSE 0.1 N, position 0.5 mm),
    the grinder, pressing about 3 N, within 0.4 N (0.26-0.27 N measured)."""
    out = tmp_path / "run"
    entry = Path(sys.executable).parent / "hcvae-run"
    r = subprocess.run([str(entry), *args, "--out", str(out)], capture_output=True, text=True,
                       timeout=600, cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert "real-time factor" in r.stdout and "note:" not in r.stdout
    for name in ("log.csv", "summary.json", "diagram.svg", "plate.png", "forces.png"):
        assert (out / name).stat().st_size > 500, name
    assert (out / "replay.html").stat().st_size > 1e6
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["scenario"]["tool"] == tool and s["warnings"] == []
    assert s["force_rmse_n"] < (0.1 if tool == "pen" else 0.4)
    assert s["position_rmse_xy_m"] < 0.5e-3 and s["mark_completeness"] > 0.95


def test_a_failing_layout_program_gives_the_dot_source(tmp_path, monkeypatch):
    """A layout program that exits with an error is treated like a missing one."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from hcvae_app import graphviz

    builder = DiagramBuilder()
    builder.AddSystem(ConstantVectorSource([1.0]))
    diagram = builder.Build()
    monkeypatch.setattr(graphviz, "find_dot", lambda: shutil.which("false"))
    picture = graphviz.write_diagram(diagram, tmp_path / "d.svg")
    assert picture.path == tmp_path / "d.dot" and not (tmp_path / "d.svg").exists()
    assert picture.path.read_text().startswith("digraph")
    assert picture.note.startswith(f"{shutil.which('false')} failed")
    with pytest.raises(ValueError, match="must be .svg or .png"):
        graphviz.write_diagram(diagram, tmp_path / "d.pdf")
