"""Preprocessing of recordings, as in Sec. II-C and III-A of the paper.

- Contact segmentation: a stroke is where the normal force is at least 0.25 N.
- `VAE_point` data: each stroke's start and end point, with force, (M, 6) per letter; a
  curved or cornered stroke is first split into lines (`hcvae.strokes`).
- `CVAE_traj` data: each touch resampled to N = 100 samples and offset to its start point
  (eq. 4), then rotated in 20 degree steps (10 demonstrations x 18 = 180 per direction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from hcvae.recording import CHANNEL, Recording, RecordingError
from hcvae.strokes import consistent_via_points, scale_of
from hcvae_common.runs import true_runs

CONTACT_THRESHOLD_N = 0.25
MIN_STROKE_S = 0.04  # shorter contact blips are sensor noise, not strokes
XYF = [CHANNEL["x"], CHANNEL["y"], CHANNEL["fz"]]


def contact_segments(
    rec: Recording, threshold: float = CONTACT_THRESHOLD_N, min_duration: float = MIN_STROKE_S
) -> list[slice]:
    """Row slices where fz >= threshold, in time order, blips shorter than min_duration dropped."""
    min_rows = max(1, int(round(min_duration / rec.period)))
    runs = true_runs(rec.channel("fz") >= threshold)
    return [slice(a, b) for a, b in runs if b - a >= min_rows]


def stroke_points(rec: Recording) -> np.ndarray:
    """(M, 6): each stroke's (x_start, y_start, fz_start, x_end, y_end, fz_end), eq. (1)."""
    segments = contact_segments(rec)
    if not segments:
        raise RecordingError(f"{rec.source}: no contact (fz never reaches {CONTACT_THRESHOLD_N} N)")
    xyf = rec.data[:, XYF]
    return np.array([np.r_[xyf[s.start], xyf[s.stop - 1]] for s in segments])


@dataclass(frozen=True)
class LetterLines:
    """The lines of R recordings of one letter (`hcvae.strokes`): every pen-down stroke
    split at its via points into lines, with one structure for all recordings.

    Attributes:
        points: (R, S, 6) each line's (x_s, y_s, fz_s, x_e, y_e, fz_e), eq. (1), S lines
            in drawing order; consecutive lines of one stroke share their joint.
        lines_per_stroke: how many of the S lines each pen-down stroke has.
        differing: the recordings whose corners differ from the common structure's in
            some stroke (their via points sit at the common structure's places).
    """

    points: np.ndarray
    lines_per_stroke: tuple[int, ...]
    differing: tuple[str, ...] = ()


def letter_lines(recs: list[Recording]) -> LetterLines:
    """The lines of R recordings of one letter; every one must have the same number of
    pen-down strokes (the data report leaves out those that do not)."""
    paths = []
    for r in recs:
        segments = contact_segments(r)
        if not segments:
            raise RecordingError(
                f"{r.source}: no contact (fz never reaches {CONTACT_THRESHOLD_N} N)"
            )
        paths.append([r.data[s][:, XYF] for s in segments])
    counts = [len(p) for p in paths]
    m = int(np.median(counts))
    for r, c in zip(recs, counts, strict=True):
        if c != m:
            raise RecordingError(
                f"{r.source}: {c} strokes where the other recordings of this letter have {m}"
            )
    heights = [scale_of(p) for p in paths]
    split = [consistent_via_points([p[j] for p in paths], heights) for j in range(m)]
    per_stroke = [vias for vias, _ in split]
    common = np.all([same for _, same in split], axis=0)
    points = np.stack(
        [
            np.concatenate([np.c_[v[:-1], v[1:]] for v in (per_stroke[j][i] for j in range(m))])
            for i in range(len(recs))
        ]
    )
    return LetterLines(
        points,
        tuple(len(per_stroke[j][0]) - 1 for j in range(m)),
        tuple(r.source for r, ok in zip(recs, common, strict=True) if not ok),
    )


def letter_points(recs: list[Recording]) -> np.ndarray:
    """(R, S, 6) line points of R recordings of one letter (`letter_lines`)."""
    return letter_lines(recs).points


def translate(
    points: np.ndarray, copies: int, spread_m: float, rng: np.random.Generator
) -> np.ndarray:
    """Translation augmentation (Sec. II-C): `copies` shifted copies of each (M, 6) sample.

    The first copy is the original; the others are shifted uniformly within +-spread_m.
    """
    out = [points]
    for _ in range(copies - 1):
        shift = rng.uniform(-spread_m, spread_m, (len(points), 1, 2))
        p = points.copy()
        p[..., [0, 1]] += shift
        p[..., [3, 4]] += shift
        out.append(p)
    return np.concatenate(out)


