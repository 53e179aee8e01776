"""CommandSamples: the command trajectory (`signals.Command` over time) as its knots,
with the compiled lookup that the touch source and the controller share."""

from __future__ import annotations

import numba
import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_systems.signals import Command, index, size

_STROKE, _GLYPH = index(Command, "stroke"), index(Command, "glyph")


class CommandSamples:
    """A command trajectory as its knots: evaluated linearly between them, the last value
    held after the end and the first before the start, the stroke and glyph indices taken
    from the nearer knot (`command_at`); as `PiecewisePolynomial.FirstOrderHold` of the
    same knots evaluates, but in a compiled lookup of a few microseconds where Drake's
    `value` evaluates each of the command's 26 rows as a Polynomial, tens of
    microseconds a step through pydrake (and a C++ TrajectorySource of the same
    trajectory made the station slower than this lookup in Python)."""

    def __init__(self, times: np.ndarray, values: np.ndarray):
        self.times = np.ascontiguousarray(times, dtype=float)  # (K,)
        self.values = np.ascontiguousarray(values, dtype=float)  # (K, size(Command))
        if self.times.ndim != 1 or self.values.shape != (len(self.times), size(Command)):
            raise ValueError(
                f"{len(self.times)} knots need values of shape ({len(self.times)}, "
                f"{size(Command)}), got {self.values.shape}"
            )

    @staticmethod
    def empty() -> CommandSamples:
        return CommandSamples.constant(np.zeros(size(Command)))

    @staticmethod
    def constant(command) -> CommandSamples:
        """A trajectory that holds one `signals.Command` vector at all times."""
        return CommandSamples(np.zeros(1), np.asarray(command, dtype=float)[None, :])

    def trajectory(self) -> PiecewisePolynomial:
        """The same trajectory as Drake's FirstOrderHold (its index rows interpolated)."""
        if len(self.times) == 1:
            return PiecewisePolynomial(self.values[0])
        return PiecewisePolynomial.FirstOrderHold(self.times, self.values.T)

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def at(self, t: float) -> np.ndarray:
        """The command at time `t`."""
        return command_at(self.times, self.values, float(t))

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """The commands (K, size(Command)) at the times t (K,)."""
        return _commands_at(self.times, self.values, np.ascontiguousarray(t, dtype=float))


@numba.njit(cache=True)
def command_at(times, values, t):
    """A `CommandSamples`' value at time t: linear between the knots `times` (values:
    one row per knot), held outside them, the stroke and glyph indices the nearer knot's
    (compiled: the controller's kernel calls it every step)."""
    k = np.searchsorted(times, t, side="right") - 1
    if k >= times.shape[0] - 1:
        return values[times.shape[0] - 1].copy()
    if k < 0:
        return values[0].copy()
    s = (t - times[k]) / (times[k + 1] - times[k])
    out = values[k] + s * (values[k + 1] - values[k])
    nearer = k if s < 0.5 else k + 1
    out[_STROKE] = values[nearer, _STROKE]
    out[_GLYPH] = values[nearer, _GLYPH]
    return out


@numba.njit(cache=True)
def _commands_at(times, values, t):
    out = np.empty((t.shape[0], values.shape[1]))
    for i in range(t.shape[0]):
        out[i] = command_at(times, values, t[i])
    return out


def with_approach(samples: CommandSamples, p0_W, duration_s: float) -> CommandSamples:
    """`samples` delayed by `duration_s`, after an approach of the tip from `p0_W` to the
    first command's position along a straight minimum-jerk path (zero velocity and
    acceleration at both ends), the rest of the first command (its frame, its zero force,
    its stroke index) held. A real arm starts where it is, not at the plan's start
    posture: this is its slow way there."""
    first = samples.values[0]
    p0, p1 = np.asarray(p0_W, dtype=float), first[:3]
    if duration_s <= 0:
        return samples
    s = np.linspace(0.0, 1.0, max(2, int(np.ceil(duration_s / 5e-3)) + 1))
    T = float(duration_s)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    accel = (60 * s - 180 * s**2 + 120 * s**3) / T**2
    values = np.repeat(first[None, :], len(s), axis=0)
    d = p1 - p0
    values[:, 0:3] = p0 + shape[:, None] * d
    values[:, 3:6] = rate[:, None] * d
    values[:, 6:9] = accel[:, None] * d
    times = np.r_[s[:-1] * T, samples.times + T]
    return CommandSamples(times, np.vstack([values[:-1], samples.values]))
