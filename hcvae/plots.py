"""Figures of the learning side: loss curves (Figs. 6-7) and generated letters with their
force. Drawn on pyplot-free Figures (`hcvae_common.figures`)."""

from __future__ import annotations

import numpy as np

from hcvae_common.figures import new_figure


def loss_panel(
    ax, history: dict, title: str, *, lw: float = 0.8, title_size=None, legend_size: int = 8
) -> None:
    """The total loss, its reconstruction and KL terms against the training step."""
    step = np.asarray(history["step"])
    ax.semilogy(step, history["loss"], lw=lw, label="total")
    ax.semilogy(step, history["recon"], lw=lw, label="reconstruction")
    ax.semilogy(step, np.maximum(history["kl"], 1e-6), lw=lw, label="KL")
    ax.set_xlabel("step")
    ax.set_title(title, fontsize=title_size)
    ax.legend(fontsize=legend_size)


def plot_loss_curves(history: dict, title: str):
    """Training loss, reconstruction and KL terms against step, like Figs. 6-7."""
    fig, ax = new_figure(1, 2, figsize=(9, 3.2))
    loss_panel(ax[0], history, title)
    ax[0].set_ylabel("loss (normalised units)")
    if history.get("eval_force_rmse_n"):  # CVAE_traj: stopped on the held-out loss
        step = history["eval_step"]
        ax[1].plot(step, np.asarray(history["eval_position_rmse_m"]) * 1e3, "o-", ms=3)
        ax[1].set_ylabel("held-out position RMSE [mm]", color="C0")
        force = ax[1].twinx()
        force.plot(step, history["eval_force_rmse_n"], "s-", ms=3, color="C1")
        force.set_ylabel("held-out force RMSE [N]", color="C1")
        ax[1].set_xlabel("step")
        ax[1].set_title("held-out error (early stopping on the held-out loss)")
    elif history.get("eval"):
        ax[1].plot(history["eval_step"], np.asarray(history["eval"]) * 1e3, "o-", ms=3)
        ax[1].set_xlabel("step")
        ax[1].set_ylabel("held-out position RMSE [mm]")
        ax[1].set_title("held-out error (early stopping)")
    fig.tight_layout()
    return fig


LEGEND_STROKES = 12  # the force plot names its strokes up to this many


def plot_letter(letter, command=None):
    """The generated letter or text (`GeneratedLetter`, `GeneratedText`; path coloured by
    force) and its force profile per line."""
    fig, ax = new_figure(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1, 1.4]})
    fmax = max(float(np.max(s.xyf[:, 2])) for s in letter.strokes)
    for i, s in enumerate(letter.strokes):
        sc = ax[0].scatter(
            s.xyf[:, 0] * 1e3,
            s.xyf[:, 1] * 1e3,
            c=s.xyf[:, 2],
            s=4,
            cmap="viridis",
            vmin=0,
            vmax=fmax,
        )
        ax[0].plot(s.xyf[:, 0] * 1e3, s.xyf[:, 1] * 1e3, lw=0.6, color="0.4")
        ax[0].annotate(str(i + 1), s.start[:2] * 1e3, fontsize=9, color="C3")
    ax[0].plot(
        letter.points[:, [0, 3]].T * 1e3,
        letter.points[:, [1, 4]].T * 1e3,
        "o--",
        color="C3",
        ms=4,
        lw=0.7,
        alpha=0.6,
    )
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [mm]")
    ax[0].set_ylabel("y [mm]")
    ax[0].set_title(f"'{getattr(letter, 'text', None) or letter.char}' written with {letter.touch}")
    fig.colorbar(sc, ax=ax[0], label="fz [N]", shrink=0.8)
    if command is not None:
        ax[1].plot(command.t, command.force, lw=0.8, color="k")
        for k in range(int(command.stroke.max()) + 1):  # the lines drawn
            on = command.stroke == k
            ax[1].fill_between(
                command.t,
                0,
                command.force.max() * 1.05,
                where=on,
                alpha=0.12,
                color=f"C{k % 10}",
                label=f"stroke {k + 1}",
            )
        ax[1].set_xlabel("t [s]")
        if command.stroke.max() < LEGEND_STROKES:  # a drawing's many strokes: shading alone
            ax[1].legend(fontsize=7, ncol=2)
    else:
        t0 = 0.0
        for k, s in enumerate(letter.strokes):
            ax[1].plot(t0 + s.t, s.xyf[:, 2], lw=0.9, label=f"stroke {k + 1}")
            t0 += s.t[-1] + 0.5
        ax[1].set_xlabel("t [s] (strokes laid end to end)")
        ax[1].legend(fontsize=7)
    ax[1].set_ylabel("force reference fz [N]")
    ax[1].set_title("generated force")
    fig.tight_layout()
    return fig


def plot_data_report(report, recordings):
    """A model folder's recordings as training sees them (`hcvae.data_report`).

    Letters: each file's contact segments in the plane, coloured by stroke, start (o) and
    end (x) marked; files training leaves out in grey. Touches: each file's longest
    segment, resampled to 100 samples and offset to its start (eq. 4), in the plane and
    its force against normalised time.
    """
    from hcvae.preprocess import XYF, contact_segments, offset_to_start, resample, touch_segment

    by_source = {f.source: f for f in report.files}
    if report.group == "letters":
        fig, ax = new_figure(figsize=(5.5, 5.5))
        for rec in recordings:
            usable = by_source[rec.source].usable
            for k, s in enumerate(contact_segments(rec)):
                xy = rec.data[s][:, XYF[:2]] * 1e3
                color = f"C{k % 10}" if usable else "0.7"
                ax.plot(xy[:, 0], xy[:, 1], color=color, lw=0.6, alpha=0.8 if usable else 0.5)
                ax.plot(*xy[0], "o", color=color, ms=3)
                ax.plot(*xy[-1], "x", color=color, ms=4)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(
            f"letter '{report.name}': {len(report.usable)} of {len(recordings)} recordings, "
            f"{report.stroke_count} strokes (grey: left out)",
            fontsize=9,
        )
        return fig
    fig, ax = new_figure(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1, 1.3]})
    tau = np.linspace(0, 1, 100)
    for i, rec in enumerate(recordings):
        if not by_source[rec.source].usable:
            continue
        t, xyf = touch_segment(rec)
        traj = offset_to_start(resample(t, xyf, 100)) if len(t) >= 4 else xyf - xyf[:1]
        ax[0].plot(traj[:, 0] * 1e3, traj[:, 1] * 1e3, lw=0.6, color=f"C{i % 10}")
        ax[1].plot(tau[: len(traj)], traj[:, 2] + xyf[0, 2], lw=0.6, color=f"C{i % 10}")
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x - x_start [mm]")
    ax[0].set_ylabel("y - y_start [mm]")
    ax[0].set_title(f"touch '{report.name}': the lines as CVAE_traj sees them", fontsize=9)
    ax[1].set_xlabel("normalised time")
    ax[1].set_ylabel("fz [N]")
    ax[1].set_ylim(bottom=0)
    ax[1].ticklabel_format(axis="y", useOffset=False)
    ax[1].set_title(f"force (tool: {report.tool or 'unknown'})", fontsize=9)
    fig.tight_layout()
    return fig
