"""The plan of one run: everything a `Scenario` names, resolved once (`make_plan`).

A scenario is what a user writes; a plan is what it means here: the models found, the
tool, the cell placed, the text laid out, the latents drawn, the command decoded, the
start posture solved, the gains and the contact solver chosen. `build_diagram(plan)`
then only connects systems, and the run's checks, its summary and its pictures read
the plan instead of going back to the scenario (the `hardware_sim` pattern: resolve
once, then assemble).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_systems.command_samples import CommandSamples
from drake_systems.contact_stiffness import scenario_force_gain
from drake_systems.dynamics import resolved_gains, resolved_solver
from drake_systems.reach import start_posture
from drake_systems.scenario import ControllerGains, Scenario
from drake_systems.signals import Command, index
from drake_systems.station import (
    LIFT_M,
    MIN_CLEARANCE_M,
    TEXT_MARGIN_M,
    Cell,
    StationModels,
    make_cell,
)
from drake_systems.stroke_order_source import decode_points
from drake_systems.touch_trajectory_source import command_samples
from hcvae.adapters import StrokeOrderModel, TouchGenerator
from hcvae.decode import latents_for_seed, line_end_force
from hcvae.drawing import Drawing, DrawingError
from hcvae.registry import text_models, touch_model
from hcvae.text import Placement, place_text
from hcvae.tool import ToolSpec, tool_spec

_FZ = index(Command, "fz")


@dataclass(frozen=True, eq=False)
class Plan:
    """One run, resolved.

    Args:
        scenario: what was asked for.
        tool: the tool drawn with: the scenario's, or the one the touch was learned with.
        touch: the touch model (CVAE_traj or a baseline).
        letters: the stroke-order model of each character written, in writing order
            (none for a drawing).
        placements: each character's place on the work piece; None for a single letter
            at its model's own size.
        z_points: each character's latent z_point (None: z = 0).
        drawing: the drawing written in place of characters (an SVG or a path file,
            fitted on the work piece), or None.
        cell: the arm, its base pose and the work piece placed, and the nominal arm and
            tool alone (`Cell.control_plant`) for the controller's kinematics.
        touch_args: the touch level's keyword arguments (`TouchTrajectorySource`,
            `command_samples`) but the stroke points and the seed.
        stroke_points: (M, 6) the line points the letters decode to at `z_points`, or
            the drawing's lines.
        command: the command trajectory those points and the seed decode to.
        q_start: the arm's start posture: the tip at the first command, the tool along
            the surface normal there.
        gains: the controller's gains, effective (`Scenario.effective_gains`) and with
            the DOB's nominal inertia resolved.
        nominal_inertia_from: where that inertia came from.
        force_gain: where the normal force gain came from (`Scenario.force_gain`): the
            rule, Kf_z, and for "contact" the probed contact stiffness.
        contact_solver: the plant's discrete contact approximation, resolved.
    """

    scenario: Scenario
    tool: ToolSpec
    touch: TouchGenerator
    letters: tuple[StrokeOrderModel, ...]
    placements: tuple[Placement, ...] | None
    z_points: tuple[np.ndarray | None, ...]
    drawing: Drawing | None
    cell: Cell
    touch_args: dict
    stroke_points: np.ndarray
    command: CommandSamples
    q_start: np.ndarray
    gains: ControllerGains
    nominal_inertia_from: str
    force_gain: dict
    contact_solver: str

    @property
    def name(self) -> str:
        """The diagram's name."""
        return f"hcvae_station_{self.scenario.label}_{self.touch.name}_{self.tool.name}"

    @property
    def glyph_of_line(self) -> np.ndarray:
        """(M,) for each line, the index of its character in the text (a drawing's: of
        its path in `Drawing.names`): the log's ``glyph`` column."""
        args = self.touch_args
        return np.repeat(args["glyph_of_stroke"], args["lines_per_stroke"]).astype(int)

    @property
    def control_plant(self) -> MultibodyPlant:
        """The nominal arm and tool alone (`Cell.control_plant`)."""
        return self.cell.control_plant

    @property
    def control_models(self) -> StationModels:
        return self.cell.control_models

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
                "nominal_inertia_coupled": g.nominal_mass_matrix is not None,
                "kp": list(g.kp),
                "kd": list(g.kd),
                "kf": list(g.kf),
                "force_gain": dict(self.force_gain),
                "posture_kp": g.posture_kp if seven else None,
                "posture_kd": g.posture_kd if seven else None,
            },
            "touch_model": self.touch.name,
            "checkpoints": {
                "stroke_order": self.letters[0].checkpoint.path if self.letters else None,
                "stroke_orders": sorted({m.checkpoint.path for m in self.letters}),
                "touch": self.touch.path,
            },
            "drawing": None if self.drawing is None else self.drawing.summary(),
        }


