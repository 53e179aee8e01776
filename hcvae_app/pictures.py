"""Pictures of a run: the plate's mark and the force profile (pyplot-free Figures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_systems.signals import StrokePoint
from hcvae_common.figures import new_figure


def draw_mark(ax, image, extent_m, mode: str, vmax: float | None = None):
    """Draws a mark map: ink coverage (pen), or removed depth in µm (grinding tool) up to
    `vmax` metres (default: the image's deepest point)."""
    extent = tuple(v * 1e3 for v in extent_m)
    if mode == "ink":
        return ax.imshow(image, origin="lower", extent=extent, cmap="Blues", vmin=0, vmax=1.2)
    top = vmax or max(float(image.max()), 1e-12)
    return ax.imshow(
        image * 1e6, origin="lower", extent=extent, cmap="gist_heat_r", vmin=0, vmax=top * 1e6
    )


def plot_plate(result, ax=None, title: str | None = None):
    """The work piece's mark map in its coordinates (u, v): ink coverage (pen) or removed
    depth (grinding tool)."""
    fig = None
    if ax is None:
        fig, ax = new_figure(figsize=(5, 5))
    im = draw_mark(ax, result.mark_image, result.mark_extent_m, result.mark_mode)
    s = result.summary
    for k, row in enumerate(np.asarray(s.get("stroke_points", []))):
        p = StrokePoint(row)
        ax.plot(
            [p.x_s * 1e3, p.x_e * 1e3],
            [p.y_s * 1e3, p.y_e * 1e3],
            "--",
            color="0.4",
            lw=0.6,
            label="commanded strokes" if k == 0 else None,
        )
    half = s.get("plate_half_extent_m")
    if half is not None and max(half) < result.mark_extent_m[1]:  # the plate's edge shows
        hx, hy = (v * 1e3 for v in half)
        ax.plot([-hx, hx, hx, -hx, -hx], [-hy, -hy, hy, hy, -hy], color="k", lw=1.0)
    label = "ink" if result.mark_mode == "ink" else "wear"
    if fig is not None and label == "wear":
        fig.colorbar(im, ax=ax, label="removed depth [µm]", shrink=0.8)
    surface = s.get("cell", {}).get("surface", "plate")
    if surface == "plate":
        ax.set_xlabel("x on plate [mm]")
        ax.set_ylabel("y on plate [mm]")
    else:  # the surface's own coordinates; a cylinder unrolled
        ax.set_xlabel(f"u on {surface} [mm]")
        ax.set_ylabel(f"v on {surface} [mm]")
    sc = s["scenario"]
    drawing = sc.get("svg") or sc.get("path_on_surface")
    written = Path(drawing).name if drawing else f"'{sc.get('text') or sc['char']}'"
    default = f"{written} {s['touch_model']}, {sc['tool']} ({label})"
    measures = (s.get("drawing") or {}).get("measures")
    if measures and measures["chamfer_m"] is not None:
        default += (
            f"\nchamfer {measures['chamfer_m'] * 1e3:.2f} mm, precision {measures['precision']:.0%}, "
            f"completeness {measures['completeness']:.0%}"
        )
    elif s.get("mark_precision") is not None:
        default += (
            f"\nprecision {s['mark_precision']:.0%}, completeness {s['mark_completeness']:.0%}"
        )
    ax.set_title(title or default, fontsize=10)
    return fig if fig is not None else ax


def plot_forces(result, ax=None):
    """Measured normal force against its reference over time, strokes shaded."""
    fig = None
    if ax is None:
        fig, ax = new_figure(figsize=(10, 3.5))
    log = result.log
    t, stroke, fz, fz_cmd, fz_sensor = (
        log[c] for c in ("t", "stroke", "fz", "fz_cmd", "fz_sensor")
    )
    top = max(float(np.max(fz)), float(np.max(fz_cmd)), 0.5) * 1.1
    for k in range(int(stroke.max()) + 1 if stroke.size else 0):
        ax.fill_between(t, 0, top, where=stroke == k, color=f"C{k % 10}", alpha=0.1, lw=0)
        on = np.flatnonzero(stroke == k)
        if on.size:
            ax.text(t[on[0]], top * 0.97, f"stroke {k + 1}", fontsize=7, va="top")
    ax.plot(t, fz_cmd, color="k", lw=0.9, label="reference fz_cmd")
    ax.plot(t, fz, color="C3", lw=0.7, label="measured fz (contact)")
    ax.plot(t, fz_sensor, color="C0", lw=0.5, alpha=0.6, label="wrist sensor")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force [N]")
    ax.set_ylim(min(0, float(np.min(fz_sensor))) - 0.1, top)
    ax.legend(fontsize=7, loc="lower right")
    s = result.summary
    if "force_rmse_n" in s:
        title = (
            f"force RMSE {s['force_rmse_n']:.3f} N, contact fraction {s['contact_fraction']:.2f}"
        )
        ft = s.get("force_tracking")
        if ft:
            title += (
                f"; the touch's {ft['frequency_hz']:.1f} Hz oscillation reaches the work piece "
                f"at {ft['gain']:.2f} of its size, {ft['lag_s'] * 1e3:.0f} ms late "
                f"(correlation {ft['correlation']:.2f})"
            )
        ax.set_title(title, fontsize=9)
    return fig if fig is not None else ax
