"""A seeded synthetic demonstrator that writes recordings the way a person produces them.

There is no human data in this project, so this stands in for the paper's OptiTrack +
force-sensor sessions (Sec. III-A). It writes the recording format of `hcvae.recording`,
so every later step runs exactly as it would on real recordings.

- Letters: a pen writes each of the 36 glyphs (`hcvae.letters`: the 26 capitals and the 10
  digits, curves included) 20 times, stroke by stroke, lifting the pen
  between strokes, with human variation in position, size, slant, speed, pauses and force.
- Touch: one line drawn with the fine reciprocating motion of Sec. II, for two tools (pen,
  grinding tool), two lengths (short, long) and three directions, 10 times each.
  - The pen hatches across the line (a zigzag of line width) at about 1 N.
  - The grinding tool presses about 3.5x harder and reciprocates *along* the line, going
    back over what it has just ground, more slowly and with fewer cycles.

The layout written by `write_dataset`:

    DIR/letters/<letter>/<letter>_<rep>.csv
    DIR/touch/<tool>-<length>/<tool>-<length>_a<angle>_<rep>.csv
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hcvae.letters import LETTERS, glyph_strokes
from hcvae.recording import save_recording
from hcvae.strokes import arc_length, at_fractions
from hcvae.tool import TOOL_SPECS

PERIOD_S = 0.008  # the paper's capture period
HOVER_M = 0.008  # pen-up height
LIFT_S = 0.15  # time to lower onto / lift off the surface
RAMP_S = 0.06  # force build-up / release at a stationary tip
MOCAP_NOISE_M = 5e-5
FORCE_NOISE_N = 0.02


@dataclass(frozen=True)
class TouchStyle:
    """How one tool draws one line with its touch.

    Args:
        tool: "pen" or "grinding".
        length_range_m: the demonstrated line lengths are drawn uniformly from this range.
        cycles: back-and-forth cycles per line.
        duration_s: time for a line of the range's mid length.
        force_n: mean pressing force.
        force_modulation: relative force swing over one cycle.
        across_m: half-amplitude of the motion across the line (hatching).
        along_m: half-amplitude of the motion along the line (reciprocation).
        friction: tangential/normal force ratio.
    """

    tool: str
    length_range_m: tuple[float, float]
    cycles: int
    duration_s: float
    force_n: float
    force_modulation: float
    across_m: float
    along_m: float
    friction: float


# each tool presses with its `ToolSpec.drawing_force_n`, the force a drawing is given
_PEN_N, _GRINDER_N = TOOL_SPECS["pen"].drawing_force_n, TOOL_SPECS["grinder"].drawing_force_n
TOUCH_STYLES: dict[str, TouchStyle] = {
    "pen-short": TouchStyle("pen", (0.010, 0.026), 5, 1.6, _PEN_N, 0.12, 0.0016, 0.0002, 0.3),
    "pen-long": TouchStyle("pen", (0.020, 0.056), 8, 2.6, _PEN_N, 0.12, 0.0020, 0.0003, 0.3),
    "grinding-short": TouchStyle(
        "grinding", (0.010, 0.026), 3, 2.0, _GRINDER_N, 0.2, 0.0004, 0.0040, 0.5
    ),
    "grinding-long": TouchStyle(
        "grinding", (0.020, 0.056), 5, 3.2, _GRINDER_N, 0.2, 0.0005, 0.0060, 0.5
    ),
}
TOUCH_ANGLES_DEG: tuple[float, ...] = (0.0, 45.0, 90.0)
LETTER_REPETITIONS = 20
TOUCH_REPETITIONS = 10
# the touches the demonstrator writes, and so the shipped touch models
TOUCHES: tuple[str, ...] = tuple(TOUCH_STYLES)


def _envelope(tau: np.ndarray, edge: float = 0.08) -> np.ndarray:
    """0 at both ends, 1 in the middle, smooth (for motion that starts and ends on the line)."""
    s = np.clip(np.minimum(tau, 1 - tau) / edge, 0, 1)
    return s * s * (3 - 2 * s)


def _minimum_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0, 1)
    return s**3 * (10 - 15 * s + 6 * s**2)


class _Writer:
    """Accumulates (t, x, y, z, fz) samples of one recording at the capture period."""

    def __init__(self, rng: np.random.Generator, p0: np.ndarray, friction: float):
        self.rng = rng
        self.friction = friction
        self.samples: list[np.ndarray] = []  # rows of (x, y, z, fz)
        self.p = np.array([p0[0], p0[1], HOVER_M])

    def _n(self, duration: float) -> int:
        return max(1, int(round(duration / PERIOD_S)))

    def hold(self, duration: float, fz: float | np.ndarray = 0.0) -> None:
        n = self._n(duration)
        rows = np.tile(np.r_[self.p, 0.0], (n, 1))
        rows[:, 3] = fz if np.isscalar(fz) else np.interp(np.linspace(0, 1, n), [0, 1], fz)
        self.samples.append(rows)

    def move(self, target: np.ndarray, duration: float) -> None:
        n = self._n(duration)
        s = _minimum_jerk(np.arange(1, n + 1) / n)[:, None]
        path = self.p + s * (target - self.p)
        self.samples.append(np.c_[path, np.zeros(n)])
        self.p = np.asarray(target, dtype=float).copy()

    def press_path(self, xy: np.ndarray, fz: np.ndarray) -> None:
        """In contact: the tip follows `xy` on the surface with normal force `fz`."""
        z = -2e-5 * fz  # the surface yields a little under the tip
        self.samples.append(np.c_[xy, z, fz])
        self.p = np.array([xy[-1, 0], xy[-1, 1], 0.0])

    def recording(self) -> np.ndarray:
        rng = self.rng
        rows = np.concatenate(self.samples)
        n = len(rows)
        t = np.arange(n) * PERIOD_S
        pos = rows[:, :3] + rng.normal(0, MOCAP_NOISE_M, (n, 3))
        fz_true = np.maximum(rows[:, 3], 0.0)
        in_contact = fz_true > 0
        fz = fz_true + rng.normal(0, FORCE_NOISE_N, n)
        # friction drags the surface along the tip's velocity
        v = np.gradient(rows[:, :2], PERIOD_S, axis=0)
        speed = np.linalg.norm(v, axis=1, keepdims=True)
        direction = np.where(speed > 1e-4, v / np.maximum(speed, 1e-9), 0.0)
        fxy = self.friction * fz_true[:, None] * direction * in_contact[:, None]
        fxy += rng.normal(0, FORCE_NOISE_N, (n, 2))
        # moment about the sensor origin of the force on the surface (pressing is -z)
        force = np.c_[fxy, -fz]
        moment = np.cross(pos, force)
        # a hand-held tool: tilted, wobbling slowly
        k = np.arange(n)
        phase = rng.uniform(0, 2 * np.pi, 3)
        rpy = np.c_[
            0.35 + 0.03 * np.sin(2 * np.pi * k / 400 + phase[0]),
            0.10 + 0.03 * np.sin(2 * np.pi * k / 310 + phase[1]),
            0.50 + 0.05 * np.sin(2 * np.pi * k / 520 + phase[2]),
        ] + rng.normal(0, 2e-3, (n, 3))
        return np.c_[t, pos, rpy, fxy, fz, moment]


def drifting_force(rng: np.random.Generator, n: int, level: float) -> np.ndarray:
    """A human's slowly drifting pressing force over n samples."""
    drift = np.cumsum(rng.normal(0, 1, n))
    drift = (drift - drift.mean()) / (np.abs(drift).max() + 1e-9)
    return level * (1 + 0.03 * drift)


