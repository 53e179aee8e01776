"""A tablet's digital ink in: W3C InkML and SVC files (app level), read as the tablet
importer reads a CSV, with the file's own units."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hcvae.demonstrator import letter_recording
from hcvae.device_logs import tablet_log
from hcvae.importers import TabletOptions, import_tablet
from hcvae.ink import read_ink
from hcvae.preprocess import stroke_points
from hcvae.recording import Recording, RecordingError

INK = "http://www.w3.org/2003/InkML"


@pytest.fixture(scope="module")
def letter():
    return letter_recording("A", np.random.default_rng(3))


def _samples(letter):
    """A tablet's samples of the letter: t [ms], x, y [device units, 100 a mm], pressure."""
    text = tablet_log(letter, np.random.default_rng(9), flip_y=False)
    return np.loadtxt(text.splitlines()[1:], delimiter=",")


def _traces(rows):
    """The pen-down runs of the samples."""
    down = rows[:, 3] > 0
    edges = np.flatnonzero(np.diff(np.r_[0, down.astype(int), 0]))
    return [rows[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _inkml(rows, *, x_units=None):
    ET.register_namespace("", INK)
    ink = ET.Element(f"{{{INK}}}ink")
    definitions = ET.SubElement(ink, f"{{{INK}}}definitions")
    context = ET.SubElement(
        definitions, f"{{{INK}}}context", {"{http://www.w3.org/XML/1998/namespace}id": "ctx"}
    )
    fmt = ET.SubElement(context, f"{{{INK}}}traceFormat")
    for name, units in (("X", x_units), ("Y", x_units), ("T", "ms"), ("F", None)):
        attrs = {"name": name, "type": "decimal"} | ({"units": units} if units else {})
        ET.SubElement(fmt, f"{{{INK}}}channel", attrs)
    scale = 0.01 if x_units == "mm" else 1.0  # device units are 0.01 mm
    for trace in _traces(rows):
        e = ET.SubElement(ink, f"{{{INK}}}trace", {"contextRef": "#ctx"})
        e.text = ", ".join(
            f"{float(x) * scale!r} {float(y) * scale!r} {float(t)!r} {float(p)!r}"
            for t, x, y, p in trace
        )
    return ET.tostring(ink, encoding="unicode", xml_declaration=True)


@pytest.mark.parametrize("x_units", [None, "mm"])
def test_inkml_gives_the_letter_its_csv_gives(tmp_path, letter, x_units):
    """The letter's samples as InkML traces give the letter back (its strokes, within the
    tablet's own round trip), and the same recording as the CSV of the ink's samples;
    with units in the traceFormat, they replace --units-per-mm."""
    rows = _samples(letter)
    path = tmp_path / "a.inkml"
    path.write_text(_inkml(rows, x_units=x_units))
    root = ET.fromstring(path.read_text())
    assert root.tag == f"{{{INK}}}ink" and len(root.findall(f"{{{INK}}}trace")) >= 3
    options = TabletOptions(units_per_mm=100 if x_units is None else 7)  # 7: overridden
    got = import_tablet(path, options)
    ours, theirs = stroke_points(Recording(got.data)), stroke_points(Recording(letter))
    assert ours.shape == theirs.shape
    chords = lambda p: p[:, 3:5] - p[:, 0:2]  # noqa: E731
    assert np.abs(chords(ours) - chords(theirs)).max() < 3e-4
    samples, _, _ = read_ink(path)
    csv = tmp_path / "a.csv"
    scale = 100.0 if x_units == "mm" else 1.0
    csv.write_text(
        "t,x,y,p\n"
        + "\n".join(
            ",".join(repr(float(v)) for v in (t, x * scale, y * scale, p)) for t, x, y, p in samples
        )
        + "\n"
    )
    np.testing.assert_allclose(
        import_tablet(csv, TabletOptions(units_per_mm=100)).data, got.data, atol=1e-9
    )


def test_svc_is_read_with_its_pen_state_and_milliseconds(tmp_path, letter):
    rows = _samples(letter)
    lines = [str(len(rows))] + [
        f"{x:.0f} {y:.0f} {t:.0f} {int(p > 0)} 1200 500 {p:.0f}" for t, x, y, p in rows
    ]
    path = tmp_path / "a.svc"
    path.write_text("\n".join(lines) + "\n")
    got = import_tablet(path, TabletOptions(units_per_mm=100))
    assert len(stroke_points(Recording(got.data))) == len(stroke_points(Recording(letter)))


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "<ink xmlns='http://www.w3.org/2003/InkML'><traceFormat><channel name='X'/>"
            "<channel name='Y'/><channel name='T'/></traceFormat></ink>",
            "no <trace> in it",
        ),
        ("<svg/>", "not InkML (its root is <svg>"),
        (
            "<ink xmlns='http://www.w3.org/2003/InkML'><traceFormat><channel name='X'/><channel name='Y'/></traceFormat><trace>1 2</trace></ink>",
            "no T channel",
        ),
        (
            "<ink xmlns='http://www.w3.org/2003/InkML'><traceFormat><channel name='X'/><channel name='Y'/><channel name='T'/></traceFormat><trace>1 2 3, 4 5</trace></ink>",
            "trace 1, point 2: 2 values for the traceFormat's 3 channels",
        ),
        ("<ink", "not InkML"),
    ],
)
def test_a_broken_ink_file_is_one_line_naming_it(tmp_path, text, words):
    path = tmp_path / "bad.inkml"
    path.write_text(text)
    with pytest.raises(RecordingError, match=f"^{path}: .*") as e:
        import_tablet(path, TabletOptions(units_per_mm=100))
    assert words in str(e.value)


@pytest.mark.parametrize("fault", ["duplicates", "mixed", "restart"])
def test_clock_faults_in_ink_as_in_the_csv(tmp_path, letter, fault):
    """A tablet's millisecond clock in an InkML file: repeated stamps and a stretch at
    twice the period give the recording the CSV of the same samples gives; a clock that
    restarts is refused as the CSV's is."""
    rows = _samples(letter)
    if fault == "duplicates":
        rows[:, 0] = np.floor(rows[:, 0] / 10.0) * 10.0  # a 10 ms clock at a 5 ms rate
    elif fault == "mixed":
        keep = np.ones(len(rows), dtype=bool)
        keep[100:300:2] = False
        rows = rows[keep]
    else:
        rows[200:, 0] -= rows[200, 0]
    ink = tmp_path / "a.inkml"
    ink.write_text(_inkml(rows))
    samples, _, _ = read_ink(ink)
    csv = tmp_path / "a.csv"
    csv.write_text(
        "t,x,y,p\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in samples) + "\n"
    )
    options = TabletOptions(units_per_mm=100)
    if fault == "restart":
        for path in (ink, csv):
            with pytest.raises(RecordingError, match="the clock restarts"):
                import_tablet(path, options)
        return
    a, b = import_tablet(csv, options), import_tablet(ink, options)
    np.testing.assert_allclose(b.data, a.data, atol=1e-9)
    assert b.report["clock"] == a.report["clock"] and b.report["clock"]
