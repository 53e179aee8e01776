"""The data report and what training does with it (model level): strokes that disagree
are left out and named, a touch that is no line is flagged, forces past the tool's range
are warned about, a touch with no tool is an error, and checkpoints record their tool."""

import json
import shutil

import numpy as np
import pytest

from hcvae.checkpoint import load_checkpoint
from hcvae.data_report import inspect_model
from hcvae.demonstrator import TOUCH_STYLES, letter_recording, touch_recording
from hcvae.device_logs import wiping_recording
from hcvae.importers import IMPORT_RECORD
from hcvae.pipeline import inspect_data, train_models
from hcvae.recording import CHANNEL, Recording, RecordingError, load_folder, save_recording
from hcvae_app.commands.inspect_data import main as inspect_main
from hcvae_app.commands.train import main as train_main


def _letters(char, n, seed=0):
    rng = np.random.default_rng(seed)
    return [Recording(letter_recording(char, rng), f"{char}_{i}.csv") for i in range(n)]


def _split_last_stroke(data):
    """The recording with its last stroke's pen lifted half-way: one stroke more."""
    data = data.copy()
    on = np.flatnonzero(data[:, CHANNEL["fz"]] > 0.25)
    last = on[on > on[np.flatnonzero(np.diff(on) > 1)[-1]]]
    mid = last[len(last) // 2]
    data[mid - 8 : mid + 8, CHANNEL["fz"]] = 0.0
    return data


def test_the_shipped_kind_of_data_passes_without_a_warning(dataset):
    reports = inspect_data(dataset)
    assert {(r.group, r.name) for r in reports} == {
        ("letters", "A"),
        ("letters", "I"),
        ("touch", "pen-short"),
        ("touch", "grinding-short"),
    }
    for r in reports:
        assert r.warnings == [] and r.errors == [], (r.name, r.warnings, r.errors)
        assert len(r.usable) == len(r.files)
    touch = next(r for r in reports if r.name == "pen-short")
    line = touch.files[0].segments[0]
    style = TOUCH_STYLES["pen-short"]
    assert style.length_range_m[0] * 0.9 < line["chord_m"] < style.length_range_m[1] * 1.1
    assert 0.5 * style.across_m < line["across_m"] < 1.5 * style.across_m
    assert abs(line["cycles"] - style.cycles) <= 1
    assert touch.tool == "pen"


def test_stroke_counts_that_vary_leave_the_odd_files_out_and_name_them():
    recs = _letters("A", 5)
    # one repetition written with the crossbar in two pieces: the pen lifted half-way
    data = _split_last_stroke(recs[2].data)
    recs[2] = Recording(data, "A_2.csv")
    report = inspect_model("letters", "A", recs)
    assert report.stroke_count == 3
    assert "A_2.csv" not in report.usable and len(report.usable) == 4
    assert any("stroke counts vary" in w and "A_2.csv (4)" in w for w in report.warnings)
    assert report.errors == []


def test_curved_strokes_are_split_into_lines():
    recs = _letters("L", 3)
    bent = []
    for r in recs:  # bend every stroke into an arc bulging 30 % of its length
        d = r.data.copy()
        fz = d[:, CHANNEL["fz"]]
        on = fz > 0.25
        edges = np.flatnonzero(np.diff(np.r_[0, on.astype(int), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            xy = d[a:b, [CHANNEL["x"], CHANNEL["y"]]]
            chord = xy[-1] - xy[0]
            normal = np.array([-chord[1], chord[0]])
            s = np.linspace(0, 1, b - a)
            d[a:b, CHANNEL["x"]] += 1.2 * np.sin(np.pi * s) * normal[0]
            d[a:b, CHANNEL["y"]] += 1.2 * np.sin(np.pi * s) * normal[1]
        bent.append(Recording(d, r.source))
    report = inspect_model("letters", "L", bent)
    # a curved stroke is no longer a problem: it is split into lines through via points
    assert report.lines_per_stroke[0] > 1 and report.lines_per_stroke[1] > 1
    assert inspect_model("letters", "L", recs).lines_per_stroke == [1, 1]


def test_a_circular_touch_and_a_hard_press_are_flagged():
    rng = np.random.default_rng(0)
    wipes = [Recording(wiping_recording(rng), f"w{i}.csv") for i in range(3)]
    report = inspect_model("touch", "wipe", wipes, tool="pen")
    assert any("not a line drawn with a touch" in w for w in report.warnings)
    assert any("exceed the pen's range" in w for w in report.warnings)
    assert report.errors == []  # training can run; the run refuses to draw with it


def test_training_cannot_work_without_two_letters_or_without_contact(tmp_path):
    one = inspect_model("letters", "A", _letters("A", 1))
    assert one.errors and "at least 2" in one.errors[0]
    rec = _letters("A", 2)
    flat = [
        Recording(np.c_[r.data[:, :9], np.zeros(len(r.data)), r.data[:, 10:]], r.source)
        for r in rec
    ]
    none = inspect_model("letters", "A", flat)
    assert none.errors and all(not f.usable for f in none.files)
    assert any("no contact" in w for w in none.warnings)


def _copy_touch(dataset, tmp_path, name):
    data = tmp_path / "data"
    shutil.copytree(dataset / "touch" / "pen-short", data / "touch" / name)
    return data


def test_a_touch_with_no_known_tool_is_an_error(dataset, tmp_path, capsys):
    data = _copy_touch(dataset, tmp_path, "mine")
    out = tmp_path / "models"
    code = train_main(["--data", str(data), "--model", "mine", "--out", str(out), "--steps", "3"])
    err = capsys.readouterr().err
    assert code == 2 and "touch 'mine'" in err and "no tool known" in err and "--tool" in err
    assert not list(out.glob("*.pt"))


@pytest.mark.slow  # two trainings, 16 s: the slowest test of the fast suite
def test_the_tool_goes_into_the_checkpoint(dataset, tmp_path):
    data = _copy_touch(dataset, tmp_path, "mine")
    out = tmp_path / "models"
    summary = train_models(
        out_dir=out, data_dir=data, models="mine", tool="grinder", steps=3, progress=False
    )
    checkpoint = load_checkpoint(out / "touch_mine.pt")
    assert checkpoint.tool == "grinder" and summary["models"][0]["tool"] == "grinder"
    assert checkpoint.provenance["schedule"]["steps"] == 3
    assert checkpoint.provenance["data_report"]["recordings"] == 9
    # the import record's tool is used where no --tool is given; a 3-step model misses its
    # targets, so it replaces the one there only with force
    (data / "touch" / "mine" / IMPORT_RECORD).write_text(json.dumps({"tool": "pen"}))
    summary = train_models(out_dir=out, data_dir=data, models="mine", steps=3, progress=False)
    assert load_checkpoint(out / "touch_mine.pt").tool == "grinder"
    assert [k["name"] for k in summary["kept"]] == ["mine"]
    train_models(out_dir=out, data_dir=data, models="mine", steps=3, progress=False, force=True)
    assert load_checkpoint(out / "touch_mine.pt").tool == "pen"


def test_training_prints_the_warnings_and_trains_on_the_usable_files(dataset, tmp_path, capsys):
    data = tmp_path / "data"
    shutil.copytree(dataset / "letters" / "A", data / "letters" / "A")
    odd = _split_last_stroke(load_folder(data / "letters" / "A")[0].data)  # 4 strokes
    save_recording(data / "letters" / "A" / "A_99.csv", odd)
    out = tmp_path / "m"
    assert train_main(["--data", str(data), "--model", "A", "--out", str(out), "--steps", "5"]) == 0
    err = capsys.readouterr().err
    assert "warning: letters/A: stroke counts vary" in err and "A_99.csv (4)" in err
    checkpoint = load_checkpoint(out / "point_A.pt")
    assert checkpoint.provenance["recordings"] == 6  # the dataset's 6, not the odd one
    summary = json.loads((out / "training_summary.json").read_text())
    assert any("stroke counts vary" in w for w in summary["data_warnings"]["A"])


def test_inspect_cli_writes_the_report_and_exits_2_only_where_training_cannot_work(
    dataset, tmp_path, capsys
):
    out = tmp_path / "report"
    assert inspect_main([str(dataset), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "letter A: 6 of 6 recordings usable, 3 strokes" in printed
    assert "touch pen-short: 9 of 9 recordings usable, tool pen" in printed
    assert {p.name for p in out.iterdir()} == {
        "data_report.json",
        "letters_A.png",
        "letters_I.png",
        "touch_pen-short.png",
        "touch_grinding-short.png",
    }
    # one model's folder on its own
    assert inspect_main([str(dataset / "touch" / "grinding-short"), "--out", str(out)]) == 0
    assert "touch grinding-short" in capsys.readouterr().out
    # a letter with a single recording cannot train
    lonely = tmp_path / "lonely" / "letters" / "A"
    lonely.mkdir(parents=True)
    shutil.copy(sorted((dataset / "letters" / "A").glob("*.csv"))[0], lonely)
    assert inspect_main([str(lonely.parent.parent), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at least 2" in err[0]
    # a folder of recordings that is not in letters/ or touch/ has no known kind
    loose = tmp_path / "loose"
    loose.mkdir()
    shutil.copy(sorted((dataset / "letters" / "A").glob("*.csv"))[0], loose)
    with pytest.raises(RecordingError, match="must sit in letters/ or touch/"):
        inspect_data(loose)


def test_a_touch_file_from_the_demonstrator_matches_its_style_across_tools():
    rng = np.random.default_rng(1)
    for name in ("grinding-long", "pen-long"):
        style = TOUCH_STYLES[name]
        recs = [Recording(touch_recording(style, 45.0, rng), f"{name}_{i}.csv") for i in range(3)]
        report = inspect_model("touch", name, recs, tool="grinder" if "grinding" in name else "pen")
        assert report.warnings == [], report.warnings
        lines = [f.segments[0] for f in report.files]
        if style.along_m > style.across_m:
            assert all(s["along_m"] > s["across_m"] for s in lines)
        else:
            assert all(s["across_m"] > s["along_m"] for s in lines)
