"""The plan of one run: everything a `Scenario` names, resolved once (`make_plan`).

A scenario is what a user writes; a plan is what it means here: the models found, the
tool, the cell placed, the text laid out, the latents drawn, the command decoded, the
start posture solved, the gains and the contact solver chosen. `build_diagram(plan)`
then only connects systems, and the run's checks, its summary and its pictures read
the plan instead of going back to the scenario (the `hardware_sim` pattern: resolve
once, then assemble).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_systems.command_samples import CommandSamples
from drake_systems.impedance_dob_controller import joint_damping
from drake_systems.reach import OutOfReachError, solve_tip_ik
from drake_systems.scenario import TABLE_II_INERTIA, ControllerGains, Scenario
from drake_systems.signals import Command, span
from drake_systems.station import (
    LIFT_M,
    MIN_CLEARANCE_M,
    Cell,
    StationModels,
    make_cell,
    make_control_plant,
    text_half_extent_m,
)
from drake_systems.stroke_order_source import decode_points
from drake_systems.touch_trajectory_source import command_samples
from hcvae.generate import (
    StrokeOrderModel,
    TouchGenerator,
    latents_for_seed,
    place_text,
    text_models,
    touch_model,
)
from hcvae.text import Placement
from hcvae.tool import ToolSpec, tool_spec

_POSITION = span(Command, "x", "z")
_NORMAL = span(Command, "nx", "nz")


@dataclass(frozen=True, eq=False)
class Plan:
    """One run, resolved.

    Args:
        scenario: what was asked for.
        tool: the tool drawn with: the scenario's, or the one the touch was learned with.
        touch: the touch model (CVAE_traj or a baseline).
        letters: the stroke-order model of each character written, in writing order.
        placements: each character's place on the work piece; None for a single letter
            at its model's own size.
        z_points: each character's latent z_point (None: z = 0).
        cell: the arm, its base pose and the work piece placed.
        control_plant: the nominal arm and tool alone, finalized: the controller's and
            the logger's kinematics, and the start posture's IK.
        control_models: the handles into `control_plant`.
        stroke_points: (M, 6) the line points the letters decode to at `z_points`.
        command: the command trajectory those points and the seed decode to.
        q_start: the arm's start posture: the tip at the first command, the tool along
            the surface normal there.
        gains: the controller's gains, effective (`Scenario.effective_gains`) and with
            the DOB's nominal inertia resolved.
        nominal_inertia_from: where that inertia came from.
        contact_solver: the plant's discrete contact approximation, resolved.
    """

    scenario: Scenario
    tool: ToolSpec
    touch: TouchGenerator
    letters: tuple[StrokeOrderModel, ...]
    placements: tuple[Placement, ...] | None
    z_points: tuple[np.ndarray | None, ...]
    cell: Cell
    control_plant: MultibodyPlant
    control_models: StationModels
    stroke_points: np.ndarray
    command: CommandSamples
    q_start: np.ndarray
    gains: ControllerGains
    nominal_inertia_from: str
    contact_solver: str

    @property
    def name(self) -> str:
        """The diagram's name."""
        return f"hcvae_station_{self.scenario.label}_{self.touch.name}_{self.tool.name}"

    def command_args(self) -> dict:
        """The keyword arguments of the touch level (`TouchTrajectorySource`,
        `command_samples`) but the stroke points and the seed."""
        return _command_args(
            self.scenario, self.tool, self.touch, self.cell, self.letters, self.placements
        )

    def summary(self) -> dict:
        """What a run's summary.json records of the plan."""
        g = self.gains
        seven = self.cell.arm.num_joints == 7
        return {
            "scenario": {**self.scenario.to_dict(), "tool": self.tool.name},
            "q0": self.q_start.tolist(),
            "stroke_points": self.stroke_points.tolist(),
            "plate_half_extent_m": np.asarray(self.cell.surface.half_extent_uv).tolist(),
            "cell": self.cell.summary(),
            "contact_solver": self.contact_solver,
            "controller": {
                "nominal_inertia": list(g.nominal_inertia),
                "nominal_inertia_from": self.nominal_inertia_from,
                "kp": list(g.kp),
                "kd": list(g.kd),
                "kf": list(g.kf),
                "posture_kp": g.posture_kp if seven else None,
                "posture_kd": g.posture_kd if seven else None,
            },
            "touch_model": self.touch.name,
            "checkpoints": {
                "stroke_order": self.letters[0].checkpoint.path,
                "stroke_orders": sorted({m.checkpoint.path for m in self.letters}),
                "touch": self.touch.path,
            },
        }


def _command_args(s: Scenario, tool: ToolSpec, touch, cell: Cell, letters, placements) -> dict:
    # the commanded height in contact, along the normal: the offset less the press depth
    contact = s.height_offset_mm * 1e-3 - tool.press_depth_m
    # for each pen-down stroke, the index of the character it belongs to
    indices = [p.index for p in placements] if placements else [0]
    return dict(
        touch=touch,
        surface=cell.surface,
        lines_per_stroke=tuple(k for m in letters for k in m.lines_per_stroke),
        glyph_of_stroke=tuple(
            i for m, i in zip(letters, indices, strict=True) for _ in m.lines_per_stroke
        ),
        contact_z_offset_m=contact,
        lift_m=LIFT_M,
        min_clearance_m=MIN_CLEARANCE_M,
        dt=s.time_step_s,
        approach_s=s.approach_s,
    )


