"""What a run measured: tracking over the commanded strokes, contact, how much of the
commanded path the plate's marks cover, and how much of the marks is the letter."""

from __future__ import annotations

import numpy as np

from drake_systems.force_logger import LogTable
from drake_systems.signals import Mark, index
from hcvae.preprocess import CONTACT_THRESHOLD_N
from hcvae_app.marks import MARK_BAND_M, MarkImage, completeness, precision
from hcvae_common.runs import value_runs

_X, _Y, _AMOUNT = (index(Mark, f) for f in ("x", "y", "amount"))


def run_metrics(
    log: LogTable,
    marks: np.ndarray,
    stroke_points: np.ndarray,
    mark_image: np.ndarray,
    image: MarkImage,
) -> dict:
    """Tracking metrics over the commanded-contact phase (stroke index >= 0), the share
    of the commanded path that the `marks` cover, and the share of the marked area
    within `MARK_BAND_M` of the letter's strokes (the (M, 6) `stroke_points`), measured
    on `mark_image`, the marks rasterized on `image`; all in the surface's coordinates
    (u, v). The position errors ``position_rmse_x_m``, ``_y_m`` and ``_xy_m`` are those
    of u, v and both (on the plate, x and y).

    Contact is counted where the measured normal force exceeds the paper's threshold
    (`hcvae.preprocess.CONTACT_THRESHOLD_N`), as in the demonstrations.
    """
    drawing = log["stroke"] >= 0
    path = np.c_[log["u_cmd"], log["v_cmd"]]
    path[~drawing] = np.nan  # pen-up travel is not part of the mark
    fz, fz_cmd = log["fz"], log["fz_cmd"]
    out = {"samples": int(len(log)), "drawing_samples": int(drawing.sum())}
    if drawing.any():
        ex = log["u"][drawing] - log["u_cmd"][drawing]
        ey = log["v"][drawing] - log["v_cmd"][drawing]
        ef = fz[drawing] - fz_cmd[drawing]
        out.update(
            {
                "position_rmse_x_m": float(np.sqrt(np.mean(ex**2))),
                "position_rmse_y_m": float(np.sqrt(np.mean(ey**2))),
                "position_rmse_xy_m": float(np.sqrt(np.mean(ex**2 + ey**2))),
                "force_rmse_n": float(np.sqrt(np.mean(ef**2))),
                "contact_fraction": float(np.mean(fz[drawing] > CONTACT_THRESHOLD_N)),
                "mean_force_n": float(np.mean(fz[drawing])),
                "mean_force_cmd_n": float(np.mean(fz_cmd[drawing])),
            }
        )
    out["mark_completeness"] = completeness(marks, path)
    out["mark_precision"] = precision(mark_image, image, stroke_points)
    out["mark_band_m"] = MARK_BAND_M
    out["max_force_n"] = float(np.max(fz)) if len(fz) else 0.0
    return out


# A drawing's mark point is on its path, and a path point is drawn, within this [m]: the
# width of a pen's mark and the shipped touches' swing about their line
DRAWING_TOLERANCE_M = 0.002
_PATH_STEP_M = 1e-4  # the drawing's paths are compared at points this far apart


