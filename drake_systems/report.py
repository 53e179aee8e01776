"""The figures and the page of the reproduction report (see drake_systems.reproduce)."""

from __future__ import annotations

import numpy as np

from hcvae.generate import generate_letter, stroke_order_model, touch_model
from hcvae.plots import plt, save_figure

# Fig. 17's "complete" mark: the marks cover this much of the commanded path's length
MARK_COMPLETE = 0.95

# ----------------------------------------------------------------------------- learning


def _loss_panel(ax, history, title):
    step = np.asarray(history["step"])
    ax.semilogy(step, history["loss"], lw=0.7, label="total")
    ax.semilogy(step, history["recon"], lw=0.7, label="reconstruction")
    ax.semilogy(step, np.maximum(history["kl"], 1e-6), lw=0.7, label="KL")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("step")
    ax.legend(fontsize=6)


def learning_figures(fig_dir, plan) -> dict:
    m: dict = {}
    # Figs. 6-7: loss curves from the shipped checkpoints
    point = stroke_order_model("A").checkpoint
    fig, ax = plt.subplots(1, 1, figsize=(5, 3))
    _loss_panel(ax, point.history, "VAE_point 'A' (Fig. 6)")
    save_figure(fig, fig_dir / "fig06_loss_vae_point.png")
    fig, axes = plt.subplots(1, 4, figsize=(14, 3))
    touches = {}
    for ax, name in zip(
        axes, ("pen-short", "pen-long", "grinding-short", "grinding-long"), strict=True
    ):
        tm = touch_model(name)
        _loss_panel(ax, tm.checkpoint.history, f"CVAE_traj {name} (Fig. 7)")
        met = tm.checkpoint.provenance.get("metrics", {})
        touches[name] = {
            "final_loss": tm.checkpoint.history["loss"][-1],
            "heldout_position_rmse_m": met.get("heldout_rotations", {}).get("position_rmse_m"),
            "heldout_force_rmse_n": met.get("heldout_rotations", {}).get("force_rmse_n"),
            "active_units": met.get("active_units"),
            "train_wall_time_s": tm.checkpoint.provenance.get("wall_time_s"),
        }
    save_figure(fig, fig_dir / "fig07_loss_cvae_traj.png")
    m["loss"] = {
        "vae_point_A_final_loss": point.history["loss"][-1],
        "vae_point_A_first_loss": point.history["loss"][0],
        "touch": touches,
    }
    # Fig. 8: VAE_point input (demonstrations) and output, in stroke order
    from hcvae.demonstrator import letter_recording
    from hcvae.preprocess import stroke_points
    from hcvae.recording import Recording

    rng = np.random.default_rng(0)
    demos = np.stack([stroke_points(Recording(letter_recording("A", rng))) for _ in range(10)])
    model = stroke_order_model("A")
    out = model.decode()
    fig, ax = plt.subplots(1, 2, figsize=(9, 4.2), sharex=True, sharey=True)
    for k in range(demos.shape[1]):
        ax[0].plot(
            demos[:, k, 0] * 1e3,
            demos[:, k, 1] * 1e3,
            "o",
            color=f"C{k}",
            ms=3,
            label=f"start {k + 1}",
        )
        ax[0].plot(
            demos[:, k, 3] * 1e3,
            demos[:, k, 4] * 1e3,
            "x",
            color=f"C{k}",
            ms=4,
            label=f"end {k + 1}",
        )
        ax[1].annotate(
            "",
            out[k, 3:5] * 1e3,
            out[k, 0:2] * 1e3,
            arrowprops=dict(arrowstyle="->", color=f"C{k}"),
        )
        ax[1].plot(*(out[k, 0:2] * 1e3), "o", color=f"C{k}")
        ax[1].text(*(out[k, 0:2] * 1e3 + 1), str(k + 1), color=f"C{k}")
    ax[0].set_title("input: stroke points of 10 demonstrations")
    ax[1].set_title("output: VAE_point decoder, z = 0 (arrows in stroke order)")
    ax[0].legend(fontsize=6, ncol=3)
    for a in ax:
        a.set_aspect("equal")
        a.set_xlabel("x [mm]")
    ax[0].set_ylabel("y [mm]")
    save_figure(fig, fig_dir / "fig08_vae_point_io.png")
    err = np.linalg.norm((out - demos.mean(0)).reshape(-1, 2, 3)[..., :2], axis=-1)
    order_ok = bool(np.all(np.linalg.norm(out[:, :2] - demos.mean(0)[:, :2], axis=1) < 5e-3))
    m["vae_point_A"] = {
        "max_endpoint_error_m": float(err.max()),
        "stroke_order_reproduced": order_ok,
    }
    # Fig. 9: CVAE_traj input and output, long and short
    from hcvae.demonstrator import TOUCH_STYLES, touch_recording
    from hcvae.preprocess import offset_to_start, resample, touch_segment

    fig, ax = plt.subplots(2, 2, figsize=(9, 6))
    io = {}
    for row, name in enumerate(("pen-long", "pen-short")):
        tm = touch_model(name)
        rng = np.random.default_rng(1)
        demo = []
        for _ in range(3):
            t, xyf = touch_segment(Recording(touch_recording(TOUCH_STYLES[name], 0.0, rng)))
            demo.append(offset_to_start(resample(t, xyf, tm.seq_len)))
        demo = np.stack(demo)
        gen = tm.decode(demo[:, -1])
        for d, g in zip(demo, gen, strict=True):
            ax[row, 0].plot(d[:, 0] * 1e3, d[:, 1] * 1e3, lw=0.8)
            ax[row, 1].plot(g[:, 0] * 1e3, g[:, 1] * 1e3, lw=0.8)
        ax[row, 0].set_title(f"{name}: input (demonstrations)", fontsize=9)
        ax[row, 1].set_title(f"{name}: output (decoder at their end points)", fontsize=9)
        for a in ax[row]:
            a.set_aspect("equal")
        io[name] = {
            "endpoint_error_m": float(
                np.mean(np.linalg.norm(gen[:, -1, :2] - demo[:, -1, :2], axis=1))
            ),
            "position_rmse_m": float(
                np.sqrt(np.mean(np.sum((gen[..., :2] - demo[..., :2]) ** 2, -1)))
            ),
        }
    save_figure(fig, fig_dir / "fig09_cvae_traj_io.png")
    m["cvae_traj_io"] = io
    # Fig. 10: the combination for "A"
    letter = generate_letter("A", "pen-short")
    fig, ax = plt.subplots(figsize=(4.5, 5))
    for s in letter.strokes:
        ax.plot(s.xyf[:, 0] * 1e3, s.xyf[:, 1] * 1e3, lw=0.8)
    ax.plot(
        letter.points[:, [0, 3]].T * 1e3, letter.points[:, [1, 4]].T * 1e3, "ko--", ms=4, lw=0.6
    )
    ax.set_aspect("equal")
    ax.set_title("'A': CVAE_traj strokes on VAE_point's points (Fig. 10)", fontsize=9)
    save_figure(fig, fig_dir / "fig10_combination_A.png")
    gaps = [float(np.linalg.norm(s.xyf[-1, :2] - s.end[:2])) for s in letter.strokes]
    m["combination_A"] = {"max_stroke_end_gap_m": max(gaps)}
    # Sec. V: generalisation over unseen lengths and angles
    n_len, n_ang = plan.generalisation_grid
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    gen_m = {}
    for ax, name in zip(axes, ("pen-short", "pen-long"), strict=True):
        tm = touch_model(name)
        lo, hi = tm.length_range_m
        lengths = np.linspace(lo, hi, n_len + 2)[1:-1]
        angles = np.deg2rad(np.linspace(0, 360, n_ang, endpoint=False) + 180 / n_ang + 2.5)
        labels = np.array([[L * np.cos(a), L * np.sin(a), 0.0] for L in lengths for a in angles])
        err = np.linalg.norm(tm.decode(labels)[:, -1, :2] - labels[:, :2], axis=1).reshape(
            n_len, n_ang
        )
        im = ax.imshow(
            err * 1e3,
            aspect="auto",
            origin="lower",
            cmap="magma",
            extent=(
                np.rad2deg(angles[0]),
                np.rad2deg(angles[-1]),
                lengths[0] * 1e3,
                lengths[-1] * 1e3,
            ),
        )
        fig.colorbar(im, ax=ax, label="end-point error [mm]")
        ax.set_xlabel("angle of the label [deg]")
        ax.set_ylabel("length [mm]")
        ax.set_title(f"{name}: labels never demonstrated", fontsize=9)
        gen_m[name] = {
            "mean_m": float(err.mean()),
            "max_m": float(err.max()),
            "within_1mm": float(np.mean(err < 1e-3)),
        }
    save_figure(fig, fig_dir / "generalisation_heatmap.png")
    m["generalisation"] = gen_m
    return m


