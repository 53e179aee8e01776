"""What the arm's model decides for a run: the DOB's nominal inertia and the contact
solver (`drake_systems.plan.make_plan` resolves both at the start posture)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from drake_systems.impedance_dob_controller import joint_damping
from drake_systems.scenario import TABLE_II_INERTIA, ControllerGains


def _mass_matrix(control_plant, q) -> np.ndarray:
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q)
    M = control_plant.CalcMassMatrix(context)
    return 0.5 * (M + M.T)


def resolved_gains(
    gains: ControllerGains, *, shipped_arm: bool, control_plant, q0
) -> tuple[ControllerGains, str]:
    """`gains` with the DOB's nominal inertia resolved, and where it came from: as given;
    else Table II on the shipped arm6; on any other arm its own joint-space mass matrix
    (the tool included) at the start pose q0: its diagonal on a 6-DOF arm, the whole
    matrix on a 7-DOF arm.

    A 7-DOF arm's self-motion moves little mass (on the iiwa's and the Panda's start
    postures, joints 1 and 3 turning against each other about nearly parallel axes): with
    the diagonal alone the DOB's inner-loop gain I_n M^-1 exceeds 5 in that direction
    (under 2 on arm6), and one control period of actuation delay makes it oscillate. The
    whole matrix makes that gain 1 at q0. On the xArm 6 the whole matrix made the tip's
    path worse (its joints travel far from q0), so a 6-DOF arm keeps the diagonal."""
    if gains.nominal_inertia is not None:
        return gains, "given"
    if shipped_arm:
        return replace(gains, nominal_inertia=TABLE_II_INERTIA), "Table II"
    M = _mass_matrix(control_plant, q0)
    diagonal = tuple(float(v) for v in np.diag(M))
    if len(diagonal) != 7:
        return (
            replace(gains, nominal_inertia=diagonal),
            "the arm's mass matrix diagonal at the start pose",
        )
    return (
        replace(
            gains,
            nominal_inertia=diagonal,
            nominal_mass_matrix=tuple(float(v) for v in M.ravel()),
        ),
        "the arm's mass matrix at the start pose (7 DOF: coupled)",
    )


def resolved_solver(solver: str, *, control_plant, q0, time_step_s: float) -> str:
    """The contact solver `solver`; "auto" takes TAMSI, unless a joint's damping d is
    too strong for its inertia for TAMSI's explicit damping at the time step (d dt >
    M_jj / 2: the xArm 6's wrist, 1 N m s on 1e-4 kg m^2, grows 10x a step), where it
    takes "lagged": Drake's SAP solver, which treats damping implicitly, with the same
    Hunt-Crossley dissipation as TAMSI ("sap" itself models dissipation otherwise and
    gave 4x the force error on the shipped letter, docs/DESIGN.md)."""
    if solver != "auto":
        return solver
    inertia = np.diag(_mass_matrix(control_plant, q0))
    damping = joint_damping(control_plant)
    return "lagged" if np.any(damping * time_step_s > inertia / 2) else "tamsi"
