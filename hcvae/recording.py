"""The recording format: one CSV per demonstration, one row per sample.

Columns (SI units), in this order:

    t, x, y, z, roll, pitch, yaw, fx, fy, fz, mx, my, mz

- ``t`` [s]: sample time, strictly increasing, at a regular period (the paper's motion
  capture and force sensor record every 8 ms).
- ``x, y, z`` [m]: the tool tip in the work-surface frame W. The surface is the plane z = 0,
  with z pointing up, out of the surface.
- ``roll, pitch, yaw`` [rad]: the tool orientation in W (intrinsic X-Y-Z Euler angles).
- ``fx, fy, fz`` [N]: the force the tool applies to the surface, expressed in W, with the
  sign of ``fz`` flipped so that **pressing is positive**; ``fx, fy`` are the tangential
  (friction) components.
- ``mx, my, mz`` [N·m]: the moment of that force about the sensor origin (W's origin).

These are the 12 position+force channels that the paper records with OptiTrack and a
6-axis force sensor. A recording from real equipment needs only to be written in this
layout; `load_recording` checks it and names the file, row and column of any problem.
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcvae_common.atomic import atomic_write_text

COLUMNS: tuple[str, ...] = (
    "t",
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "fx",
    "fy",
    "fz",
    "mx",
    "my",
    "mz",
)
CHANNEL = {name: i for i, name in enumerate(COLUMNS)}
# A period may vary by this fraction of the median period before the file is rejected.
PERIOD_TOLERANCE = 0.2


class RecordingError(ValueError):
    """A malformed recording. The message names the file, row and column."""


@dataclass(frozen=True)
class Recording:
    """One demonstration: `data` is (T, 13) in `COLUMNS` order."""

    data: np.ndarray
    source: str = "<memory>"

    @property
    def t(self) -> np.ndarray:
        return self.data[:, 0]

    def channel(self, name: str) -> np.ndarray:
        return self.data[:, CHANNEL[name]]

    @property
    def period(self) -> float:
        return float(np.median(np.diff(self.t)))


def _fail(path: str, row: int | None, column: str | None, message: str) -> RecordingError:
    where = path
    if row is not None:
        where += f": row {row}"
    if column is not None:
        where += f", column '{column}'"
    return RecordingError(f"{where}: {message}")


def load_recording(path: str | os.PathLike) -> Recording:
    """Reads and validates one recording.

    Rows are numbered as in the file, the header being row 1.

    Raises:
        RecordingError: missing columns, an empty file, a non-number, NaN or inf,
            non-increasing time, or an irregular sample period.
    """
    path = str(path)
    try:
        with open(path, newline="") as f:
            text = f.read()
    except OSError as e:
        raise RecordingError(f"{path}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise RecordingError(
            f"{path}: not a text CSV file (byte {e.start} is not UTF-8 text)"
        ) from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None or not any(h.strip() for h in header):
        raise _fail(
            path, None, None, "empty file (expected a header row: " + ",".join(COLUMNS) + ")"
        )
    header = [h.strip() for h in header]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise _fail(path, 1, missing[0], f"missing column(s) {', '.join(missing)}")
    index = [header.index(c) for c in COLUMNS]
    rows = []
    for row_number, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        values = []
        for name, i in zip(COLUMNS, index, strict=True):
            if i >= len(row):
                raise _fail(path, row_number, name, "missing value")
            try:
                v = float(row[i])
            except ValueError:
                raise _fail(path, row_number, name, f"not a number: {row[i]!r}") from None
            if not math.isfinite(v):
                raise _fail(path, row_number, name, f"value is {row[i].strip()}")
            values.append(v)
        rows.append((row_number, values))
    if not rows:
        raise _fail(path, None, None, "empty file (a header but no samples)")
    if len(rows) < 2:
        raise _fail(path, rows[0][0], None, "a single sample is not a trajectory")
    data = np.array([v for _, v in rows], dtype=float)
    dt = np.diff(data[:, 0])
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = bad[0] + 1
        raise _fail(
            path, rows[k][0], "t", f"time does not increase ({data[k - 1, 0]} then {data[k, 0]})"
        )
    period = float(np.median(dt))
    irregular = np.flatnonzero(np.abs(dt - period) > PERIOD_TOLERANCE * period)
    if irregular.size:
        k = irregular[0] + 1
        raise _fail(
            path,
            rows[k][0],
            "t",
            f"irregular sample period: {dt[k - 1] * 1e3:.3f} ms against a median of {period * 1e3:.3f} ms",
        )
    return Recording(data=data, source=path)


def save_recording(path: str | os.PathLike, data: np.ndarray) -> None:
    """Writes (T, 13) `data` in `COLUMNS` order, atomically."""
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(COLUMNS):
        raise ValueError(f"expected (T, {len(COLUMNS)}) data, got {data.shape}")
    buf = io.StringIO()
    buf.write(",".join(COLUMNS) + "\n")
    np.savetxt(buf, data, delimiter=",", fmt="%.7g")
    atomic_write_text(path, buf.getvalue())


def load_folder(folder: str | os.PathLike) -> list[Recording]:
    """Loads every ``*.csv`` in `folder`, sorted by name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RecordingError(f"{folder}: not a folder of recordings")
    files = sorted(folder.glob("*.csv"))
    if not files:
        raise RecordingError(f"{folder}: no .csv recordings in this folder")
    return [load_recording(f) for f in files]
