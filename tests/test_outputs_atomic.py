"""A run's folder is one unit (app level): an interrupted or failed write leaves the
earlier folder exactly as it was, a refused run creates nothing, and a new run replaces
the old one whole."""

import os
from pathlib import Path

import pytest

from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae_app import outputs
from hcvae_app.run import simulate
from hcvae_common.atomic import check_writable_dir, staged_folder


def _snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_staged_folder_replaces_the_old_one_whole_or_not_at_all(tmp_path):
    target = tmp_path / "run"
    with staged_folder(target) as stage:
        (stage / "a.txt").write_text("first")
        (stage / "b.txt").write_text("first")
    assert _snapshot(target) == {"a.txt": b"first", "b.txt": b"first"}
    with pytest.raises(KeyboardInterrupt), staged_folder(target) as stage:
        (stage / "a.txt").write_text("second")
        raise KeyboardInterrupt
    assert _snapshot(target) == {"a.txt": b"first", "b.txt": b"first"}
    with staged_folder(target) as stage:
        (stage / "c.txt").write_text("third")
    assert _snapshot(target) == {"c.txt": b"third"}  # the old files do not linger
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no stage left behind
    # a swap cut between its two renames: the old folder is put back by the next one
    os.rename(target, tmp_path / ".run.abc.old")
    with pytest.raises(RuntimeError), staged_folder(target):
        raise RuntimeError("interrupted again")
    assert _snapshot(target) == {"c.txt": b"third"}


def test_the_output_folder_is_checked_without_creating_it(tmp_path):
    assert check_writable_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError, match="--out .*file: a file is there"):
        check_writable_dir(tmp_path / "file")


@pytest.fixture(scope="module")
def plan_I():
    return make_plan(Scenario(char="I", touch="short"))


def test_an_interrupted_run_leaves_the_earlier_folder_as_it_was_at_every_write(
    plan_I, tmp_path, monkeypatch
):
    """A first run writes the folder; then a second run is interrupted at each of its
    file writes in turn (the writer raises after N files): every time, the folder holds
    the first run's files, byte for byte, and nothing else."""
    out = tmp_path / "run"
    simulate(plan_I, out_dir=out, progress=False, record_html=False, duration_s=0.5)
    before = _snapshot(out)
    assert {"scenario.yaml", "log.csv", "summary.json", "plate.png", "forces.png"} <= set(before)
    written = []
    real = {name: getattr(outputs, name) for name in ("atomic_write_text", "save_figure")}

    def counting(name):
        def write(*args, **kwargs):
            if len(written) >= limit:
                raise KeyboardInterrupt
            written.append(name)
            return real[name](*args, **kwargs)

        return write

    for name in real:
        monkeypatch.setattr(outputs, name, counting(name))
    for limit in range(5):  # 3 texts and 2 pictures: cut before each of them
        written.clear()
        with pytest.raises(KeyboardInterrupt):
            simulate(plan_I, out_dir=out, progress=False, record_html=False, duration_s=0.6)
        assert _snapshot(out) == before, limit
        assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
        assert len(written) == limit
    limit = 99  # uninterrupted: the new run replaces the folder
    simulate(plan_I, out_dir=out, progress=False, record_html=False, duration_s=0.6)
    assert _snapshot(out).keys() == before.keys() and _snapshot(out) != before


def test_a_refused_run_creates_nothing(tmp_path):
    from hcvae_app.commands.run_diagram import main

    out = tmp_path / "deep" / "run"
    assert main(["--char", "I", "--work-piece", "3,0,0", "--out", str(out)]) == 2
    assert not (tmp_path / "deep").exists()
