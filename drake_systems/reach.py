"""Inverse kinematics: the arm's joint positions for tip positions, and the reach check."""

from __future__ import annotations

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

# a seed for the drawing posture: elbow up, tool pointing down
Q_SEED = np.array([0.0, 0.67, 1.77, 0.0, 0.70, 0.0])


class OutOfReachError(ValueError):
    """A commanded tip position the arm cannot reach with the tool pointing down."""


def solve_tip_ik(
    plant,
    tip_frame,
    p_WTip: np.ndarray,
    q_seed: np.ndarray,
    *,
    tolerance_m: float = 1e-5,
    max_tilt_rad: float = 1e-3,
) -> np.ndarray | None:
    """Joint positions placing the tip at p_WTip with the tool axis pointing down, or None."""
    ik = InverseKinematics(plant, with_joint_limits=True)
    world = plant.world_frame()
    p = np.asarray(p_WTip, dtype=float)
    ik.AddPositionConstraint(tip_frame, [0, 0, 0], world, p - tolerance_m, p + tolerance_m)
    ik.AddAngleBetweenVectorsConstraint(tip_frame, [0, 0, 1], world, [0, 0, -1], 0.0, max_tilt_rad)
    prog = ik.get_mutable_prog()
    prog.AddQuadraticErrorCost(1e-2 * np.eye(len(q_seed)), q_seed, ik.q())
    prog.SetInitialGuess(ik.q(), q_seed)
    result = Solve(prog)
    return result.GetSolution(ik.q()) if result.is_success() else None


def check_reach(
    plant, tip_frame, positions_W: np.ndarray, *, q_seed: np.ndarray = Q_SEED
) -> np.ndarray:
    """Solves IK along a path (K, 3), each from the last solution; returns (K, nq).

    Raises:
        OutOfReachError: naming the first point the arm cannot reach.
    """
    out, q = [], np.asarray(q_seed, dtype=float)
    for k, p in enumerate(np.asarray(positions_W)):
        sol = solve_tip_ik(plant, tip_frame, p, q)
        if sol is None:
            sol = solve_tip_ik(plant, tip_frame, p, np.asarray(q_seed, dtype=float))
        if sol is None:
            raise OutOfReachError(
                f"command point {k} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is outside the arm's reach "
                "with the tool pointing down"
            )
        out.append(sol)
        q = sol
    return np.array(out)
