"""TouchTrajectorySource: the lower level of the paper's hierarchy (CVAE_traj's decoder)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from hcvae.generate import TouchModel, hierarchical_decode, to_robot_command

# x, y, z, vx, vy, vz, ax, ay, az [world, SI], fz [N, pressing positive], stroke index
COMMAND_SIZE = 11


class TouchTrajectorySource(LeafSystem):
    """Writes the strokes it is given with a learned touch, as commands over time.

    .. pydrake_system::

        name: TouchTrajectorySource
        input_ports:
        - stroke_points
        output_ports:
        - command

    At initialization it reads ``stroke_points`` (from a StrokeOrderSource), runs the
    CVAE_traj decoder on each stroke's offset end point (Sec. II-B), joins the strokes with
    pen-up travel (lift, move, lower) at 1 ms, and keeps the result as a
    PiecewisePolynomial in its abstract state. The outputs evaluate that trajectory at the
    context's time:

    ``command`` (11): the tip's position, velocity and acceleration in the world frame,
    the normal-force reference fz [N] (pressing positive), and the index of the stroke
    being drawn (-1 while the tool is up). One port, so that one trajectory evaluation
    serves the step.

    The letter frame's origin is placed at `p_WLetter` on the surface; in contact, the
    commanded height is the surface height plus `contact_z_offset_m`.
    """

    def __init__(
        self,
        *,
        touch: TouchModel,
        num_strokes: int,
        p_WLetter: np.ndarray,
        contact_z_offset_m: float = 0.0,
        lift_m: float = 0.005,
        seed: int | None = None,
        dt: float = 1e-3,
    ):
        super().__init__()
        self.touch = touch
        self.num_strokes = num_strokes
        self._p_WLetter = np.asarray(p_WLetter, dtype=float)
        self._z_offset = float(contact_z_offset_m)
        self._lift = float(lift_m)
        self._seed = seed
        self._dt = dt
        self.stroke_points_input = self.DeclareVectorInputPort("stroke_points", 6 * num_strokes)
        # until initialization: the tool up at the letter's origin (stroke index -1)
        self._traj_index = self.DeclareAbstractState(
            AbstractValue.Make(
                PiecewisePolynomial(np.r_[np.zeros(COMMAND_SIZE - 1), -1.0][:, None])
            )
        )
        self.command_output = self.DeclareVectorOutputPort(
            "command",
            COMMAND_SIZE,
            self._calc_command,
            prerequisites_of_calc={
                self.time_ticket(),
                self.abstract_state_ticket(self._traj_index),
            },
        )
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)

    def make_trajectory(self, stroke_points: np.ndarray) -> PiecewisePolynomial:
        """The command trajectory (the 11 rows of `command`) for the stroke points."""
        points = np.asarray(stroke_points, dtype=float).reshape(self.num_strokes, 6)
        rng = np.random.default_rng(self._seed) if self._seed is not None else None
        strokes = hierarchical_decode(points, self.touch, rng=rng)
        cmd = to_robot_command(strokes, dt=self._dt, lift_m=self._lift)
        position = cmd.position + self._p_WLetter
        position[:, 2] += self._z_offset
        values = np.c_[position, cmd.velocity, cmd.acceleration, cmd.force, cmd.stroke].T
        return PiecewisePolynomial.FirstOrderHold(cmd.t, values)

    def _initialize(self, context, state):
        points = self.stroke_points_input.Eval(context)
        state.get_mutable_abstract_state(self._traj_index).set_value(self.make_trajectory(points))
        return EventStatus.Succeeded()

    def _calc_command(self, context, output):
        traj = context.get_abstract_state(self._traj_index).get_value()
        value = traj.value(min(context.get_time(), traj.end_time()))[:, 0]
        value[10] = round(value[10])  # between two samples, the index is the nearer one's
        output.SetFromVector(value)
