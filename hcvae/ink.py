"""A tablet's digital ink: W3C InkML (the standard) and the SVC text files of signature and
handwriting sets (x, y, time, pen state, azimuth, altitude, pressure), read as the tablet
importer's samples: time, x, y and pressure, 0 with the pen up.

InkML's channels are named by its ``traceFormat`` (X, Y, T and F or another pressure
channel); their units, where the file gives them, replace the importer's flags. Between
two traces the pen is up: a sample of no pressure is put at the end of each trace.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from hcvae.recording import RecordingError

INK_SUFFIXES = (".inkml", ".svc")
_MM_PER = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "pt": 25.4 / 72}
_S_PER = {"s": 1.0, "ms": 1e-3}
_PRESSURE = ("F", "P", "FORCE", "PRESSURE")


def is_ink(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() in INK_SUFFIXES


def read_ink(path: str | os.PathLike):
    """The samples of an ink file: ((N, 4) rows of t, x, y, p in the file's units, their
    numbers (the point's line or index, for errors), and the units the file states:
    {"units_per_mm": ..., "seconds_per_unit": ...} where it states them).

    Raises:
        RecordingError: unreadable, or no pen trace in it, naming the file.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise RecordingError(
            f"{path}: cannot read it ({getattr(e, 'strerror', None) or e})"
        ) from None
    if path.suffix.lower() == ".svc":
        return _read_svc(path, text)
    return _read_inkml(path, text)


def _read_svc(path: Path, text: str):
    lines = [line for line in text.splitlines() if line.strip()]
    try:
        count = int(lines[0].split()[0])
        rows = np.array([[float(v) for v in line.split()[:7]] for line in lines[1 : 1 + count]])
    except (IndexError, ValueError):
        raise RecordingError(
            f"{path}: not an SVC file (a point count, then x y time button azimuth altitude "
            "pressure per line)"
        ) from None
    if rows.ndim != 2 or rows.shape[1] < 7 or len(rows) < 2:
        raise RecordingError(f"{path}: an SVC file needs 7 numbers on each of 2 or more lines")
    x, y, t, button, pressure = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 6]
    p = np.where(button > 0, np.maximum(pressure, 1.0), 0.0)
    return np.c_[t, x, y, p], np.arange(2, 2 + len(rows)), {"seconds_per_unit": 1e-3}


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _read_inkml(path: Path, text: str):
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise RecordingError(f"{path}: not InkML ({e})") from None
    if _local(root.tag) != "ink":
        raise RecordingError(f"{path}: not InkML (its root is <{_local(root.tag)}>, not <ink>)")
    fmt = next((e for e in root.iter() if _local(e.tag) == "traceFormat"), None)
    channels = (
        [(c.get("name", "").upper(), c.get("units")) for c in fmt if _local(c.tag) == "channel"]
        if fmt is not None
        else [("X", None), ("Y", None)]
    )
    names = [n for n, _ in channels]
    for needed in ("X", "Y", "T"):
        if needed not in names:
            raise RecordingError(
                f"{path}: the traceFormat has no {needed} channel (channels: {', '.join(names)})"
            )
    pressure = next((names.index(n) for n in _PRESSURE if n in names), None)
    units = dict(channels)
    stated = {}
    if units["X"] in _MM_PER:
        stated["units_per_mm"] = 1.0 / _MM_PER[units["X"]]
    if units["T"] in _S_PER:
        stated["seconds_per_unit"] = _S_PER[units["T"]]
    rows, numbers, lifts = [], [], []
    for k, trace in enumerate(e for e in root.iter() if _local(e.tag) == "trace"):
        points = [p.split() for p in (trace.text or "").split(",") if p.strip()]
        for j, point in enumerate(points):
            try:
                values = [float(v) for v in point]
            except ValueError:
                raise RecordingError(
                    f"{path}: trace {k + 1}, point {j + 1}: {' '.join(point)!r} is not numbers"
                ) from None
            if len(values) != len(names):
                raise RecordingError(
                    f"{path}: trace {k + 1}, point {j + 1}: {len(values)} values for the "
                    f"traceFormat's {len(names)} channels"
                )
            p = values[pressure] if pressure is not None else 1.0
            rows.append(
                (values[names.index("T")], values[names.index("X")], values[names.index("Y")], p)
            )
            numbers.append(k + 1)
        if points:  # the pen is lifted after each trace, where its last point is
            lifts.append(len(rows))
            rows.append(rows[-1][:3] + (0.0,))
            numbers.append(k + 1)
    if not rows:
        raise RecordingError(f"{path}: no <trace> in it")
    out = np.asarray(rows, dtype=float)
    # each lift half-way in time to the next trace (after the last one, a typical step on)
    step = float(np.median(np.diff(out[:, 0]))) if len(out) > 2 else 0.0
    for i in lifts:
        later = out[i + 1, 0] if i + 1 < len(out) else out[i, 0] + 2 * step
        out[i, 0] = 0.5 * (out[i - 1, 0] + later) if later > out[i - 1, 0] else out[i - 1, 0] + step
    return out, np.asarray(numbers), stated
