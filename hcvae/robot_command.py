"""The robot command of a generated letter or text: its strokes joined by pen-up travel
(lift, move, lower), sampled at the control period, with velocity and acceleration."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from hcvae.decode import Stroke, join_force


@dataclass
class RobotCommand:
    """A continuous command at period `dt`, the paper's channels (x, y, fz, vx, vy) plus
    the pen height z and its velocity, accelerations for feed-forward, and bookkeeping.

    Attributes:
        t: (T,) times [s].
        position: (T, 3) x, y, z [m] in the work-surface frame (surface at z = 0).
        velocity: (T, 3) [m/s].
        acceleration: (T, 3) [m/s^2].
        force: (T,) fz reference [N], pressing positive.
        stroke: (T,) index of the line being drawn (a row of the letters' (M, 6) points,
            counted over the whole text), -1 while the pen is up.
        glyph: (T,) index of the character being drawn (from lowering onto its first
            stroke to lifting off its last), -1 between characters.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    stroke: np.ndarray
    dt: float
    glyph: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def paper_channels(self) -> np.ndarray:
        """(T, 5): x, y, fz, vx, vy, the commands of Sec. III-E."""
        return np.c_[self.position[:, :2], self.force, self.velocity[:, :2]]


def _quintic(p0: np.ndarray, p1: np.ndarray, duration: float, dt: float):
    """Rest-to-rest minimum-jerk move sampled at dt (excluding t = 0)."""
    n = max(1, int(round(duration / dt)))
    s = np.arange(1, n + 1) / n
    T = n * dt
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    acc = (60 * s - 180 * s**2 + 120 * s**3) / T**2
    d = (p1 - p0)[None]
    return p0 + pos[:, None] * d, vel[:, None] * d, acc[:, None] * d


