"""No silent garbage (app level): the fit check refuses a touch that does not fit the
letter before anything is simulated, mark precision tells a mark that is the letter from
one that is not, the plate picture holds every mark, and a user's models overlay the
shipped ones."""

import json
import shutil

import numpy as np
import pytest

from drake_systems.plan import make_plan
from drake_systems.signals import Command, Mark, index, size
from hcvae.device_logs import robot_log, wiping_recording
from hcvae.generate import generate_letter
from hcvae.registry import PRETRAINED_DIR, stroke_order_model, touch_model
from hcvae_app.fit import FitError, check_fit
from hcvae_app.marks import MARK_BAND_M, MarkImage, precision
from hcvae_app.metrics import run_warnings

STROKE = np.array([[-0.01, 0.0, 1.0, 0.01, 0.0, 1.0]])  # one 20 mm stroke along x


def _command(xy, fz=1.0, stroke=0):
    c = np.zeros((size(Command), len(xy)))
    c[index(Command, "u")] = xy[:, 0]
    c[index(Command, "v")] = xy[:, 1]
    c[index(Command, "fz")] = fz
    c[index(Command, "stroke")] = stroke
    return c


def _check(command, tool="pen"):
    return check_fit(
        command,
        STROKE,
        half_extent_m=np.array([0.1, 0.1]),
        tool=tool,
        safety_force_n=60.0,
        touch_name="t",
        touch_length_range_m=(0.01, 0.026),
    )


def test_a_touch_along_the_stroke_fits_and_circles_around_it_do_not():
    s = np.linspace(0, 1, 400)
    zigzag = np.c_[-0.01 + 0.02 * s, 0.0015 * np.sin(2 * np.pi * 5 * s)]
    report = _check(_command(zigzag))
    assert report.stray_ratio[0] == pytest.approx(0.075, abs=0.01) and report.notes == []
    circles = np.c_[-0.01 + 0.03 * np.cos(6 * np.pi * s), 0.03 * np.sin(6 * np.pi * s)]
    with pytest.raises(FitError, match="stroke 1 .20 mm. is drawn up to 30 mm away from its line"):
        _check(_command(circles))


def test_force_past_the_tool_or_safety_and_a_drawing_off_the_plate_are_refused():
    line = np.c_[np.linspace(-0.01, 0.01, 50), np.zeros(50)]
    with pytest.raises(FitError, match="up to 8.0 N, over the pen's range of 5 N"):
        _check(_command(line, fz=8.0))
    _check(_command(line, fz=8.0), tool="grinder")  # within the grinder's range
    with pytest.raises(FitError, match="over the safety limit of 60 N"):
        _check(_command(line, fz=70.0), tool="grinder")
    off = line + [0.09, 0.0]
    shifted = STROKE + [0.09, 0, 0, 0.09, 0, 0]
    with pytest.raises(FitError, match="past its usable half-size of 95 mm"):
        check_fit(
            _command(off),
            shifted,
            half_extent_m=np.array([0.1, 0.1]),
            tool="pen",
            safety_force_n=60.0,
            touch_name="t",
            touch_length_range_m=(0.01, 0.026),
        )


def test_every_shipped_letter_and_touch_fits():
    """The shipped touches on the shipped letters pass the check (z = 0 and a seed)."""
    from hcvae.demonstrator import TOUCHES
    from hcvae.letters import LETTERS
    from hcvae.robot_command import to_robot_command

    for touch in TOUCHES:
        tool = "pen" if touch.startswith("pen") else "grinder"
        for char in LETTERS:
            g = generate_letter(char, touch, seed=3)
            cmd = to_robot_command(g.strokes)
            c = np.zeros((size(Command), len(cmd.t)))
            c[index(Command, "u")] = cmd.position[:, 0]
            c[index(Command, "v")] = cmd.position[:, 1]
            c[index(Command, "fz")] = cmd.force
            c[index(Command, "stroke")] = cmd.stroke
            report = check_fit(
                c,
                g.points,
                half_extent_m=np.array([0.1, 0.1]),
                tool=tool,
                safety_force_n=60.0,
                touch_name=touch,
                touch_length_range_m=touch_model(touch).length_range_m,
            )
            assert max(report.stray_ratio) < 0.3, (char, touch, report.stray_ratio)


def _marks(xy, radius=5e-4):
    m = np.zeros((len(xy), size(Mark)))
    m[:, index(Mark, "x")], m[:, index(Mark, "y")] = xy[:, 0], xy[:, 1]
    m[:, index(Mark, "radius")] = radius
    m[:, index(Mark, "amount")] = 1.0
    return m


def test_precision_tells_the_letter_from_circles_and_the_picture_holds_every_mark():
    on_line = _marks(np.c_[np.linspace(-0.01, 0.01, 200), np.zeros(200)])
    spec = MarkImage.covering(on_line)
    assert spec.size_m == pytest.approx(0.06)
    assert precision(spec.rasterize(on_line, "ink"), spec, STROKE) == pytest.approx(1.0)
    phi = np.linspace(0, 2 * np.pi, 2000)
    circle = _marks(np.c_[0.075 * np.cos(phi) - 0.075 + 0.01, 0.075 * np.sin(phi)])
    spec = MarkImage.covering(circle)
    assert spec.size_m >= 0.15 + 2 * 0.01 - 1e-9  # grown to the marks, 10 mm steps
    image = spec.rasterize(circle, "ink")
    assert image.sum() > 0
    value = precision(image, spec, STROKE)
    assert value < 0.1
    warnings = run_warnings({"mark_precision": value, "mark_band_m": MARK_BAND_M})
    assert any("the mark is not the letter" in w for w in warnings)
    assert precision(np.zeros((10, 10)), MarkImage(0.06, 10), STROKE) is None