def touch_segment(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """The longest contact segment of a touch recording: times (T,) and (T, 3) x, y, fz."""
    segments = contact_segments(rec)
    if not segments:
        raise RecordingError(f"{rec.source}: no contact (fz never reaches {CONTACT_THRESHOLD_N} N)")
    s = max(segments, key=lambda s: s.stop - s.start)
    return rec.t[s] - rec.t[s.start], rec.data[s][:, XYF]


def resample(t: np.ndarray, xyf: np.ndarray, n: int) -> np.ndarray:
    """Down-samples a (T, C) trajectory to n samples evenly spaced in time.

    A zero-phase Butterworth low-pass at 40 % of the new Nyquist rate comes first, so that
    sensor noise does not alias into the coarser samples (and into eq. 5's derivative).
    """
    new_nyquist = 0.5 * (n - 1) / (t[-1] - t[0])
    old_nyquist = 0.5 / np.median(np.diff(t))
    wn = 0.4 * new_nyquist / old_nyquist
    if wn < 1.0 and len(t) > 15:
        b, a = butter(2, wn)
        xyf = filtfilt(b, a, xyf, axis=0, padlen=min(len(t) - 1, 3 * max(len(a), len(b))))
    grid = np.linspace(t[0], t[-1], n)
    return np.stack([np.interp(grid, t, xyf[:, c]) for c in range(xyf.shape[1])], axis=1)


def offset_to_start(traj: np.ndarray) -> np.ndarray:
    """Eq. (4): x'_n = x_n - x_1, for every channel (position and force)."""
    return traj - traj[..., :1, :]


def rotate_xy(traj: np.ndarray, angle: float) -> np.ndarray:
    """Rotates the x, y channels of (..., N, 3) offset trajectories about their start."""
    c, s = np.cos(angle), np.sin(angle)
    out = traj.copy()
    out[..., 0] = c * traj[..., 0] - s * traj[..., 1]
    out[..., 1] = s * traj[..., 0] + c * traj[..., 1]
    return out


@dataclass(frozen=True)
class TouchDemos:
    """The offset, resampled demonstrations of one touch, before augmentation.

    Attributes:
        trajectories: (R, N, 3) offset x, y, fz.
        durations_s: (R,) time from the first to the last contact sample.
        sources: the recording files.
    """

    trajectories: np.ndarray
    durations_s: np.ndarray
    sources: tuple[str, ...]

    @property
    def lengths_m(self) -> np.ndarray:
        return np.linalg.norm(self.trajectories[:, -1, :2], axis=1)

    @property
    def angles_rad(self) -> np.ndarray:
        return np.arctan2(self.trajectories[:, -1, 1], self.trajectories[:, -1, 0])

    @staticmethod
    def concatenate(parts: list[TouchDemos]) -> TouchDemos:
        """The demonstrations of `parts`, one after another."""
        return TouchDemos(
            np.concatenate([d.trajectories for d in parts]),
            np.concatenate([d.durations_s for d in parts]),
            tuple(src for d in parts for src in d.sources),
        )

    def subset(self, idx) -> TouchDemos:
        """The demonstrations at the indices `idx`, in that order."""
        idx = np.asarray(idx, dtype=int)
        return TouchDemos(
            self.trajectories[idx], self.durations_s[idx], tuple(self.sources[i] for i in idx)
        )


def touch_demos(recs: list[Recording], n: int = 100) -> TouchDemos:
    trajs, durations = [], []
    for r in recs:
        t, xyf = touch_segment(r)
        if len(t) < 4:
            raise RecordingError(f"{r.source}: the contact segment has only {len(t)} samples")
        trajs.append(offset_to_start(resample(t, xyf, n)))
        durations.append(t[-1])
    return TouchDemos(np.stack(trajs), np.array(durations), tuple(r.source for r in recs))


def rotation_augment(
    trajs: np.ndarray, step_deg: float = 20.0, phase_deg: float = 0.0
) -> np.ndarray:
    """Every trajectory rotated by phase + k * step, k = 0 .. 360/step - 1: (R * K, N, 3)."""
    angles = np.deg2rad(phase_deg + np.arange(0, 360, step_deg))
    return np.concatenate([rotate_xy(trajs, a) for a in angles])


def reciprocation(traj: np.ndarray) -> np.ndarray:
    """The back-and-forth motion of an offset (N, 3) touch trajectory, (N,) metres: its
    motion along or across the chord, whichever swings more, less the smooth progress
    along the line (a cubic fit over the stroke's time)."""
    chord = traj[-1, :2]
    length = np.linalg.norm(chord)
    d = chord / length if length > 1e-9 else np.array([1.0, 0.0])
    normal = np.array([-d[1], d[0]])
    tau = np.linspace(0, 1, len(traj))
    best, best_swing = None, -1.0
    for axis in (d, normal):
        s = traj[:, :2] @ axis
        s = s - np.polyval(np.polyfit(tau, s, 3), tau)
        swing = float(np.std(s))
        if swing > best_swing:
            best, best_swing = s, swing
    return best


def swing_amplitude(traj: np.ndarray) -> float:
    """The RMS [m] of `reciprocation`: how wide a touch swings back and forth."""
    return float(np.std(reciprocation(traj)))


def count_cycles(traj: np.ndarray) -> int:
    """Back-and-forth cycles of an offset (N, 3) touch trajectory: each pair of sign
    changes of its `reciprocation`, ignoring wiggles below 20 % of the largest swing
    (hysteresis)."""
    s = reciprocation(traj)
    level = 0.2 * np.max(np.abs(s))
    sign, changes = 0, 0
    for v in s:
        if abs(v) < level:
            continue
        sv = 1 if v > 0 else -1
        if sign and sv != sign:
            changes += 1
        sign = sv
    return (changes + 1) // 2
