"""The reproduction report's learning figures (Figs. 6-10 and the generalisation map),
with the numbers they show (see `hcvae_app.reproduce`)."""

from __future__ import annotations

import numpy as np

from hcvae.demonstrator import TOUCHES
from hcvae.generate import generate_letter
from hcvae.plots import loss_panel
from hcvae.registry import stroke_order_model, touch_model
from hcvae.strokes import END_XY, START_XY
from hcvae_common.figures import new_figure, save_figure


def _loss_panel(ax, history, title):
    loss_panel(ax, history, title, lw=0.7, title_size=9, legend_size=6)


def learning_figures(fig_dir, figures) -> dict:
    """The learning side's figures, written to `fig_dir`, and their metrics."""
    return {
        "loss": _loss_figures(fig_dir, figures),
        "vae_point_A": _vae_point_figure(fig_dir, figures),
        "cvae_traj_io": _cvae_traj_figure(fig_dir, figures),
        "combination_A": _combination_figure(fig_dir, figures),
        "generalisation": _generalisation_figure(fig_dir, figures),
    }


def _loss_figures(fig_dir, figures) -> dict:
    """Figs. 6-7: loss curves from the shipped checkpoints."""
    point = stroke_order_model("A").checkpoint
    fig, ax = new_figure(1, 1, figsize=(5, 3))
    _loss_panel(ax, point.history, "VAE_point 'A' (Fig. 6)")
    save_figure(fig, fig_dir / "fig06_loss_vae_point.png")
    fig, axes = new_figure(1, 4, figsize=(14, 3))
    touches = {}
    for ax, name in zip(axes, TOUCHES, strict=True):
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
    return {
        "vae_point_A_final_loss": point.history["loss"][-1],
        "vae_point_A_first_loss": point.history["loss"][0],
        "touch": touches,
    }


def _vae_point_figure(fig_dir, figures) -> dict:
    """Fig. 8: VAE_point's input (demonstrations) and output, in stroke order."""
    from hcvae.demonstrator import letter_recording
    from hcvae.preprocess import stroke_points
    from hcvae.recording import Recording

    rng = np.random.default_rng(0)
    demos = np.stack([stroke_points(Recording(letter_recording("A", rng))) for _ in range(10)])
    model = stroke_order_model("A")
    out = model.decode()
    fig, ax = new_figure(1, 2, figsize=(9, 4.2), sharex=True, sharey=True)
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
            out[k, END_XY] * 1e3,
            out[k, START_XY] * 1e3,
            arrowprops=dict(arrowstyle="->", color=f"C{k}"),
        )
        ax[1].plot(*(out[k, START_XY] * 1e3), "o", color=f"C{k}")
        ax[1].text(*(out[k, START_XY] * 1e3 + 1), str(k + 1), color=f"C{k}")
    ax[0].set_title("input: stroke points of 10 demonstrations")
    ax[1].set_title("output: VAE_point decoder, z = 0 (arrows in stroke order)")
    ax[0].legend(fontsize=6, ncol=3)
    for a in ax:
        a.set_aspect("equal")
        a.set_xlabel("x [mm]")
    ax[0].set_ylabel("y [mm]")
    save_figure(fig, fig_dir / "fig08_vae_point_io.png")
    err = np.linalg.norm((out - demos.mean(0)).reshape(-1, 2, 3)[..., :2], axis=-1)
    start = out[:, START_XY] - demos.mean(0)[:, START_XY]
    order_ok = bool(np.all(np.linalg.norm(start, axis=1) < 5e-3))
    return {
        "max_endpoint_error_m": float(err.max()),
        "stroke_order_reproduced": order_ok,
    }


def _cvae_traj_figure(fig_dir, figures) -> dict:
    """Fig. 9: CVAE_traj's input and output, long and short."""
    from hcvae.demonstrator import TOUCH_STYLES, touch_recording
    from hcvae.preprocess import offset_to_start, resample, touch_segment
    from hcvae.recording import Recording

    fig, ax = new_figure(2, 2, figsize=(9, 6))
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
    return io


def _combination_figure(fig_dir, figures) -> dict:
    """Fig. 10: the combination for "A"."""
    letter = generate_letter("A", "pen-short")
    fig, ax = new_figure(figsize=(4.5, 5))
    for s in letter.strokes:
        ax.plot(s.xyf[:, 0] * 1e3, s.xyf[:, 1] * 1e3, lw=0.8)
    ax.plot(
        letter.points[:, [0, 3]].T * 1e3, letter.points[:, [1, 4]].T * 1e3, "ko--", ms=4, lw=0.6
    )
    ax.set_aspect("equal")
    ax.set_title("'A': CVAE_traj strokes on VAE_point's points (Fig. 10)", fontsize=9)
    save_figure(fig, fig_dir / "fig10_combination_A.png")
    gaps = [float(np.linalg.norm(s.xyf[-1, :2] - s.end[:2])) for s in letter.strokes]
    return {"max_stroke_end_gap_m": max(gaps)}


def _generalisation_figure(fig_dir, figures) -> dict:
    """Sec. V: generalisation over unseen lengths and angles."""
    n_len, n_ang = figures.generalisation_grid
    fig, axes = new_figure(1, 2, figsize=(11, 3.6))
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
    return gen_m