def make_plan(scenario: Scenario) -> Plan:
    """Resolves `scenario` once: models, tool, cell, text, latents, command, start
    posture, gains and solver.

    Raises:
        UnknownModelError: a letter or the touch has no model.
        ValueError: the touch records no tool.
        TextError: the text is empty or does not fit the work piece at the size asked for.
        DrawingError: the drawing's file cannot be read, has nothing to draw, or does
            not fit the work piece.
        ArmError, SurfaceError: an arm or work piece that cannot be used.
        OutOfReachError: the work piece or the first command is out of the arm's reach.
    """
    s = scenario
    # the models: the letters (or the text's characters; none for a drawing) and the
    # touch; the tool, the scenario's or the one the touch was learned with
    models = text_models(s.characters, s.model_dir) if s.drawing is None else {}
    touch = touch_model(s.touch, s.model_dir, s.touch_method)
    if s.tool is None and touch.tool is None:
        raise ValueError(
            f"touch {touch.name!r} ({touch.path}) records no tool; give tool: pen or grinder "
            "(--tool), or retrain it with --tool"
        )
    tool = tool_spec(s.tool if s.tool is not None else touch.tool)
    # the cell: the arm, its base and the work piece placed in its reach
    work_piece = None if s.work_piece is None else tuple(s.work_piece)
    cell = make_cell(s.arm, s.flange, tuple(s.base_pose), s.surface, work_piece, tool.name)
    # the text laid out on the work piece, and each character's latent; or the drawing
    # fitted on it
    (placements, letters, z_points, drawing, stroke_points, lines_per_stroke, glyph_of_stroke) = (
        _stroke_order(s, cell, models, touch, tool)
    )
    # the touch level's arguments: the commanded height in contact is the offset less the
    # tool's press depth; each pen-down stroke belongs to its character
    contact = s.height_offset_mm * 1e-3 - tool.press_depth_m
    touch_args = dict(
        touch=touch,
        surface=cell.surface,
        lines_per_stroke=lines_per_stroke,
        glyph_of_stroke=glyph_of_stroke,
        contact_z_offset_m=contact,
        lift_m=LIFT_M,
        min_clearance_m=MIN_CLEARANCE_M,
        dt=s.time_step_s,
        approach_s=s.approach_s,
    )
    # the command, and the start posture at its first point
    command = command_samples(stroke_points, s.seed, **touch_args)
    tip = cell.control_models.tip_frame
    q_start = start_posture(cell.control_plant, tip, cell.q_seed, command.at(0.0))
    # the controller's gains and the plant's contact solver, at the start posture
    gains, force_gain = scenario_force_gain(
        s.effective_gains(),
        rule=s.force_gain,
        force_control=s.force_control,
        tool=tool.name,
        surface=s.surface,
        fz_command=command.values[:, _FZ],
    )
    gains, inertia_from = resolved_gains(
        gains,
        shipped_arm=cell.arm.is_shipped,
        control_plant=cell.control_plant,
        q0=q_start,
    )
    solver = resolved_solver(
        s.contact_solver,
        control_plant=cell.control_plant,
        q0=q_start,
        time_step_s=s.time_step_s,
    )
    return Plan(
        scenario=s,
        tool=tool,
        touch=touch,
        letters=letters,
        placements=placements,
        z_points=z_points,
        drawing=drawing,
        cell=cell,
        touch_args=touch_args,
        stroke_points=stroke_points,
        command=command,
        q_start=q_start,
        gains=gains,
        nominal_inertia_from=inertia_from,
        force_gain=force_gain,
        contact_solver=solver,
    )