def test_a_run_that_strays_or_whose_force_runs_away_is_told_so():
    """The numbers of 'W' with grinding-short at 27 times Table II's force gain (the
    loop oscillating, bench_force_tracking): neither can pass silently."""
    wild = {"position_rmse_xy_m": 0.145, "force_rmse_n": 11.5, "mean_force_cmd_n": 3.3}
    wild["contact_fraction"] = 0.11
    warnings = run_warnings(wild)
    assert any("strayed 145.0 mm" in w for w in warnings)
    assert any("RMSE (11.50 N) is over its mean reference (3.30 N)" in w for w in warnings)
    # the shipped letter's own numbers say nothing of the kind
    good = {"position_rmse_xy_m": 0.00015, "force_rmse_n": 0.085, "mean_force_cmd_n": 1.05}
    good["contact_fraction"] = 1.0
    assert run_warnings(good) == []


def test_models_dir_is_searched_before_the_shipped_models(tmp_path):
    """A user's folder with only their letter: the touch comes from the shipped set; the
    other letters too."""
    user = tmp_path / "mine"
    user.mkdir()
    shutil.copy(PRETRAINED_DIR / "point_I.pt", user / "point_I.pt")
    assert stroke_order_model("I", user).checkpoint.path == str(user / "point_I.pt")
    assert stroke_order_model("A", user).checkpoint.path == str(PRETRAINED_DIR / "point_A.pt")
    assert touch_model("short", user).checkpoint.path == str(PRETRAINED_DIR / "touch_pen-short.pt")
    letter = generate_letter("I", "pen-short", model_dir=user)
    assert len(letter.strokes) == 1


@pytest.mark.slow
def test_the_wiping_case_end_to_end_is_refused_before_simulating(tmp_path, capsys):
    """A real-data case: wiping circles 150 mm across at 5-30 N, taught on a
    robot, imported, trained as a pen touch: drawing the shipped 'A' with it exits 2 with
    the mismatch named, and simulates nothing."""
    from hcvae_app.commands.import_recordings import main as import_main
    from hcvae_app.commands.run_diagram import main as run_main
    from hcvae_app.commands.train import main as train_main

    rng = np.random.default_rng(0)
    logs = tmp_path / "logs"
    logs.mkdir()
    for i in range(3):
        text, _ = robot_log(wiping_recording(rng), rng, tilt_deg=5.0, wrench_frame="tool")
        (logs / f"wipe_{i}.csv").write_text(text)
    data = tmp_path / "data" / "touch" / "wipe"
    assert (
        import_main(
            ["robot", str(logs), "--out", str(data), "--wrench-frame", "tool", "--tool", "pen"]
        )
        == 0
    )
    models = tmp_path / "models"
    assert (
        train_main(
            [
                "--data",
                str(data.parent.parent),
                "--out",
                str(models),
                "--steps",
                "100",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    capsys.readouterr()
    out = tmp_path / "run"
    code = run_main(
        ["--char", "A", "--touch", "wipe", "--models", str(models), "--out", str(out), "--no-html"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "touch 'wipe' does not fit this letter" in err[0] and "away from its line" in err[0]
    assert not (out / "log.csv").exists()


@pytest.mark.slow
def test_a_user_touch_with_the_shipped_letters_runs_and_lists_its_checkpoints(dataset, tmp_path):
    """A touch trained on the user's recordings draws a shipped letter; summary.json
    names both checkpoints, and the mark is the letter."""
    from drake_systems.scenario import Scenario
    from hcvae.pipeline import train_models
    from hcvae_app.run import simulate

    data = tmp_path / "data"
    shutil.copytree(dataset / "touch" / "pen-short", data / "touch" / "my-touch")
    models = tmp_path / "models"
    train_models(out_dir=models, data_dir=data, tool="pen", steps=600, progress=False)
    result = simulate(
        make_plan(Scenario(char="A", touch="my-touch", model_dir=str(models))),
        out_dir=tmp_path / "run",
        record_html=False,
        progress=False,
    )
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["checkpoints"] == {
        "stroke_order": str(PRETRAINED_DIR / "point_A.pt"),
        "stroke_orders": [str(PRETRAINED_DIR / "point_A.pt")],
        "touch": str(models / "touch_my-touch.pt"),
    }
    assert s["scenario"]["tool"] == "pen"
    assert result.summary["mark_precision"] > 0.9 and result.summary["mark_completeness"] > 0.9


def test_a_checkpoint_with_no_tool_and_no_telling_name_is_an_error(tmp_path):
    """An older checkpoint that records no tool, under a name that implies none: the run
    asks for --tool instead of drawing with a silent pen."""
    import io

    import torch

    from drake_systems.scenario import Scenario

    payload = torch.load(PRETRAINED_DIR / "touch_pen-short.pt", weights_only=True)
    payload.pop("tool")
    payload["name"] = "mystery"
    buf = io.BytesIO()
    torch.save(payload, buf)
    (tmp_path / "touch_mystery.pt").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match=r"records no tool; give tool: pen or grinder \(--tool\)"):
        make_plan(Scenario(touch="mystery", model_dir=str(tmp_path)))
    plan = make_plan(Scenario(touch="mystery", tool="grinder", model_dir=str(tmp_path)))
    assert plan.tool.name == "grinder"
    assert touch_model("mystery", tmp_path).tool is None
    assert touch_model("pen-short").tool == "pen"  # the shipped ones record theirs
