"""Inverse kinematics: the arm's joint positions for tip positions, the reach check, and
where an arm's work piece goes by default (`find_work_piece`)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import Solve

from drake_systems.signals import Command, span

# arm6's drawing posture, the seed of its solves: elbow up, tool pointing down
Q_SEED = np.array([0.0, 0.67, 1.77, 0.0, 0.70, 0.0])
DOWN = np.array([0.0, 0.0, -1.0])


class OutOfReachError(ValueError):
    """A commanded tip position the arm cannot reach with the tool along the normal."""


def solve_tip_ik(
    plant,
    tip_frame,
    p_WTip: np.ndarray,
    q_seed: np.ndarray,
    *,
    axis_W: np.ndarray = DOWN,
    tolerance_m: float = 1e-5,
    max_tilt_rad: float = 1e-3,
) -> np.ndarray | None:
    """Joint positions placing the tip at p_WTip with the tool axis (the tip frame's z)
    along `axis_W` (pointing into the work piece), nearest `q_seed`; or None."""
    ik = InverseKinematics(plant, with_joint_limits=True)
    world = plant.world_frame()
    p = np.asarray(p_WTip, dtype=float)
    ik.AddPositionConstraint(tip_frame, [0, 0, 0], world, p - tolerance_m, p + tolerance_m)
    ik.AddAngleBetweenVectorsConstraint(
        tip_frame, [0, 0, 1], world, np.asarray(axis_W, dtype=float), 0.0, max_tilt_rad
    )
    prog = ik.get_mutable_prog()
    prog.AddQuadraticErrorCost(1e-2 * np.eye(len(q_seed)), q_seed, ik.q())
    prog.SetInitialGuess(ik.q(), q_seed)
    result = Solve(prog)
    return result.GetSolution(ik.q()) if result.is_success() else None


def check_reach(
    plant,
    tip_frame,
    positions_W: np.ndarray,
    *,
    q_seed: np.ndarray = Q_SEED,
    normals_W: np.ndarray | None = None,
) -> np.ndarray:
    """Solves IK along a path (K, 3), each from the last solution, the tool along minus
    the normals (K, 3) (None: pointing down); returns (K, nq).

    Raises:
        OutOfReachError: naming the first point the arm cannot reach.
    """
    positions_W = np.asarray(positions_W)
    normals = np.tile(-DOWN, (len(positions_W), 1)) if normals_W is None else normals_W
    out, q = [], np.asarray(q_seed, dtype=float)
    for k, (p, n) in enumerate(zip(positions_W, normals, strict=True)):
        sol = solve_tip_ik(plant, tip_frame, p, q, axis_W=-n)
        if sol is None:
            sol = solve_tip_ik(plant, tip_frame, p, np.asarray(q_seed, dtype=float), axis_W=-n)
        if sol is None:
            raise OutOfReachError(
                f"command point {k} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is outside the arm's "
                "reach with the tool along the surface normal"
            )
        out.append(sol)
        q = sol
    return np.array(out)


def dexterity(plant, context, tip_frame, length_m: float = 0.1) -> float:
    """The least singular value of the tip's Jacobian [w * length_m; v] at `context`:
    how far the posture is from losing a direction of motion [m/rad]."""
    J = plant.CalcJacobianSpatialVelocity(
        context,
        JacobianWrtVariable.kV,
        tip_frame,
        [0, 0, 0],
        plant.world_frame(),
        plant.world_frame(),
    )
    J[:3] *= length_m
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def arm_length(plant, tip_frame, joints, X_WB: RigidTransform) -> float:
    """The arm's length L [m]: the polyline from the base through its joints' origins to
    the tip, at the joints' zeros (the reach with every joint stretched out)."""
    context = plant.CreateDefaultContext()
    points = [X_WB.translation()]
    points += [j.frame_on_child().CalcPoseInWorld(context).translation() for j in joints]
    points.append(tip_frame.CalcPoseInWorld(context).translation())
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def find_work_piece(
    plant, tip_frame, X_WB: RigidTransform, length_m: float, *, corner_m: float = 0.04
) -> tuple[np.ndarray, np.ndarray]:
    """Where a horizontal work piece goes for an arm welded at X_WB, and the arm's
    posture over it: (centre in the world, q).

    The candidates lie in front of the base (along its x axis, made horizontal) at
    distances of 25-65 % of the arm's length L (`arm_length`) and
    heights from -40 % to +20 % of L about the base. Each is scored by the worst
    `dexterity` over its centre and four corners `corner_m` away, all reached with the
    tool pointing down; the best-scored one is kept. The joint limits count (IK keeps to
    them), so a centre near a limit scores low or not at all.

    Raises:
        OutOfReachError: no candidate was reachable.
    """
    context = plant.CreateDefaultContext()
    base, length = X_WB.translation(), length_m
    forward = X_WB.rotation().matrix()[:, 0].copy()
    forward[2] = 0.0
    forward = forward / np.linalg.norm(forward) if np.linalg.norm(forward) > 1e-6 else [1, 0, 0]
    forward = np.asarray(forward)
    side = np.cross([0.0, 0.0, 1.0], forward)
    seeds = posture_seeds(plant)
    best = (-1.0, None, None)
    for d in (0.25, 0.35, 0.45, 0.55, 0.65):
        for h in (-0.4, -0.25, -0.1, 0.05, 0.2):
            centre = base + d * length * forward + h * length * np.array([0.0, 0.0, 1.0])
            q = None
            for seed in [best[2]] * (best[2] is not None) + seeds:
                q = solve_tip_ik(plant, tip_frame, centre, seed)
                if q is not None:
                    break
            if q is None:
                continue
            score = np.inf
            for offset in (0 * side, corner_m * side, -corner_m * side):
                for along in (-corner_m, corner_m) if offset.any() else (0.0,):
                    p = centre + offset + along * forward
                    qc = solve_tip_ik(plant, tip_frame, p, q)
                    if qc is None:
                        score = -1.0
                        break
                    plant.SetPositions(context, qc)
                    score = min(score, dexterity(plant, context, tip_frame))
                if score < 0:
                    break
            if score > best[0]:
                best = (score, centre, q)
    if best[1] is None:
        raise OutOfReachError(
            "found no place in front of the arm that it reaches with the tool down"
        )
    return best[1], best[2]


def posture_seeds(plant) -> list[np.ndarray]:
    """IK seeds spread over the joint ranges: their middle, and a few fixed draws."""
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    rng = np.random.default_rng(0)
    return [(lo + hi) / 2, *(rng.uniform(lo, hi) for _ in range(8))]


def place_work_piece(
    plant,
    models,
    description,
    X_WB: RigidTransform,
    surface: str,
    *,
    given: np.ndarray | None,
    shipped: np.ndarray | None,
    lift_m: float,
):
    """The work piece `surface` placed for the arm: at `given` where given, else at
    `shipped` (arm6's own place) where there is one, else where `find_work_piece`
    chooses; checked to be reached at its centre, `lift_m` above it, with the tool along
    its normal. Returns (the placed surface, the arm's IK seed over it, how the centre
    was chosen: "given", "shipped" or "searched").

    Raises:
        SurfaceError: a surface that cannot be used.
        OutOfReachError: the centre is out of reach, or the search found no place.
    """
    from drake_systems.surfaces import make_surface

    q_seed = Q_SEED if description.is_shipped else None
    if given is not None:
        centre, placement = given, "given"
    elif shipped is not None:
        centre, placement = shipped, "shipped"
    else:
        joints = [plant.GetJointByName(j, models.arm) for j in description.joints]
        length = arm_length(plant, models.tip_frame, joints, X_WB)
        centre, q_seed = find_work_piece(plant, models.tip_frame, X_WB, length)
        placement = "searched"
    placed = make_surface(surface, centre)
    normal = placed.frames(np.zeros((1, 2)))[0, :, 2]
    for seed in [s for s in (q_seed, *posture_seeds(plant)) if s is not None]:
        q = solve_tip_ik(plant, models.tip_frame, centre + lift_m * normal, seed, axis_W=-normal)
        if q is not None:
            break
    else:
        raise OutOfReachError(
            f"the work piece's centre ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) m is "
            f"outside the reach of {description.name} with the tool along the surface normal"
        )
    # the seed kept: arm6's own (its runs start as they always have), else this posture
    return placed, (Q_SEED if description.is_shipped else q), placement


def start_posture(plant, tip_frame, q_seed, first_command) -> np.ndarray:
    """The joint positions with the tip at `first_command` (`signals.Command`), the tool
    along the surface normal there.

    Raises:
        OutOfReachError: the command is outside the arm's reach.
    """
    p_WTip = np.asarray(first_command)[span(Command, "x", "z")]
    normal = np.asarray(first_command)[span(Command, "nx", "nz")]
    q0 = solve_tip_ik(plant, tip_frame, p_WTip, q_seed, axis_W=-normal)
    if q0 is None:
        raise OutOfReachError(
            f"the first command point ({p_WTip[0]:.3f}, {p_WTip[1]:.3f}, {p_WTip[2]:.3f}) m is "
            "outside the arm's reach with the tool along the surface normal"
        )
    return q0