def tool_of_touch(touch: TouchGenerator) -> str:
    """The tool a touch model was learned with, as its checkpoint records it (older
    checkpoints: as its name implies, "pen-short" -> "pen").

    Raises:
        ValueError: the checkpoint records no tool and its name implies none.
    """
    if touch.tool is None:
        raise ValueError(
            f"touch {touch.name!r} ({touch.path}) records no tool; give tool: pen or grinder "
            "(--tool), or retrain it with --tool"
        )
    return touch.tool


def make_plan(scenario: Scenario) -> Plan:
    """Resolves `scenario` once: models, tool, cell, text, latents, command, start
    posture, gains and solver.

    Raises:
        UnknownModelError: a letter or the touch has no model.
        ValueError: the touch records no tool.
        TextError: the text is empty or does not fit the work piece at the size asked for.
        ArmError, SurfaceError: an arm or work piece that cannot be used.
        OutOfReachError: the work piece or the first command is out of the arm's reach.
    """
    s = scenario
    # the models: the letters (or the text's characters) and the touch
    models = text_models(s.characters, s.model_dir)
    touch = touch_model(s.touch, s.model_dir, s.touch_method)
    tool = tool_spec(s.tool if s.tool is not None else tool_of_touch(touch))
    # the cell: the arm, its base and the work piece placed in its reach
    cell = make_cell(
        s.arm,
        s.flange,
        tuple(s.base_pose),
        s.surface,
        None if s.work_piece is None else tuple(s.work_piece),
        tool.name,
    )
    # the text laid out, and each character's latent
    if s.is_text:
        size = None if s.size_mm is None else s.size_mm * 1e-3
        half = text_half_extent_m(s.surface)
        placements = tuple(place_text(s.characters, models, size_m=size, half_extent_m=half))
        letters = tuple(models[p.char] for p in placements)
        indices = [p.index for p in placements]
    else:
        placements, letters, indices = None, tuple(models.values()), [0]
    z_points = tuple(
        latents_for_seed(s.seed, letter=m, index=i).z_point
        for m, i in zip(letters, indices, strict=True)
    )
    stroke_points = decode_points(letters, z_points, placements)
    # the command, and the start posture at its first point
    args = _command_args(s, tool, touch, cell, letters, placements)
    command = command_samples(stroke_points, s.seed, **args)
    control_plant, control_models = make_control_plant(tool.name, cell)
    q_start = start_posture(control_plant, control_models, cell, command.at(0.0))
    # the controller's gains and the plant's contact solver, at the start posture
    gains, inertia_from = resolved_gains(s, cell, control_plant, q_start)
    return Plan(
        scenario=s,
        tool=tool,
        touch=touch,
        letters=letters,
        placements=placements,
        z_points=z_points,
        cell=cell,
        control_plant=control_plant,
        control_models=control_models,
        stroke_points=stroke_points,
        command=command,
        q_start=q_start,
        gains=gains,
        nominal_inertia_from=inertia_from,
        contact_solver=resolved_solver(s, control_plant, q_start),
    )


def start_posture(control_plant, control_models, cell: Cell, first_command) -> np.ndarray:
    """The joint positions with the tip at `first_command`, the tool along the surface
    normal there.

    Raises:
        OutOfReachError: the command is outside the arm's reach.
    """
    p_WTip, normal = first_command[_POSITION], first_command[_NORMAL]
    q0 = solve_tip_ik(control_plant, control_models.tip_frame, p_WTip, cell.q_seed, axis_W=-normal)
    if q0 is None:
        raise OutOfReachError(
            f"the first command point ({p_WTip[0]:.3f}, {p_WTip[1]:.3f}, {p_WTip[2]:.3f}) m is "
            f"outside the reach of {cell.arm.name} with the tool along the surface normal"
        )
    return q0


def _mass_matrix_diagonal(control_plant, q) -> np.ndarray:
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q)
    return np.diag(control_plant.CalcMassMatrix(context))


def resolved_gains(
    scenario: Scenario, cell: Cell, control_plant, q0
) -> tuple[ControllerGains, str]:
    """The scenario's effective gains with the DOB's nominal inertia resolved, and where
    it came from: as given; else Table II on the shipped arm6, and on any other arm the
    diagonal of its own joint-space mass matrix (the tool included) at the start pose."""
    gains = scenario.effective_gains()
    if gains.nominal_inertia is not None:
        return gains, "given"
    if cell.arm.is_shipped:
        return replace(gains, nominal_inertia=TABLE_II_INERTIA), "Table II"
    inertia = _mass_matrix_diagonal(control_plant, q0)
    return (
        replace(gains, nominal_inertia=tuple(float(v) for v in inertia)),
        "the arm's mass matrix diagonal at the start pose",
    )


def resolved_solver(scenario: Scenario, control_plant, q0) -> str:
    """The scenario's contact solver; "auto" takes TAMSI, unless a joint's damping d is
    too strong for its inertia for TAMSI's explicit damping at the time step (d dt >
    M_jj / 2: the xArm 6's wrist, 1 N m s on 1e-4 kg m^2, grows 10x a step), where it
    takes "lagged": Drake's SAP solver, which treats damping implicitly, with the same
    Hunt-Crossley dissipation as TAMSI ("sap" itself models dissipation otherwise and
    gave 4x the force error on the shipped letter, docs/DESIGN.md)."""
    if scenario.contact_solver != "auto":
        return scenario.contact_solver
    inertia = _mass_matrix_diagonal(control_plant, q0)
    damping = joint_damping(control_plant)
    return "lagged" if np.any(damping * scenario.time_step_s > inertia / 2) else "tamsi"