def _along(path: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points of a polyline at arc-length fractions s, and its unit normals there."""
    pts = at_fractions(path, s)
    tangent = np.gradient(pts, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    return pts, np.c_[-tangent[:, 1], tangent[:, 0]]


def letter_recording(char: str, rng: np.random.Generator) -> np.ndarray:
    """One pen demonstration of `char`: (T, 13) in the recording format."""
    strokes = glyph_strokes(char)  # polylines, metres
    # human variation, per repetition
    scale = rng.normal(1.0, 0.04)
    theta = np.deg2rad(rng.normal(0.0, 1.5))
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    offset = rng.normal(0.0, 0.0015, 2)
    speed = 0.06 * rng.normal(1.0, 0.12)  # m/s while drawing
    force = rng.normal(1.0, 0.12)
    paths = []
    for path in strokes:
        # per-stroke placement: its start and end land apart, the rest of it blends along
        shift = rng.normal(0.0, 4e-4, (2, 2))
        w = (arc_length(path) / max(arc_length(path)[-1], 1e-12))[:, None]
        paths.append((path * scale @ rot.T + offset) + (1 - w) * shift[0] + w * shift[1])
    writer = _Writer(rng, paths[0][0], friction=0.3)
    writer.hold(rng.uniform(0.15, 0.3))
    for path in paths:
        start, end = path[0], path[-1]
        writer.move(np.r_[start, HOVER_M], max(0.2, np.linalg.norm(writer.p[:2] - start) / 0.12))
        writer.move(np.r_[start, 0.0], LIFT_S)
        f = force * rng.normal(1.0, 0.04)
        writer.hold(RAMP_S, np.array([0.0, f]))
        length = arc_length(path)[-1]
        n = max(8, int(round(length / speed * rng.normal(1.0, 0.05) / PERIOD_S)))
        s = _minimum_jerk(np.arange(1, n + 1) / n)
        xy, normal = _along(path, s)
        bow = rng.normal(0.0, 3e-4) * np.sin(np.pi * s)  # a hand's slight curve
        writer.press_path(xy + bow[:, None] * normal, drifting_force(rng, n, f))
        writer.hold(RAMP_S, np.array([f, 0.0]))
        writer.move(np.r_[end, HOVER_M], LIFT_S)
        writer.hold(rng.uniform(0.05, 0.25))
    return writer.recording()


def touch_path(
    style: TouchStyle, length: float, angle: float, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The reciprocating path (n, 2) from the origin and its force (n,) for one line."""
    tau = np.linspace(0, 1, n)
    # a person's tempo wanders within the line
    warp = (
        tau
        + rng.normal(0, 0.012) * np.sin(2 * np.pi * tau)
        + rng.normal(0, 0.006) * np.sin(4 * np.pi * tau + rng.uniform(0, 2 * np.pi))
    )
    warp = np.clip(warp, 0, 1)
    env = _envelope(warp)
    cyc = 2 * np.pi * style.cycles * warp
    across = style.across_m * rng.normal(1.0, 0.1) * np.sin(cyc) * env
    along = style.along_m * rng.normal(1.0, 0.1) * np.sin(cyc) * env
    u = length * (0.7 * warp + 0.3 * _minimum_jerk(warp)) + along
    d = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-d[1], d[0]])
    xy = u[:, None] * d + across[:, None] * normal
    fm = style.force_modulation * rng.normal(1.0, 0.1)
    if style.tool == "pen":
        # a little extra pressure at each turn of the hatching
        swing = np.cos(2 * cyc)
    else:
        # the grinder bears down on the forward push
        swing = np.cos(cyc)
    force = drifting_force(rng, n, style.force_n * rng.normal(1.0, 0.06)) * (1 + fm * swing * env)
    return xy, force