def drawing_measures(marks: np.ndarray, drawing) -> dict:
    """How well the marks on the work piece draw a `hcvae.drawing.Drawing`'s paths, all
    in the surface's coordinates (u, v): the chamfer distance (the mean distance from
    the marked points to the paths and from the paths to the marked points, averaged),
    also as a share of the drawing's size; completeness, the share of the paths' length
    that has a mark within `DRAWING_TOLERANCE_M`; precision, the share of the marked
    points within it of a path. The marked points are the tip's contact samples (marks
    of amount > 0), the touch's own swing included."""
    from scipy.spatial import cKDTree

    from hcvae.strokes import arc_length, at_fractions

    pieces = []
    for s in drawing.strokes:
        n = max(2, int(np.ceil(arc_length(s.path)[-1] / _PATH_STEP_M)) + 1)
        pieces.append(at_fractions(s.path, np.linspace(0.0, 1.0, n)))
    path = np.vstack(pieces)
    marked = marks[marks[:, _AMOUNT] > 0][:, [_X, _Y]]
    size = float(max(drawing.size_m))
    out = {"tolerance_m": DRAWING_TOLERANCE_M, "size_m": size}
    if not len(marked):
        return {
            **out,
            "chamfer_m": None,
            "chamfer_ratio": None,
            "completeness": 0.0,
            "precision": None,
            "mark_to_path_m": None,
            "path_to_mark_m": None,
        }
    to_path, _ = cKDTree(path).query(marked)
    to_mark, _ = cKDTree(marked).query(path)
    chamfer = float((to_path.mean() + to_mark.mean()) / 2)
    return {
        **out,
        "chamfer_m": chamfer,
        "chamfer_ratio": chamfer / size,
        "mark_to_path_m": float(to_path.mean()),
        "path_to_mark_m": float(to_mark.mean()),
        "completeness": float(np.mean(to_mark <= DRAWING_TOLERANCE_M)),
        "precision": float(np.mean(to_path <= DRAWING_TOLERANCE_M)),
    }


PRECISION_WARNING = 0.9  # below it, a run is told that its mark is not the letter
# over it, a run is told that its tip strayed from the command: over ten times the tip
# RMSE the shipped cell reaches on every arm and surface (0.14-0.15 mm, docs/BENCHMARKS.md)
STRAY_WARNING_M = 2e-3


def run_warnings(metrics: dict) -> list[str]:
    """What a user should be told about a run that completed: results that look like a
    success but leave no mark, a mark that is not the letter, a tip that strayed from its
    command or a force further from its reference than the reference's own size (the
    signs of a loop that oscillates: a force gain too strong for the contact)."""
    warnings = []
    stray = metrics.get("position_rmse_xy_m")
    if stray is not None and stray > STRAY_WARNING_M:
        warnings.append(
            f"the tip strayed {stray * 1e3:.1f} mm RMS from its command along the surface "
            f"(over {STRAY_WARNING_M * 1e3:g} mm): the drawing is not the command"
        )
    rmse, mean_cmd = metrics.get("force_rmse_n"), metrics.get("mean_force_cmd_n")
    touched = metrics.get("contact_fraction", 0.0) > 0.0  # else "never touched" says it
    if touched and rmse is not None and mean_cmd and rmse > mean_cmd:
        warnings.append(
            f"the force's RMSE ({rmse:.2f} N) is over its mean reference ({mean_cmd:.2f} N): "
            "the force does not follow the touch (a force gain too strong for the contact "
            "makes the loop oscillate)"
        )
    if metrics.get("drawing_samples", 0) and metrics.get("contact_fraction", 0.0) == 0.0:
        warnings.append(
            f"the tool never touched the work piece (no force over {CONTACT_THRESHOLD_N} N "
            "while drawing): nothing was drawn"
        )
    elif metrics.get("mark_completeness", 1.0) < 0.5:
        warnings.append(
            f"the marks cover only {metrics['mark_completeness']:.0%} of the commanded path"
        )
    mark_precision = metrics.get("mark_precision")
    if mark_precision is not None and mark_precision < PRECISION_WARNING:
        warnings.append(
            f"only {mark_precision:.0%} of the marked area lies within "
            f"{metrics.get('mark_band_m', MARK_BAND_M) * 1e3:g} mm of the letter's strokes: "
            "the mark is not the letter"
        )
    return warnings


def glyph_warnings(glyphs: list[dict]) -> list[str]:
    """What a user should be told about characters whose marks do not read back as the
    character written (`hcvae_app.legibility`): a touch's swing across its lines is a
    larger part of smaller letters, and below some size it merges the strokes. A user's
    own letter that is none of the reader's glyphs is not judged."""
    from hcvae.letters import GLYPHS

    unread = [
        g for g in glyphs if g["char"] in GLYPHS and g["read_as"] is not None and not g["legible"]
    ]
    if not unread:
        return []
    read = ", ".join(
        f"'{g['char']}' as '{g['read_as']}'"
        if g["read_as"] != g["char"]
        else f"'{g['char']}' too near '{g['runner_up']}'"
        for g in unread
    )
    return [
        f"{len(unread)} of {len(glyphs)} characters do not read back from their marks as "
        f"written ({read}): the letters may be too small for the touch's swing; a larger "
        "size (--size-mm) writes them clearer"
    ]


