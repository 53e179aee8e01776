"""The reproduction report's simulation figures (Figs. 11-14 and 17), with the numbers
they show (see `hcvae_app.reproduce`)."""

from __future__ import annotations

import numpy as np

from drake_systems.station import p_WPlate
from hcvae_app.pictures import draw_mark
from hcvae_common.figures import new_figure, save_figure

# Fig. 17's "complete" mark: the marks cover this much of the commanded path's length
MARK_COMPLETE = 0.95


def _mark(ax, r, title, vmax=None):
    """The mark of one run; wear maps share `vmax` [m] where a figure compares depths."""
    draw_mark(ax, r.mark, r.mark_extent_m, r.mark_mode, vmax=vmax)
    ax.set_xlim(-28, 28)
    ax.set_ylim(-28, 28)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)


def _failed(ax, key, r):
    ax.text(
        0.5,
        0.5,
        "run failed:\n" + (r.error[:80] if r else "missing"),
        ha="center",
        va="center",
        fontsize=6,
        transform=ax.transAxes,
        wrap=True,
    )
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(key, fontsize=8)


def _summary_row(r):
    s = r.summary
    return {
        k: s.get(k)
        for k in (
            "force_rmse_n",
            "position_rmse_xy_m",
            "contact_fraction",
            "mean_force_n",
            "max_force_n",
            "real_time_factor",
            "simulated_time_s",
            "wall_time_s",
        )
    }


def _word_figure(fig_dir, figures, r) -> dict:
    """A text written in one run: its plate, each character read back from the marks."""
    if r is None or not r.ok:
        return {"text": figures.word, "completed": False}
    glyphs = r.summary["glyphs"]
    fig, ax = new_figure(1, 1, figsize=(7, 5))
    draw_mark(ax, r.mark, r.mark_extent_m, r.mark_mode)
    for g in glyphs:
        x, y = np.asarray(g["centre_m"]) * 1e3
        ax.annotate(
            g["read_as"] or "?",
            (x, y - 32 * g["scale"]),
            ha="center",
            fontsize=8,
            color="C2" if g["legible"] else "C3",
        )
    ax.set_title(f"'{figures.word}' on the plate; below each character, what its marks read as")
    ax.set_xlabel("x on plate [mm]")
    ax.set_ylabel("y on plate [mm]")
    save_figure(fig, fig_dir / "word.png", dpi=90)
    return {
        "text": figures.word,
        "completed": True,
        "characters": len(glyphs),
        "legible": sum(g["legible"] for g in glyphs),
        "read": "".join(g["read_as"] or "?" for g in glyphs),
        "real_time_factor": r.summary["real_time_factor"],
        "simulated_time_s": r.summary["simulated_time_s"],
        "force_rmse_n": r.summary["force_rmse_n"],
        "position_rmse_xy_m": r.summary["position_rmse_xy_m"],
    }


def simulation_figures(fig_dir, figures, results) -> dict:
    """The simulation side's figures from the runs' `results`, written to `fig_dir`, and
    their metrics."""
    return {
        "runs": {k: _summary_row(r) for k, r in results.items() if r.ok},
        "fig11": _fig11(fig_dir, figures, results),
        "word": _word_figure(fig_dir, figures, results.get("word")),
        "fig12": _fig12(fig_dir, figures, results),
        "fig13_14": _fig13_14(fig_dir, figures, results),
        "fig17": _fig17(fig_dir, figures, results),
    }


