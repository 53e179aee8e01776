"""Matplotlib figures without pyplot: no backend is chosen and no global figure state is
kept, so library code can draw on any machine (headless or not) and nothing happens when
a module is imported."""

from __future__ import annotations

import io
import os

from matplotlib.figure import Figure

from hcvae_common.atomic import atomic_write_bytes


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize=(6.0, 4.0), **subplot_kw):
    """(figure, axes) like ``pyplot.subplots``, on a Figure that pyplot does not track."""
    fig = Figure(figsize=figsize)
    axes = fig.subplots(nrows, ncols, **subplot_kw)
    return fig, axes


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 110) -> None:
    """Saves a figure atomically, the format taken from the suffix."""
    buf = io.BytesIO()
    fig.savefig(buf, format=str(path).rsplit(".", 1)[-1], dpi=dpi, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())
