"""Runs and spacing along sampled signals: where a pen is down, which line is being
drawn, which samples of a path to keep."""

from __future__ import annotations

import math

import numpy as np


def true_runs(on: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of True in the boolean samples `on`."""
    edges = np.flatnonzero(np.diff(np.r_[0, np.asarray(on).astype(np.int8), 0]))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def value_runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of each run of equal values in `values` (e.g. a log's `stroke`)."""
    values = np.asarray(values)
    if len(values) == 0:
        return []
    edges = np.r_[0, np.flatnonzero(values[1:] != values[:-1]) + 1, len(values)]
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def spaced(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of the samples of the path `points` (K, d) kept `spacing` apart along it,
    its ends always."""
    keep, last = [0], points[0]
    for k in range(1, len(points) - 1):
        if math.dist(points[k], last) >= spacing:
            keep.append(k)
            last = points[k]
    if len(points) > 1:
        keep.append(len(points) - 1)
    return np.asarray(keep)