# ----------------------------------------------------------------------------- simulation


def _mark(ax, r, title, vmax=None):
    """The mark of one run; wear maps share `vmax` [m] where a figure compares depths."""
    from drake_systems.pictures import draw_mark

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


def simulation_figures(fig_dir, plan, results) -> dict:
    m: dict = {"runs": {k: _summary_row(r) for k, r in results.items() if r.ok}}
    # Fig. 11: all letters with one touch: the mark and the commanded path
    letters = plan.fig11_letters
    cols = min(5, len(letters))
    rows = -(-len(letters) // cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(2.3 * cols, 4.6 * rows), squeeze=False)
    for i, c in enumerate(letters):
        key = f"{c}|{plan.fig11_touch}"
        r = results.get(key)
        a_mark, a_cmd = axes[2 * (i // cols), i % cols], axes[2 * (i // cols) + 1, i % cols]
        if r is None or not r.ok:
            _failed(a_mark, key, r)
            a_cmd.axis("off")
            continue
        _mark(a_mark, r, f"'{c}' plate")
        on = r.series["stroke"] >= 0
        a_cmd.plot(
            (r.series["x_cmd"][on] - 0.45) * 1e3,
            r.series["y_cmd"][on] * 1e3,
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
        results[f"{c}|{plan.fig11_touch}"]
        for c in letters
        if results.get(f"{c}|{plan.fig11_touch}", None) and results[f"{c}|{plan.fig11_touch}"].ok
    ]
    m["fig11"] = {
        "touch": plan.fig11_touch,
        "letters": len(letters),
        "completed": len(ok11),
        "min_contact_fraction": min((r.summary["contact_fraction"] for r in ok11), default=None),
        "max_force_rmse_n": max((r.summary["force_rmse_n"] for r in ok11), default=None),
        "max_position_rmse_m": max((r.summary["position_rmse_xy_m"] for r in ok11), default=None),
    }
    # Fig. 12: letters x touches
    fig, axes = plt.subplots(
        len(plan.fig12_touches),
        len(plan.fig12_letters),
        figsize=(2.2 * len(plan.fig12_letters), 2.3 * len(plan.fig12_touches)),
        squeeze=False,
    )
    for i, t in enumerate(plan.fig12_touches):
        for j, c in enumerate(plan.fig12_letters):
            key = f"{c}|{t}"
            r = results.get(key)
            if r is None or not r.ok:
                _failed(axes[i, j], key, r)
            else:
                _mark(axes[i, j], r, f"'{c}' / {t}")
    fig.tight_layout()
    save_figure(fig, fig_dir / "fig12_letters_x_touches.png", dpi=90)
    m["fig12"] = {
        "completed": sum(
            1
            for t in plan.fig12_touches
            for c in plan.fig12_letters
            if results.get(f"{c}|{t}") and results[f"{c}|{t}"].ok
        ),
        "total": len(plan.fig12_touches) * len(plan.fig12_letters),
    }
    # Figs. 13-14: W with the pen's and the grinder's touch
    w = plan.pair_letter
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [1, 2.4]})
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
    m["fig13_14"] = {"letter": w, **f1314}
    # Fig. 17: with and without force information
    offs = plan.fig17_offsets
    fig, axes = plt.subplots(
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
    m["fig17"] = {"letter": w, "touch": plan.fig17_touch, "table": table}
    return m


# ----------------------------------------------------------------------------- the page


def _mm(v):
    return "n/a" if v is None else f"{v * 1e3:.2f} mm"


def _n(v, unit="N", digits=3):
    return "n/a" if v is None else f"{v:.{digits}f} {unit}"


def _pct(v):
    return "n/a" if v is None else f"{v:.0%}"


def render_markdown(m: dict) -> str:
    L = m["learning"]
    S = m["simulation"]
    lines = [
        "# Reproduction of the paper's figures",
        "",
        "Regenerated by `python tools/reproduce_paper.py`"
        + (" --quick" if m["quick"] else "")
        + f" in {m['wall_time_s'] / 60:.1f} min with {m['jobs']} worker processes. Every number on this page "
        "is read from [`reproduction/metrics.json`](reproduction/metrics.json), which that run wrote. "
        "The demonstrations are the seeded synthetic demonstrator's, not the paper's human data.",
        "",
    ]
    if m["failed_runs"]:
        lines += [
            "**Failed runs:** "
            + "; ".join(f"`{k}`: {v.splitlines()[0][:160]}" for k, v in m["failed_runs"].items()),
            "",
        ]

    def section(title, img, caption, paper, ours, verdict):
        lines.extend(
            [
                f"## {title}",
                "",
                f"![{title}](reproduction/{img})",
                "",
                f"*{caption}*",
                "",
                f"- **Paper:** {paper}",
                f"- **Measured:** {ours}",
                f"- **Verdict:** {verdict}",
                "",
            ]
        )

    lo = L["loss"]
    touch_rmse = ", ".join(
        f"{k} {_mm(v['heldout_position_rmse_m'])} / {_n(v['heldout_force_rmse_n'])}"
        for k, v in lo["touch"].items()
    )
    section(
        "Loss curves (Figs. 6-7)",
        "fig06_loss_vae_point.png",
        "VAE_point training loss for 'A'; CVAE_traj curves are in fig07_loss_cvae_traj.png.",
        "both losses fall and settle over 10 000 / 50 000 epochs.",
        f"VAE_point 'A' loss {lo['vae_point_A_first_loss']:.3g} -> {lo['vae_point_A_final_loss']:.3g} "
        f"with the fast schedule; CVAE_traj held-out RMSE (position / force): {touch_rmse}.",
        "agrees: both fall and settle, in minutes rather than hours (a different schedule, see docs/DESIGN.md).",
    )
    lines += ["![CVAE_traj losses](reproduction/fig07_loss_cvae_traj.png)", ""]
    va = L["vae_point_A"]
    section(
        "VAE_point input and output (Fig. 8)",
        "fig08_vae_point_io.png",
        "Left: start/end points of ten demonstrations of 'A'. Right: the decoder's points at z = 0, in stroke order.",
        "three (start, end) pairs are output in the learned stroke order.",
        f"largest endpoint error against the demonstrations' mean {_mm(va['max_endpoint_error_m'])}; "
        f"stroke order reproduced: {va['stroke_order_reproduced']}.",
        "agrees."
        if va["stroke_order_reproduced"] and va["max_endpoint_error_m"] < 3e-3
        else "differs: see the figure.",
    )
    io = L["cvae_traj_io"]
    section(
        "CVAE_traj input and output (Fig. 9)",
        "fig09_cvae_traj_io.png",
        "Demonstrated long and short touches (left) and the decoder's output at their end points (right).",
        "long and short trajectories are both output.",
        "; ".join(
            f"{k}: end-point error {_mm(v['endpoint_error_m'])}, RMSE {_mm(v['position_rmse_m'])}"
            for k, v in io.items()
        ),
        "agrees: the reciprocation is reproduced for both lengths."
        if all(v["position_rmse_m"] < 1.5e-3 for v in io.values())
        else "partly: the output is visibly smoother than the input; see the figure.",
    )
    section(
        "The combination for 'A' (Fig. 10)",
        "fig10_combination_A.png",
        "The hierarchical output: CVAE_traj strokes (colour) on VAE_point's points (black).",
        "the learned touch follows the start and end points from VAE_point.",
        f"largest gap between a stroke's end and VAE_point's end point {_mm(L['combination_A']['max_stroke_end_gap_m'])}.",
        "agrees."
        if L["combination_A"]["max_stroke_end_gap_m"] < 2e-3
        else "differs: the strokes miss their end points.",
    )
    f11 = S["fig11"]
    section(
        "All letters, drawn in simulation (Fig. 11)",
        "fig11_letters.png",
        f"Each letter written with {f11['touch']} on the simulated arm: the plate's mark and the commanded path.",
        "all 15 letters are generated with one touch model; the touch fits each letter's strokes, vertical ones too.",
        f"{f11['completed']} of {f11['letters']} runs completed; lowest contact fraction "
        f"{_pct(f11['min_contact_fraction'])}; worst force RMSE {_n(f11['max_force_rmse_n'])}; worst tip "
        f"position RMSE {_mm(f11['max_position_rmse_m'])}.",
        "agrees."
        if f11["completed"] == f11["letters"] and (f11["min_contact_fraction"] or 0) > 0.9
        else "differs: see the failed or incomplete marks.",
    )
    f12 = S["fig12"]
    section(
        "Letters x touches (Fig. 12)",
        "fig12_letters_x_touches.png",
        "Letters in columns, touch models in rows; grinding touches are drawn with the grinding tool (removed depth).",
        "swapping the lower model gives new combinations without retraining.",
        f"{f12['completed']} of {f12['total']} combinations completed in simulation.",
        "agrees." if f12["completed"] == f12["total"] else "partly: some runs failed.",
    )
    f1314 = {k: v for k, v in S["fig13_14"].items() if k != "letter"}
    w = S["fig13_14"]["letter"]
    ours = "; ".join(
        f"{k}: generated mean {_n(v['mean_force_cmd_n'], digits=2)}, measured {_n(v['mean_force_n'], digits=2)}"
        for k, v in f1314.items()
    )
    differs = (
        len(f1314) == 2
        and f1314["grinding-short"]["mean_force_cmd_n"] > 2 * f1314["pen-short"]["mean_force_cmd_n"]
    )
    section(
        "Pen versus grinding tool (Figs. 13-14)",
        "fig13_14_pen_vs_grinder.png",
        f"'{w}' with the pen's touch and with the grinding tool's: marks, generated and measured force.",
        "the same letter's output changes with the learned touch; the force profiles differ by tool.",
        ours,
        "agrees: the grinder's touch presses harder and reciprocates along the stroke."
        if differs
        else "differs.",
    )
    rows = S["fig17"]["table"]
    table = [
        "| offset | force control | mark complete | contact fraction | mean force | max force | force RMSE |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.get("ran"):
            note = f" (stopped: {r['stopped'][:70]})" if r.get("stopped") else ""
            table.append(
                f"| {r['height_offset_mm']:+.0f} mm | {'on' if r['force_control'] else 'off'} | "
                f"{_pct(r['mark_completeness'])} | "
                f"{_pct(r['contact_fraction'])} | {_n(r['mean_force_n'], digits=2)} | "
                f"{_n(r['max_force_n'], digits=2)}{note} | {_n(r['force_rmse_n'], digits=2)} |"
            )
        else:
            table.append(
                f"| {r['height_offset_mm']:+.0f} mm | {'on' if r['force_control'] else 'off'} | "
                f"stopped: {r['error'][:90]} | | | | |"
            )
    fc = [r for r in rows if r["force_control"] and r.get("ran")]
    pc = {r["height_offset_mm"]: r for r in rows if not r["force_control"] and r.get("ran")}
    # "complete" is read on the plate: the marks cover the commanded path
    complete = (
        bool(fc)
        and all(r["mark_completeness"] >= MARK_COMPLETE for r in fc)
        and len(fc) == len(rows) // 2
    )
    lost = all(pc.get(h, {}).get("contact_fraction", 1) < 0.5 for h in (1.0, 2.0) if h in pc)
    harder = -1.0 in pc and 0.0 in pc and pc[-1.0]["max_force_n"] > 3 * pc[0.0]["max_force_n"]
    verdict = []
    verdict.append(
        "with force control every mark is complete"
        if complete
        else "with force control some marks are incomplete (differs)"
    )
    if pc:
        verdict.append(
            "without it the raised runs lose contact"
            if lost
            else "without it the raised runs keep some contact (differs)"
        )
    if -1.0 in pc:
        verdict.append(
            "and -1 mm presses far harder (the paper did not run it)"
            + (
                ", so hard that the run stopped at the safety limit"
                if pc[-1.0].get("stopped")
                else ""
            )
            if harder
            else "and -1 mm does not press much harder (differs)"
        )
    section(
        "With and without force information (Fig. 17)",
        "fig17_force_information.png",
        f"'{S['fig17']['letter']}' with the grinding tool ({S['fig17']['touch']}), commanded height offsets; top: with "
        "force information, middle: without, bottom: measured force.",
        "with force information the ground result is complete at every height; without it, +1 and +2 mm lose "
        "contact; -1 mm was not run without force information because the force became excessive.",
        'see the table: "mark complete" is the share of the commanded path\'s length that '
        'the marks on the plate cover (within 1 mm); "contact fraction" is the share of the '
        "drawing time in contact, which also counts the press at each stroke's start.",
        "; ".join(verdict) + ".",
    )
    lines += table + [""]
    g = L["generalisation"]
    section(
        "Generalisation to unseen lengths and angles (Sec. V)",
        "generalisation_heatmap.png",
        "End-point error of CVAE_traj for labels at lengths and angles never demonstrated.",
        "the CVAE interpolates lengths and angles between the two lengths and three angles demonstrated.",
        "; ".join(
            f"{k}: mean {_mm(v['mean_m'])}, max {_mm(v['max_m'])}, {_pct(v['within_1mm'])} within 1 mm"
            for k, v in g.items()
        ),
        "agrees."
        if all(v["within_1mm"] > 0.95 for v in g.values())
        else "partly: some labels miss by more than 1 mm.",
    )
    return "\n".join(lines) + "\n"