# The force's tracking at the touch's own frequency: the band searched for the command's
# oscillation [Hz], the band-pass around it (a factor either side), the lags searched [s]
TRACKING_BAND_HZ = (0.5, 30.0)
TRACKING_HALF_WIDTH = 2**0.5
TRACKING_MAX_LAG_S = 0.1


def force_tracking(log: LogTable) -> dict | None:
    """How the measured normal force follows its reference's oscillation, the touch's
    own: the command's frequency (the peak of its spectrum over the strokes, each
    stroke's mean taken out), both forces band-passed around it (zero-phase, one
    Butterworth octave), the gain (the measured oscillation's RMS over the commanded
    one's) and the correlation at the lag that maximises it. None where the strokes are
    too short for the command's frequency.

    The force RMSE says how far the force is from its reference; this says whether the
    touch's learned force oscillation reaches the work piece, and how late."""
    from scipy.signal import butter, sosfiltfilt

    t, stroke, fz, fz_cmd = (np.asarray(log[c]) for c in ("t", "stroke", "fz", "fz_cmd"))
    if len(t) < 3:
        return None
    dt = float(np.median(np.diff(t)))
    runs = [(a, b) for a, b in value_runs(stroke) if stroke[a] >= 0]
    runs = [(a, b) for a, b in runs if b - a > int(1.0 / (TRACKING_BAND_HZ[0] * dt))]
    if not runs:
        return None
    # the command's frequency: the peak of the strokes' mean power spectrum
    n = max(b - a for a, b in runs)
    freqs = np.fft.rfftfreq(n, dt)
    power = sum(np.abs(np.fft.rfft(fz_cmd[a:b] - fz_cmd[a:b].mean(), n)) ** 2 for a, b in runs)
    band = (freqs >= TRACKING_BAND_HZ[0]) & (freqs <= TRACKING_BAND_HZ[1])
    if not band.any() or power[band].max() <= 0:
        return None
    f0 = float(freqs[band][np.argmax(power[band])])
    nyquist = 0.5 / dt
    low, high = f0 / TRACKING_HALF_WIDTH, min(f0 * TRACKING_HALF_WIDTH, 0.95 * nyquist)
    sos = butter(2, [low / nyquist, high / nyquist], btype="band", output="sos")
    pad = 3 * (2 * len(sos) + 1)
    cmd, meas = [], []
    for a, b in runs:
        if b - a > pad:
            cmd.append(sosfiltfilt(sos, fz_cmd[a:b]))
            meas.append(sosfiltfilt(sos, fz[a:b]))
    if not cmd:
        return None
    c_all, m_all = np.concatenate(cmd), np.concatenate(meas)
    rms_cmd = float(np.sqrt(np.mean(c_all**2)))
    if rms_cmd <= 0:
        return None
    best_corr, best_lag = -np.inf, 0
    for lag in range(int(TRACKING_MAX_LAG_S / dt) + 1):  # the measured force behind
        x = np.concatenate([c[: len(c) - lag] for c in cmd])
        y = np.concatenate([m[lag:] for m in meas])
        corr = float(np.corrcoef(x, y)[0, 1]) if x.std() > 0 and y.std() > 0 else 0.0
        if corr > best_corr:
            best_corr, best_lag = corr, lag
    return {
        "frequency_hz": f0,
        "gain": float(np.sqrt(np.mean(m_all**2))) / rms_cmd,
        "correlation": best_corr,
        "lag_s": best_lag * dt,
        "commanded_oscillation_rms_n": rms_cmd,
    }