def touch_recording(style: TouchStyle, angle_deg: float, rng: np.random.Generator) -> np.ndarray:
    """One demonstration of a touch: a single line at `angle_deg`, (T, 13)."""
    lo, hi = style.length_range_m
    length = rng.uniform(lo, hi)
    # longer lines take longer, sub-linearly, and tempo varies between repetitions
    mid = (lo + hi) / 2
    duration = style.duration_s * (length / mid) ** 0.5 * rng.normal(1.0, 0.08)
    angle = np.deg2rad(angle_deg + rng.normal(0.0, 2.0))
    n = int(round(duration / PERIOD_S))
    xy, force = touch_path(style, length, angle, n, rng)
    start = rng.normal(0.0, 0.01, 2)
    writer = _Writer(rng, start, friction=style.friction)
    writer.hold(rng.uniform(0.15, 0.3))
    writer.move(np.r_[start, 0.0], LIFT_S)
    writer.hold(RAMP_S, np.array([0.0, force[0]]))
    writer.press_path(start + xy, force)
    writer.hold(RAMP_S, np.array([force[-1], 0.0]))
    writer.move(np.r_[writer.p[:2], HOVER_M], LIFT_S)
    writer.hold(rng.uniform(0.15, 0.3))
    return writer.recording()


def write_dataset(
    out_dir: str | os.PathLike,
    *,
    seed: int = 0,
    letters: tuple[str, ...] = LETTERS,
    touches: tuple[str, ...] = tuple(TOUCH_STYLES),
    letter_repetitions: int = LETTER_REPETITIONS,
    touch_repetitions: int = TOUCH_REPETITIONS,
) -> Path:
    """Writes the synthetic demonstrations under `out_dir` and returns it.

    The same seed writes the same files, byte for byte.
    """
    out = Path(out_dir)
    for i, char in enumerate(letters):
        rng = np.random.default_rng([seed, 1, LETTERS.index(char) if char in LETTERS else i])
        for rep in range(letter_repetitions):
            save_recording(
                out / "letters" / char / f"{char}_{rep:02d}.csv", letter_recording(char, rng)
            )
    for name in touches:
        style = TOUCH_STYLES[name]
        rng = np.random.default_rng([seed, 2, list(TOUCH_STYLES).index(name)])
        for angle in TOUCH_ANGLES_DEG:
            for rep in range(touch_repetitions):
                path = out / "touch" / name / f"{name}_a{int(angle):03d}_{rep:02d}.csv"
                save_recording(path, touch_recording(style, angle, rng))
    return out


def touch_draws(
    seeds,
    touches: tuple[str, ...] = tuple(TOUCH_STYLES),
    touch_repetitions: int = TOUCH_REPETITIONS,
) -> dict:
    """{touch: TouchDemos} of the demonstrator's draws for `seeds`, pooled in seed order,
    each source named ``seed<S>/<file>``: written and read back as `write_dataset` and
    `hcvae-train` do, so the demonstrations are those a training on that seed sees."""
    from hcvae.preprocess import TouchDemos, touch_demos
    from hcvae.recording import load_folder

    parts = {name: [] for name in touches}
    for seed in seeds:
        with tempfile.TemporaryDirectory() as tmp:
            data = write_dataset(
                tmp, seed=seed, letters=(), touches=touches, touch_repetitions=touch_repetitions
            )
            for name in touches:
                d = touch_demos(load_folder(data / "touch" / name))
                sources = tuple(f"seed{seed}/{Path(src).name}" for src in d.sources)
                parts[name].append(TouchDemos(d.trajectories, d.durations_s, sources))
    return {name: TouchDemos.concatenate(p) for name, p in parts.items()}
