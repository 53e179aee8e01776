"""The recording format: round trip and validation errors that name file, row and column."""

import numpy as np
import pytest

from hcvae.recording import COLUMNS, RecordingError, load_recording, save_recording


def _data(n=20, period=0.008):
    data = np.zeros((n, len(COLUMNS)))
    data[:, 0] = np.arange(n) * period
    data[:, 1] = np.linspace(0, 0.01, n)
    return data


HEADER = ",".join(COLUMNS)


def _write(path, rows, header=HEADER):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def test_round_trip(tmp_path):
    data = _data()
    save_recording(tmp_path / "r.csv", data)
    rec = load_recording(tmp_path / "r.csv")
    np.testing.assert_allclose(rec.data, data, rtol=1e-6, atol=1e-12)
    assert rec.period == pytest.approx(0.008)


def test_columns_in_another_order_are_accepted(tmp_path):
    data = _data()
    order = list(reversed(COLUMNS))
    path = _write(tmp_path / "r.csv", data[:, [COLUMNS.index(c) for c in order]], ",".join(order))
    np.testing.assert_allclose(load_recording(path).data, data)


@pytest.mark.parametrize(
    "mutate, row, column, words",
    [
        (lambda d: d.__setitem__((5, 9), np.nan), 7, "fz", "nan"),
        (lambda d: d.__setitem__((3, 2), np.inf), 5, "y", "inf"),
        (lambda d: d.__setitem__((8, 0), d[7, 0]), 10, "t", "does not increase"),
        (lambda d: d.__setitem__((slice(12, None), 0), d[12:, 0] + 0.004), 14, "t", "irregular"),
    ],
)
def test_bad_values_name_file_row_and_column(tmp_path, mutate, row, column, words):
    data = _data()
    mutate(data)
    path = _write(tmp_path / "bad.csv", data)
    with pytest.raises(RecordingError) as e:
        load_recording(path)
    msg = str(e.value)
    assert "bad.csv" in msg and f"row {row}" in msg and f"column '{column}'" in msg
    assert words in msg.lower()


def test_missing_column(tmp_path):
    cols = [c for c in COLUMNS if c != "mz"]
    path = _write(tmp_path / "m.csv", _data()[:, :-1], ",".join(cols))
    with pytest.raises(RecordingError, match=r"m\.csv: row 1, column 'mz': missing column"):
        load_recording(path)


def test_empty_files(tmp_path):
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(RecordingError, match="empty file"):
        load_recording(tmp_path / "e.csv")
    (tmp_path / "h.csv").write_text(",".join(COLUMNS) + "\n")
    with pytest.raises(RecordingError, match="no samples"):
        load_recording(tmp_path / "h.csv")


def test_not_a_number(tmp_path):
    rows = [[str(v) for v in r] for r in _data()]
    rows[4][3] = "abc"
    path = _write(tmp_path / "s.csv", rows)
    with pytest.raises(RecordingError, match=r"row 6, column 'z': not a number"):
        load_recording(path)