def to_robot_command(
    strokes: list[Stroke],
    *,
    dt: float = 1e-3,
    lift_m: float = 0.005,
    travel_speed: float = 0.08,
    lower_s: float = 0.25,
    settle_s: float = 0.3,
    press_s: float = 0.3,
    approach_m: float = 1e-3,
    approach_s: float = 0.0,
    glyphs: list[int] | None = None,
) -> RobotCommand:
    """Joins strokes into one continuous command at `dt` (the paper's 1 ms).

    Each stroke is interpolated with a clamped cubic spline (zero velocity at its ends, as
    a tool at rest on the surface); between strokes the tool lifts by `lift_m`, moves at
    `travel_speed` with a minimum-jerk profile, and lowers, the force reference ramping
    along. The command starts hovering above the first stroke for `settle_s`.

    Before moving along a stroke, the tool presses at its start for `press_s` with the
    force the touch reaches after its pen-down ramp, and that ramp (the demonstrator's
    hand putting the pen down in ~60 ms) is replaced by the press: an impedance-controlled
    arm settles a force in ~0.1 s, not 60 ms. The press counts as part of the stroke.

    With `approach_s` > 0 the tool lowers to `approach_m` above the surface in `lower_s`
    and then onto it in `approach_s`, so that it lands slowly where the surface is not
    where the model says (`drake_systems.scenario.Scenario.surface_following`).

    Args:
        glyphs: for each stroke, the index of the character it belongs to (None: all 0).
    """
    if not strokes:
        raise ValueError("no strokes to command")
    glyphs = [0] * len(strokes) if glyphs is None else list(glyphs)
    if len(glyphs) != len(strokes):
        raise ValueError(f"{len(glyphs)} glyph indices for {len(strokes)} strokes")
    out = _Segments()  # glyph -1: hovering before the first character
    first = np.r_[strokes[0].xyf[0, :2], lift_m]
    n0 = max(1, int(round(settle_s / dt)))
    out.push(np.tile(first, (n0, 1)), np.zeros((n0, 3)), np.zeros((n0, 3)), np.zeros(n0), -1)
    here = first
    for k, s in enumerate(strokes):
        start = np.r_[s.xyf[0, :2], lift_m]
        dist = float(np.linalg.norm(start[:2] - here[:2]))
        if k and glyphs[k] != glyphs[k - 1]:
            out.glyph = -1  # travelling from one character to the next
        if dist > 1e-6:
            p, v, a = _quintic(here, start, max(0.2, 1.5 * dist / travel_speed), dt)
            out.push(p, v, a, np.zeros(len(p)), -1)
        out.glyph = glyphs[k]
        on_surface = np.r_[s.xyf[0, :2], 0.0]
        samples = join_force(s.xyf[: len(s.xyf) // s.pieces], first=False, last=True)
        shaped = np.concatenate((samples, s.xyf[len(samples) :]))
        f_press = max(float(shaped[0, 2]), 0.0)
        above = np.r_[s.xyf[0, :2], min(approach_m, lift_m / 2)] if approach_s > 0 else None
        _land(out, start, above, on_surface, f_press, lower_s, approach_s, dt)
        n_press = int(round(press_s / dt))
        if n_press:
            still = np.zeros((n_press, 3))
            out.push(
                np.tile(on_surface, (n_press, 1)),
                still,
                still,
                np.full(n_press, f_press),
                s.line[0],
            )
        end_xyf = _draw(out, s, shaped, dt)
        end, up = np.r_[end_xyf[:2], 0.0], np.r_[end_xyf[:2], lift_m]
        p, v, a = _quintic(end, up, lower_s, dt)
        ramp = np.clip(1 - 2 * np.arange(1, len(p) + 1) / len(p), 0, 1)  # first half
        out.push(p, v, a, ramp * max(end_xyf[2], 0.0), -1)
        here = up
    return out.command(dt)


class _Segments:
    """A command's pieces in order, each with its line index and character (`glyph`,
    the character being drawn now; -1 between characters)."""

    def __init__(self):
        self.parts: list[tuple] = []
        self.glyph = -1

    def push(self, p, v, a, f, line) -> None:
        self.parts.append((p, v, a, f, np.broadcast_to(line, len(p)), np.full(len(p), self.glyph)))

    def command(self, dt: float) -> RobotCommand:
        p, v, a, f, line, glyph = (np.concatenate(c) for c in zip(*self.parts, strict=True))
        return RobotCommand(
            t=np.arange(len(p)) * dt,
            position=p,
            velocity=v,
            acceleration=a,
            force=f,
            stroke=line.astype(int),
            dt=dt,
            glyph=glyph.astype(int),
        )


def _land(out: _Segments, start, above, on_surface, f_press, lower_s, approach_s, dt) -> None:
    """The tool lowered from `start` onto the surface, the force reference ramping to
    `f_press` over the second half; with `above` (approach_s > 0): down to it in
    `lower_s`, then slowly onto the surface in `approach_s`, the force ramping along."""
    if above is not None:
        p, v, a = _quintic(start, above, lower_s, dt)
        out.push(p, v, a, np.zeros(len(p)), -1)
        p, v, a = _quintic(above, on_surface, approach_s, dt)
        ramp = np.arange(1, len(p) + 1) / len(p)
    else:
        p, v, a = _quintic(start, on_surface, lower_s, dt)
        ramp = np.clip(2 * np.arange(1, len(p) + 1) / len(p) - 1, 0, 1)  # second half
    out.push(p, v, a, ramp * f_press, -1)


def _draw(out: _Segments, s: Stroke, shaped: np.ndarray, dt: float) -> np.ndarray:
    """The stroke at `dt`: a clamped cubic spline through the decoder's samples (`shaped`,
    its pen-down ramp replaced by the press), each sample drawing the line of the
    decoder's sample nearest in time; returns its last (x, y, fz)."""
    spline = CubicSpline(s.t, shaped, bc_type="clamped")
    n = max(1, int(round(s.t[-1] / dt)))
    tt = np.arange(1, n + 1) * (s.t[-1] / n)
    xyf, dxyf, ddxyf = spline(tt), spline(tt, 1), spline(tt, 2)
    zeros = np.zeros((n, 1))
    nearest = np.minimum(np.searchsorted(s.t, tt), len(s.t) - 1)
    out.push(
        np.c_[xyf[:, :2], zeros],
        np.c_[dxyf[:, :2], zeros],
        np.c_[ddxyf[:, :2], zeros],
        np.maximum(xyf[:, 2], 0.0),
        s.line[nearest],
    )
    return xyf[-1]
