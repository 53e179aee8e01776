"""TouchTrajectorySource: the lower level of the paper's hierarchy (CVAE_traj's decoder)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector,
    LeafSystem,
    NumericParameterIndex,
    ValueProducer,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_systems.command_samples import CommandSamples
from drake_systems.signals import Command, size
from drake_systems.surfaces import Surface
from hcvae.adapters import TouchGenerator
from hcvae.decode import hierarchical_decode, touch_latents
from hcvae.robot_command import to_robot_command

FRAME_CUTOFF_HZ = 2.0


class TouchTrajectorySource(LeafSystem):
    """Writes the strokes it is given with a learned touch, as commands over time.

    .. pydrake_system::

        name: TouchTrajectorySource
        input_ports:
        - stroke_points
        output_ports:
        - command_samples
        - command

    ``command_samples`` is the command trajectory, a `CommandSamples` (its knots at `dt`,
    first-order hold between them), computed from the ``stroke_points`` input (a
    StrokeOrderSource's output) and the ``latent_seed`` parameter: the CVAE_traj decoder
    runs on each stroke's offset end point (Sec. II-B) and the strokes are joined with
    pen-up travel (lift, move, lower). Drake caches it in the Context: a context that
    carries other stroke points or another seed gets its own trajectory; nothing goes
    stale. The station's controller reads it and evaluates it at its own sample times
    (one Python call a step fewer than reading ``command``; docs/DESIGN.md "Step cost").

    ``command`` (`signals.Command`) is that trajectory at the context's time; it holds
    its last value after the end.

    The ``latent_seed`` parameter (one value) selects z_traj through
    `hcvae.decode.touch_latents`; NaN decodes z_traj = 0.

    The letter is drawn in the `surface`'s coordinates (u, v) (`drake_systems.surfaces`;
    the letter frame's origin at the surface's centre), and each sample is mapped to the
    world with the surface frame there (its u tangent and normal, the command's ``t``
    and ``n``); velocities and accelerations through the map's derivative, the latter
    with the path's curvature.

    Heights, along the normal: in contact, the commanded height is the surface plus
    `contact_z_offset_m`; with the tool up it is the surface plus `lift_m` plus the
    offset, but never less than `min_clearance_m` above the surface, so that the tool
    starts and travels above the work piece whatever the offset.
    """

    def __init__(
        self,
        *,
        touch: TouchGenerator,
        num_strokes: int,
        surface: Surface,
        contact_z_offset_m: float = 0.0,
        lift_m: float = 0.005,
        min_clearance_m: float = 0.002,
        seed: int | None = None,
        dt: float = 1e-3,
        lines_per_stroke: tuple[int, ...] | None = None,
        glyph_of_stroke: tuple[int, ...] | None = None,
        approach_s: float = 0.0,
    ):
        """`lines_per_stroke` and `glyph_of_stroke` are the StrokeOrderSource's: which
        lines make each pen-down stroke (None: one each) and which character each
        stroke belongs to (None: all the one letter's). `approach_s` > 0 lands the tool
        slowly over its last millimetre (`hcvae.robot_command.to_robot_command`)."""
        super().__init__()
        if not 0 < min_clearance_m <= lift_m:
            raise ValueError("min_clearance_m must be in (0, lift_m]")
        self.touch = touch
        self.num_strokes = num_strokes
        self.lines_per_stroke = (
            (1,) * num_strokes if lines_per_stroke is None else tuple(lines_per_stroke)
        )
        if sum(self.lines_per_stroke) != num_strokes:
            raise ValueError(f"lines_per_stroke {self.lines_per_stroke} is not {num_strokes} lines")
        self.glyph_of_stroke = glyph_of_stroke
        self.surface = surface
        self._z_contact = float(contact_z_offset_m)
        self._min_clearance = float(min_clearance_m)
        self._lift = float(lift_m)
        self._dt = dt
        self._approach_s = float(approach_s)
        self.stroke_points_input = self.DeclareVectorInputPort("stroke_points", 6 * num_strokes)
        self._seed_index = self.DeclareNumericParameter(
            BasicVector([math.nan if seed is None else float(seed)])
        )
        self._samples_cache = self.DeclareCacheEntry(
            description="command samples",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(CommandSamples.empty()).Clone,
                calc=self._calc_samples,
            ),
            prerequisites_of_calc={
                self.input_port_ticket(self.stroke_points_input.get_index()),
                self.numeric_parameter_ticket(NumericParameterIndex(self._seed_index)),
            },
        )
        self.command_samples_output = self.DeclareAbstractOutputPort(
            "command_samples",
            alloc=AbstractValue.Make(CommandSamples.empty()).Clone,
            calc=lambda context, value: value.set_value(self._samples_cache.Eval(context)),
            prerequisites_of_calc={self._samples_cache.ticket()},
        )
        self.command_output = self.DeclareVectorOutputPort(
            "command",
            size(Command),
            self._calc_command,
            prerequisites_of_calc={self.time_ticket(), self._samples_cache.ticket()},
        )
        # the trajectory as a PiecewisePolynomial, built only where someone asks for it
        # (constructing it costs 0.2 s on a letter)
        self._trajectory_cache = self.DeclareCacheEntry(
            description="command trajectory",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(PiecewisePolynomial()).Clone,
                calc=lambda context, value: value.set_value(
                    self._samples_cache.Eval(context).trajectory()
                ),
            ),
            prerequisites_of_calc={self._samples_cache.ticket()},
        )

    @property
    def seed_parameter_index(self) -> int:
        """The index of the ``latent_seed`` numeric parameter."""
        return self._seed_index

    def trajectory(self, context) -> PiecewisePolynomial:
        """The command trajectory of `context` (rows: `signals.Command`)."""
        return self._trajectory_cache.Eval(context)

    def samples(self, context) -> CommandSamples:
        """The command trajectory of `context` as its knots (``command_samples``)."""
        return self._samples_cache.Eval(context)

    def make_samples(self, stroke_points: np.ndarray, seed: int | None) -> CommandSamples:
        """The command trajectory's knots for the stroke points and seed (what
        ``command_samples`` gives)."""
        return command_samples(
            stroke_points,
            seed,
            touch=self.touch,
            surface=self.surface,
            lines_per_stroke=self.lines_per_stroke,
            glyph_of_stroke=self.glyph_of_stroke,
            contact_z_offset_m=self._z_contact,
            lift_m=self._lift,
            min_clearance_m=self._min_clearance,
            dt=self._dt,
            approach_s=self._approach_s,
        )

    def _calc_samples(self, context, value):
        seed = context.get_numeric_parameter(self._seed_index).GetAtIndex(0)
        points = self.stroke_points_input.Eval(context)
        value.set_value(self.make_samples(points, None if math.isnan(seed) else int(seed)))

    def _calc_command(self, context, output):
        output.SetFromVector(self._samples_cache.Eval(context).at(context.get_time()))


def command_samples(
    stroke_points: np.ndarray,
    seed: int | None,
    *,
    touch: TouchGenerator,
    surface: Surface,
    lines_per_stroke: tuple[int, ...],
    glyph_of_stroke: tuple[int, ...] | None,
    contact_z_offset_m: float,
    lift_m: float,
    min_clearance_m: float,
    dt: float,
    approach_s: float = 0.0,
) -> CommandSamples:
    """The command trajectory's knots (`TouchTrajectorySource`'s ``command_samples``) for
    `stroke_points` and the latent `seed`: the strokes decoded with the touch, joined with
    pen-up travel and mapped onto the surface (heights: `TouchTrajectorySource`)."""
    points = np.asarray(stroke_points, dtype=float).reshape(-1, 6)
    z_traj = touch_latents(seed, touch, points)
    strokes = hierarchical_decode(points, touch, z_traj=z_traj, lines_per_stroke=lines_per_stroke)
    cmd = to_robot_command(
        strokes, dt=dt, lift_m=lift_m, glyphs=glyph_of_stroke, approach_s=approach_s
    )
    # the command's height runs from 0 (on the surface) to lift_m (up): map it
    # affinely onto [contact height, tool-up height] above the surface
    tool_up_m = max(lift_m + contact_z_offset_m, min_clearance_m)
    gain = (tool_up_m - contact_z_offset_m) / lift_m
    uv = cmd.position[:, :2]
    h = contact_z_offset_m + gain * cmd.position[:, 2]
    uvh_rate = cmd.velocity * [1.0, 1.0, gain]
    uvh_acc = cmd.acceleration * [1.0, 1.0, gain]
    position = surface.point(uv, h)
    J = surface.tangent_map(uv, h)
    velocity = np.einsum("kij,kj->ki", J, uvh_rate)
    # d/dt (J rate) = J rate' + J' rate: the second term is the path's curvature (on a
    # 0.1 m cylinder, 0.1 m/s of travel asks 0.1 m/s^2 towards the axis, 1 mm of error
    # on Table II's soft normal axis without it); zero on the plate, whose J is fixed
    J_rate = np.gradient(J, cmd.t, axis=0) if len(cmd.t) > 1 else np.zeros_like(J)
    acceleration = np.einsum("kij,kj->ki", J, uvh_acc) + np.einsum("kij,kj->ki", J_rate, uvh_rate)
    # the frame (the tool's orientation and the gains' axes) at the path low-passed
    # at FRAME_CUTOFF_HZ: the touch's own reciprocation (a few mm at 3-6 Hz) would
    # otherwise swing the wrist back and forth for a surface that barely turns under
    # it (1.5 mm on a 0.25 m dome: 0.006 rad)
    frames = surface.frames(_low_pass(uv, dt, FRAME_CUTOFF_HZ))
    omega, alpha = _angular_rates(frames, cmd.t)
    values = np.c_[
        position,
        velocity,
        acceleration,
        cmd.force,
        uv,
        frames[:, :, 0],
        frames[:, :, 2],
        omega,
        alpha,
        cmd.stroke,
        cmd.glyph,
    ]
    return CommandSamples(cmd.t, values)


def _angular_rates(frames: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The angular velocity w = vee(R' R^T) and acceleration (K, 3) of frames (K, 3, 3)
    sampled at t, by central differences (zero on the plate, whose frame is fixed)."""
    if len(t) < 2:
        return np.zeros((len(t), 3)), np.zeros((len(t), 3))
    W = np.einsum("kij,klj->kil", np.gradient(frames, t, axis=0), frames)
    omega = 0.5 * np.c_[W[:, 2, 1] - W[:, 1, 2], W[:, 0, 2] - W[:, 2, 0], W[:, 1, 0] - W[:, 0, 1]]
    return omega, np.gradient(omega, t, axis=0)


def _low_pass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """`x` (K, d) sampled at dt, zero-phase low-passed (scipy's second-order Butterworth,
    forwards and backwards); returned as it is where too short to filter."""
    from scipy.signal import butter, filtfilt

    b, a = butter(2, cutoff_hz * 2 * dt)
    return filtfilt(b, a, x, axis=0) if len(x) > 3 * max(len(a), len(b)) else x
