"""The small-text bench's bookkeeping (bench/bench_legibility.py): how a case is named,
and what counts as illegible and as the worst margin. (The reader is tested in
test_text.py; the bench simulates the 36 glyphs at each size.)"""

import math

import pytest


@pytest.fixture(scope="module")
def bench(load_bench):
    return load_bench("bench_legibility")


def test_a_case_is_a_size_and_a_touch(bench):
    assert bench.parse_cases("25:pen-short, 15.5:grinding-long") == [
        (25.0, "pen-short"),
        (15.5, "grinding-long"),
    ]
    for bad in ("pen-short", "25", "0:pen-short", "x:pen-short", "nan:pen-short", "25:"):
        with pytest.raises(ValueError, match="SIZE_MM:TOUCH"):
            bench.parse_cases(bad)


def test_bad_arguments_are_one_line_and_exit_2(bench, tmp_path, capsys):
    out = tmp_path / "legibility.json"
    assert bench.main(["--cases", "20:no-such-touch", "--out", str(out)]) == 2
    assert bench.main(["--chunk", "0", "--out", str(out)]) == 2
    # 36 characters in one text at 60 mm do not fit the plate
    assert bench.main(["--cases", "60:pen-short", "--chunk", "36", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "unknown touch 'no-such-touch'" in err[0]
    assert "does not fit" in err[2], err[2]
    assert not out.exists()


def _row(char, read_as, ratio, legible, drawn_legible=None):
    reading = {"read_as": read_as, "runner_up": "M", "ratio": ratio, "legible": legible}
    drawn = dict(reading, legible=legible if drawn_legible is None else drawn_legible)
    return {"char": char, "centreline": reading, "as_drawn": drawn}


def test_illegible_glyphs_and_the_worst_margin_read(bench):
    rows = [
        _row("A", "A", 0.6, True),
        _row("H", "H", 0.87, False, drawn_legible=False),  # itself, but within the margin
        _row("J", "U", 0.7, False),  # read as another: counted, not in the worst ratio
        {"char": "I", "centreline": None, "as_drawn": None},  # no mark
    ]
    s = bench.summarize(rows)
    assert s["centreline"]["illegible"] == 3 and s["centreline"]["illegible_glyphs"] == "HJI"
    assert s["centreline"]["worst_glyph"] == "H" and math.isclose(
        s["centreline"]["worst_ratio"], 0.87
    )
    assert bench.summarize([rows[3]])["as_drawn"] == {
        "illegible": 1,
        "illegible_glyphs": "I",
        "worst_ratio": None,
        "worst_glyph": None,
    }


def test_a_tie_at_zero_distance_is_a_ratio_of_one_and_stays_json(bench):
    import json

    from hcvae_app.legibility import Reading

    tie = bench._reading(Reading("O", 0.0, "0", 0.0), False)
    assert tie == {"read_as": "O", "runner_up": "0", "ratio": 1.0, "legible": False}
    assert json.loads(json.dumps(tie, allow_nan=False)) == tie
    assert bench._reading(Reading("O", 1.0, "0", 4.0), True)["ratio"] == 0.25