def _stroke_order(s: Scenario, cell, models: dict, touch, tool):
    """The upper level of the plan: the characters placed and their latents, or the
    drawing fitted; returns (placements, letters, z_points, drawing, stroke_points,
    lines_per_stroke, glyph_of_stroke)."""
    size = None if s.size_mm is None else s.size_mm * 1e-3
    half = np.asarray(cell.surface.half_extent_uv) - TEXT_MARGIN_M
    drawing = None
    if s.drawing is not None:
        drawing = load_drawing(s, cell.surface, half)
        placements, letters, indices = None, (), []
    elif s.is_text:
        placements = tuple(place_text(s.characters, models, size_m=size, half_extent_m=half))
        letters, indices = tuple(models[p.char] for p in placements), [p.index for p in placements]
    else:
        placements, letters, indices = None, tuple(models.values()), [0]
    z_points = tuple(
        latents_for_seed(s.seed, letter=m, index=i).z_point
        for m, i in zip(letters, indices, strict=True)
    )
    if drawing is not None:
        force = s.force_n if s.force_n is not None else tool.drawing_force_n
        stroke_points = drawing.stroke_points(line_end_force(touch, force))
        lines_per_stroke, glyph_of_stroke = drawing.lines_per_stroke, drawing.path_of_stroke
    else:
        stroke_points = decode_points(letters, z_points, placements)
        lines_per_stroke = tuple(k for m in letters for k in m.lines_per_stroke)
        glyph_of_stroke = tuple(
            i for m, i in zip(letters, indices, strict=True) for _ in m.lines_per_stroke
        )
    return (
        placements,
        letters,
        z_points,
        drawing,
        stroke_points,
        lines_per_stroke,
        glyph_of_stroke,
    )


# 3D points of a path file are projected onto the work piece from at most this far [m]
PROJECT_MAX_M = 0.005


def load_drawing(s: Scenario, surface, half_extent_m: np.ndarray) -> Drawing:
    """The drawing of scenario `s` (its SVG or path file) fitted on `surface` within
    `half_extent_m`.

    Raises:
        DrawingError: see `make_plan`.
    """
    from hcvae.drawing import fit_drawing, polylines_as_paths, read_path_file, svg_drawing

    hatch = None if s.hatch_mm is None else s.hatch_mm * 1e-3
    if s.svg is not None:
        size = None if s.size_mm is None else s.size_mm * 1e-3
        return svg_drawing(s.svg, half_extent_m=half_extent_m, size_m=size, hatch_m=hatch)
    polylines, notes = [], []
    for k, rows in enumerate(read_path_file(s.path_on_surface), start=1):
        if rows.shape[1] == 3:  # 3D points: onto the surface along its normal
            uvh = surface.project(rows)
            far = np.abs(uvh[:, 2])
            if far.max() > PROJECT_MAX_M:
                i = int(np.argmax(far))
                raise DrawingError(
                    f"{s.path_on_surface}: polyline {k}'s point {i + 1} is "
                    f"{far[i] * 1e3:.1f} mm from the work piece's surface; 3D points are "
                    f"projected onto it from within {PROJECT_MAX_M * 1e3:g} mm (in its own frame)"
                )
            notes.append(
                f"polyline {k}: {len(rows)} 3D points projected onto the surface from up to "
                f"{far.max() * 1e3:.2f} mm"
            )
            rows = uvh[:, :2]
        polylines.append(rows)
    return fit_drawing(
        polylines_as_paths(polylines),
        source=s.path_on_surface,
        half_extent_m=half_extent_m,
        units_m=1.0,
        hatch_m=hatch,
        notes=tuple(notes),
    )