def _fig11(fig_dir, figures, results) -> dict:
    """Fig. 11: every letter with one touch: the mark and the commanded path."""
    letters = figures.fig11_letters
    cols = min(5, len(letters))
    rows = -(-len(letters) // cols)
    fig, axes = new_figure(2 * rows, cols, figsize=(2.3 * cols, 4.6 * rows), squeeze=False)
    for i, c in enumerate(letters):
        key = f"{c}|{figures.fig11_touch}"
        r = results.get(key)
        a_mark, a_cmd = axes[2 * (i // cols), i % cols], axes[2 * (i // cols) + 1, i % cols]
        if r is None or not r.ok:
            _failed(a_mark, key, r)
            a_cmd.axis("off")
            continue
        read = r.summary["glyphs"][0]["read_as"]
        _mark(a_mark, r, f"'{c}' plate, read '{read}'")
        on = r.series["stroke"] >= 0
        a_cmd.plot(
            (r.series["x_cmd"][on] - p_WPlate[0]) * 1e3,
            (r.series["y_cmd"][on] - p_WPlate[1]) * 1e3,
            ".",
            ms=0.5,
            color="k",
        )
        a_cmd.set_aspect("equal")
        a_cmd.set_xlim(-28, 28)
        a_cmd.set_ylim(-28, 28)
        a_cmd.set_xticks([])
        a_cmd.set_yticks([])
        a_cmd.set_title(f"'{c}' command", fontsize=8)
    for j in range(len(letters), rows * cols):
        axes[2 * (j // cols), j % cols].axis("off")
        axes[2 * (j // cols) + 1, j % cols].axis("off")
    fig.tight_layout()
    save_figure(fig, fig_dir / "fig11_letters.png", dpi=90)
    ok11 = [
        results[f"{c}|{figures.fig11_touch}"]
        for c in letters
        if results.get(f"{c}|{figures.fig11_touch}", None)
        and results[f"{c}|{figures.fig11_touch}"].ok
    ]
    return {
        "touch": figures.fig11_touch,
        "letters": len(letters),
        "completed": len(ok11),
        "min_contact_fraction": min((r.summary["contact_fraction"] for r in ok11), default=None),
        "max_force_rmse_n": max((r.summary["force_rmse_n"] for r in ok11), default=None),
        "max_position_rmse_m": max((r.summary["position_rmse_xy_m"] for r in ok11), default=None),
        # read back from the marks among all the glyphs (hcvae_app.legibility)
        "legible": sum(r.summary["glyphs"][0]["legible"] for r in ok11),
        "read_as": {
            g["char"]: g["read_as"] for r in ok11 for g in r.summary["glyphs"] if not g["legible"]
        },
    }


def _fig12(fig_dir, figures, results) -> dict:
    """Fig. 12: letters x touches."""
    fig, axes = new_figure(
        len(figures.fig12_touches),
        len(figures.fig12_letters),
        figsize=(2.2 * len(figures.fig12_letters), 2.3 * len(figures.fig12_touches)),
        squeeze=False,
    )
    for i, t in enumerate(figures.fig12_touches):
        for j, c in enumerate(figures.fig12_letters):
            key = f"{c}|{t}"
            r = results.get(key)
            if r is None or not r.ok:
                _failed(axes[i, j], key, r)
            else:
                _mark(axes[i, j], r, f"'{c}' / {t}")
    fig.tight_layout()
    save_figure(fig, fig_dir / "fig12_letters_x_touches.png", dpi=90)
    return {
        "completed": sum(
            1
            for t in figures.fig12_touches
            for c in figures.fig12_letters
            if results.get(f"{c}|{t}") and results[f"{c}|{t}"].ok
        ),
        "total": len(figures.fig12_touches) * len(figures.fig12_letters),
    }


def _fig13_14(fig_dir, figures, results) -> dict:
    """Figs. 13-14: the pair letter with the pen's and the grinder's touch."""
    w = figures.pair_letter
    fig, axes = new_figure(2, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [1, 2.4]})
    f1314 = {}
    for row, t in enumerate(("pen-short", "grinding-short")):
        r = results.get(f"{w}|{t}")
        if r is None or not r.ok:
            _failed(axes[row, 0], f"{w}|{t}", r)
            axes[row, 1].axis("off")
            continue
        _mark(axes[row, 0], r, f"'{w}' {t}")
        axes[row, 1].plot(r.t, r.series["fz_cmd"], "k", lw=0.8, label="generated fz")
        axes[row, 1].plot(r.t, r.series["fz"], "C3", lw=0.6, label="measured fz")
        axes[row, 1].set_ylabel("fz [N]")
        axes[row, 1].legend(fontsize=7)
        drawing = r.series["stroke"] >= 0
        f1314[t] = {
            "mean_force_cmd_n": float(np.mean(r.series["fz_cmd"][drawing])),
            "mean_force_n": r.summary["mean_force_n"],
            "force_rmse_n": r.summary["force_rmse_n"],
        }
    axes[1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    save_figure(fig, fig_dir / "fig13_14_pen_vs_grinder.png", dpi=90)
    return {"letter": w, **f1314}


def _fig17(fig_dir, figures, results) -> dict:
    """Fig. 17: with and without force information, at the height offsets."""
    w = figures.pair_letter
    offs = figures.fig17_offsets
    fig, axes = new_figure(
        3,
        len(offs),
        figsize=(2.6 * len(offs), 7.4),
        squeeze=False,
        gridspec_kw={"height_ratios": [1, 1, 0.9]},
    )
    table = []
    # one depth scale, the reference run's (offset 0, force control): deeper saturates
    ref = results.get("fig17|+0|force")
    shared = float(ref.mark.max()) if ref is not None and ref.ok and ref.mark.max() > 0 else None
    for j, h in enumerate(offs):
        for i, mode in enumerate(("force", "position")):
            key = f"fig17|{h:+.0f}|{mode}"
            r = results.get(key)
            label = f"{h:+.0f} mm, {'with' if mode == 'force' else 'without'} force"
            if r is None or not r.ok:
                _failed(axes[i, j], label, r)
                table.append(
                    {
                        "height_offset_mm": h,
                        "force_control": mode == "force",
                        "completed": False,
                        "error": (r.error if r else "missing")[:200],
                    }
                )
                continue
            _mark(axes[i, j], r, label + (" (stopped)" if r.error else ""), vmax=shared)
            axes[2, j].plot(
                r.t, r.series["fz"], lw=0.6, label="with force" if mode == "force" else "without"
            )
            s = r.summary
            table.append(
                {
                    "height_offset_mm": h,
                    "force_control": mode == "force",
                    "ran": True,
                    "completed": not r.error,
                    "stopped": r.error or None,
                    "contact_fraction": s["contact_fraction"],
                    "mark_completeness": s["mark_completeness"],
                    "mean_force_n": s["mean_force_n"],
                    "max_force_n": s["max_force_n"],
                    "force_rmse_n": s["force_rmse_n"],
                }
            )
        axes[2, j].set_title(f"{h:+.0f} mm: measured fz", fontsize=8)
        axes[2, j].legend(fontsize=6)
        axes[2, j].set_xlabel("t [s]")
    fig.tight_layout()
    save_figure(fig, fig_dir / "fig17_force_information.png", dpi=90)
    return {"letter": w, "touch": figures.fig17_touch, "table": table}
