"""The station diagram: stroke order -> touch -> controller -> arm on the plate, at 1 ms."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    DiscreteTimeDelay,
    Gain,
    RandomSource,
    Saturation,
)

from drake_systems.contact_force_reader import ContactForceReader
from drake_systems.force_logger import ForceLogger
from drake_systems.impedance_dob_controller import ImpedanceDobController, joint_damping
from drake_systems.reach import OutOfReachError, solve_tip_ik
from drake_systems.scenario import TABLE_II_INERTIA, ControllerGains, Faults, Scenario
from drake_systems.signals import Command, span
from drake_systems.station import (
    LIFT_M,
    MIN_CLEARANCE_M,
    PRESS_DEPTH_M,
    Cell,
    StationModels,
    add_station_models,
    make_cell,
    make_control_plant,
    text_half_extent_m,
)
from drake_systems.stroke_order_source import StrokeOrderSource
from drake_systems.touch_trajectory_source import TouchTrajectorySource
from drake_systems.wrist_force_sensor import WristForceSensor
from hcvae.generate import latents_for_seed, place_text, text_models, touch_model

_POSITION = span(Command, "x", "z")
_NORMAL = span(Command, "nx", "nz")


@dataclass(frozen=True)
class DiagramHandles:
    """The systems of a built station diagram."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    cell: Cell
    gains: ControllerGains  # the controller's, its nominal inertia resolved
    contact_solver: str  # the plant's, resolved (`resolved_solver`)
    models: StationModels
    stroke_order: StrokeOrderSource
    touch: TouchTrajectorySource
    sensor: WristForceSensor
    controller: ImpedanceDobController
    contact_reader: ContactForceReader
    logger: ForceLogger
    control_plant: MultibodyPlant  # the arm and tool alone, for kinematics
    control_models: StationModels
    meshcat_visualizer: MeshcatVisualizer | None = None

    def command_trajectory(self, root_context: Context):
        """The command trajectory that `root_context`'s stroke order and touch decode to."""
        return self.touch.trajectory(self.touch.GetMyContextFromRoot(root_context))

    def command_samples(self, root_context: Context):
        """The same trajectory as its knots (`CommandSamples`), what the controller reads."""
        return self.touch.samples(self.touch.GetMyContextFromRoot(root_context))

    def stroke_points(self, root_context: Context) -> np.ndarray:
        """The (M, 6) stroke points of `root_context` (VAE_point's output)."""
        return self.stroke_order.stroke_points(self.stroke_order.GetMyContextFromRoot(root_context))


def start_pose(handles: DiagramHandles, root_context: Context) -> np.ndarray:
    """The arm's joint positions with the tip at the first command of `root_context`,
    the tool along the surface normal there.

    Raises:
        OutOfReachError: the first command is outside the arm's reach.
    """
    first = handles.command_samples(root_context).at(0.0)
    return _start_pose(handles.control_plant, handles.control_models, handles.cell, first)


def _start_pose(control_plant, control_models, cell: Cell, first_command) -> np.ndarray:
    p_WTip, normal = first_command[_POSITION], first_command[_NORMAL]
    q0 = solve_tip_ik(control_plant, control_models.tip_frame, p_WTip, cell.q_seed, axis_W=-normal)
    if q0 is None:
        raise OutOfReachError(
            f"the first command point ({p_WTip[0]:.3f}, {p_WTip[1]:.3f}, {p_WTip[2]:.3f}) m is "
            f"outside the reach of {cell.arm.name} with the tool along the surface normal"
        )
    return q0


def cell_of(scenario: Scenario) -> Cell:
    """The arm, base pose and work piece of `scenario` (`station.make_cell`)."""
    return make_cell(
        scenario.arm,
        scenario.flange,
        tuple(scenario.base_pose),
        scenario.surface,
        None if scenario.work_piece is None else tuple(scenario.work_piece),
        scenario.resolved_tool,
    )


def resolved_gains(scenario: Scenario, cell: Cell, control_plant, q0) -> ControllerGains:
    """The scenario's effective gains with the DOB's nominal inertia resolved: as given;
    else Table II on the shipped arm6, and on any other arm the diagonal of its own
    joint-space mass matrix (the tool included) at the start pose q0."""
    gains = scenario.effective_gains()
    if gains.nominal_inertia is not None:
        return gains
    if cell.arm.is_shipped:
        return replace(gains, nominal_inertia=TABLE_II_INERTIA)
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q0)
    inertia = np.diag(control_plant.CalcMassMatrix(context))
    return replace(gains, nominal_inertia=tuple(float(v) for v in inertia))


def set_start_pose(handles: DiagramHandles, root_context: Context) -> np.ndarray:
    """Puts the arm of `root_context` at `start_pose` of that context (before the
    simulator's initialization, which starts the controller there); returns q0."""
    q0 = start_pose(handles, root_context)
    plant_context = handles.plant.GetMyMutableContextFromRoot(root_context)
    handles.plant.SetPositions(plant_context, handles.models.arm, q0)
    handles.plant.SetVelocities(plant_context, handles.models.arm, np.zeros(len(q0)))
    return q0


def add_sensor_faults(builder: DiagramBuilder, wrench_port, faults: Faults, dt: float):
    """The wrist sensor's signal as the controller receives it under `faults`: white
    noise on each force axis, a bias along the tool axis, a delay of whole time steps;
    Drake's RandomSource, Gain, ConstantVectorSource, Adder and DiscreteTimeDelay. Returns
    the output port to read (the sensor's own where there is no sensor fault)."""
    port = wrench_port
    terms = []
    if faults.sensor_noise_n > 0:
        noise = builder.AddNamedSystem(
            "sensor_noise",
            RandomSource(RandomDistribution.kGaussian, num_outputs=6, sampling_interval_sec=dt),
        )
        scale = builder.AddNamedSystem(
            "sensor_noise_rms", Gain(np.r_[np.zeros(3), np.full(3, faults.sensor_noise_n)])
        )
        builder.Connect(noise.get_output_port(0), scale.get_input_port())
        terms.append(scale.get_output_port())
    if faults.sensor_bias_n != 0:
        # the wrench is (torque, force) in the sensor frame, whose z is the tool axis
        bias = builder.AddNamedSystem(
            "sensor_bias", ConstantVectorSource(np.r_[np.zeros(5), faults.sensor_bias_n])
        )
        terms.append(bias.get_output_port())
    if terms:
        adder = builder.AddNamedSystem("sensor_faults", Adder(1 + len(terms), 6))
        for i, term in enumerate([port, *terms]):
            builder.Connect(term, adder.get_input_port(i))
        port = adder.get_output_port()
    steps = int(round(faults.sensor_delay_ms * 1e-3 / dt))
    if steps > 0:
        delay = builder.AddNamedSystem("sensor_delay", DiscreteTimeDelay(dt, steps, 6))
        builder.Connect(port, delay.get_input_port())
        port = delay.get_output_port()
    return port


def add_torque_limit(builder: DiagramBuilder, torque_port, faults: Faults):
    """The motors' torque under `faults`: a Saturation at the torque limit, which the
    controller does not know of (its DOB sees the torque it commanded)."""
    if not np.isfinite(faults.torque_limit_nm):
        return torque_port
    n = torque_port.size()
    limit = builder.AddNamedSystem(
        "torque_limit",
        Saturation(np.full(n, -faults.torque_limit_nm), np.full(n, faults.torque_limit_nm)),
    )
    builder.Connect(torque_port, limit.get_input_port())
    return limit.get_output_port()


def resolved_solver(scenario: Scenario, control_plant, q0) -> str:
    """The scenario's contact solver; "auto" takes TAMSI, unless a joint's damping d is
    too strong for its inertia for TAMSI's explicit damping at the time step (d dt >
    M_jj / 2: the xArm 6's wrist, 1 N m s on 1e-4 kg m^2, grows 10x a step), where it
    takes "lagged": Drake's SAP solver, which treats damping implicitly, with the same
    Hunt-Crossley dissipation as TAMSI ("sap" itself models dissipation otherwise and
    gave 4x the force error on the shipped letter, docs/DESIGN.md)."""
    if scenario.contact_solver != "auto":
        return scenario.contact_solver
    context = control_plant.CreateDefaultContext()
    control_plant.SetPositions(context, q0)
    inertia = np.diag(control_plant.CalcMassMatrix(context))
    damping = joint_damping(control_plant)
    return "lagged" if np.any(damping * scenario.time_step_s > inertia / 2) else "tamsi"


def text_placements(scenario: Scenario, letters: dict | None = None) -> list:
    """Where each character of `scenario`'s text goes on the plate
    (`hcvae.generate.place_text` in `text_half_extent_m`); `letters` maps each character
    to its model (None: loaded).

    Raises:
        UnknownModelError: a character has no model. TextError: the text is empty or
            does not fit at the size asked for.
    """
    letters = text_models(scenario.characters, scenario.model_dir) if letters is None else letters
    size = None if scenario.size_mm is None else scenario.size_mm * 1e-3
    half = text_half_extent_m(scenario.surface)
    return place_text(scenario.characters, letters, size_m=size, half_extent_m=half)


def make_stroke_order_source(scenario: Scenario) -> StrokeOrderSource:
    """The stroke-order level for `scenario`: one letter at its model's size, or a text
    laid out on the plate (`hcvae.text.layout`), each character with its own latent.

    Raises:
        UnknownModelError: a character has no model (the message lists the glyphs).
        TextError: the text is empty or does not fit the plate at the size asked for.
    """
    letters = text_models(scenario.characters, scenario.model_dir)
    if not scenario.is_text:
        (model,) = letters.values()
        z_point = latents_for_seed(scenario.seed, letter=model).z_point
        return StrokeOrderSource(model=model, z_point=z_point)
    placements = text_placements(scenario, letters)
    z_points = [
        latents_for_seed(scenario.seed, letter=letters[p.char], index=p.index).z_point
        for p in placements
    ]
    return StrokeOrderSource(
        models=[letters[p.char] for p in placements], placements=placements, z_points=z_points
    )


def build_diagram(
    scenario: Scenario, *, meshcat: Meshcat | None = None
) -> tuple[Diagram, DiagramHandles]:
    """Builds the station for `scenario`; returns (diagram, DiagramHandles).

    The default context starts the arm at `start_pose` of the default latents; a context
    that carries other latents is put at its own with `set_start_pose`.

    Raises:
        UnknownModelError: the letter or touch has no model.
        OutOfReachError: the first command is outside the arm's reach.
    """
    tool = scenario.resolved_tool
    touch = touch_model(scenario.touch, scenario.model_dir, scenario.touch_method)
    cell = cell_of(scenario)
    builder = DiagramBuilder()
    # the hierarchy: VAE_point decoder(s) -> CVAE_traj decoder
    stroke_order = builder.AddNamedSystem("stroke_order", make_stroke_order_source(scenario))
    touch_source = builder.AddNamedSystem(
        "touch",
        TouchTrajectorySource(
            touch=touch,
            num_strokes=stroke_order.num_strokes,
            lines_per_stroke=stroke_order.lines_per_stroke,
            glyph_of_stroke=stroke_order.glyph_of_stroke,
            surface=cell.surface,
            contact_z_offset_m=scenario.height_offset_mm * 1e-3 - PRESS_DEPTH_M[tool],
            lift_m=LIFT_M,
            min_clearance_m=MIN_CLEARANCE_M,
            seed=scenario.seed,
            dt=scenario.time_step_s,
            approach_s=scenario.approach_s,
        ),
    )
    builder.Connect(stroke_order.stroke_points_output, touch_source.stroke_points_input)
    # the start pose of the default latents; there the DOB's nominal inertia and the
    # contact solver are resolved
    control_plant, control_models = make_control_plant(tool, cell)
    first_command = touch_source.make_samples(
        stroke_order.stroke_points(stroke_order.CreateDefaultContext()), scenario.seed
    ).at(0.0)
    q_start = _start_pose(control_plant, control_models, cell, first_command)
    gains = resolved_gains(scenario, cell, control_plant, q_start)
    solver = resolved_solver(scenario, control_plant, q_start)
    # the plant: discrete at Ts, hydroelastic contact only
    config = MultibodyPlantConfig(
        time_step=scenario.time_step_s,
        contact_model="hydroelastic",
        discrete_contact_approximation=solver,
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    # the models: arm, wrist sensor weld, tool, work piece
    models = add_station_models(plant, tool, scenario.faults, cell)
    plant.Finalize()
    # the wrist force sensor and the controller
    sensor = builder.AddNamedSystem(
        "wrist_force_sensor", WristForceSensor(sensor_joint_index=models.sensor_joint.index())
    )
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.reaction_forces_input)
    wrench = add_sensor_faults(builder, sensor.wrench_output, scenario.faults, scenario.time_step_s)
    controller = builder.AddNamedSystem(
        "impedance_dob_controller",
        ImpedanceDobController(
            control_plant=control_plant,
            tip_frame=control_models.tip_frame,
            sensor_frame=control_models.sensor_frame,
            tool_mass_kg=control_models.tool_mass_kg,  # the model's, whatever the real tool's
            gains=gains,
            period=scenario.time_step_s,
        ),
    )
    builder.Connect(plant.get_state_output_port(models.arm), controller.state_input)
    builder.Connect(wrench, controller.wrench_input)
    builder.Connect(touch_source.command_samples_output, controller.command_input)
    torque = add_torque_limit(builder, controller.torque_output, scenario.faults)
    builder.Connect(torque, plant.get_actuation_input_port(models.arm))
    # the ground-truth contact, the mark on the plate and the log
    tool_ids = scene_graph.model_inspector().GetGeometries(
        plant.GetBodyFrameIdOrThrow(models.tool_body.index()), Role.kProximity
    )
    reader = builder.AddNamedSystem(
        "contact_force_reader", ContactForceReader(tool_geometry_ids=tool_ids)
    )
    builder.Connect(plant.get_contact_results_output_port(), reader.contact_results_input)
    # the mark on the plate is computed after the run from the logged contact
    # (hcvae_app.marks.MarkModel)
    logger = ForceLogger.AddToBuilder(
        builder=builder,
        state_port=plant.get_state_output_port(models.arm),
        wrench_port=wrench,
        contact_forces_port=plant.get_generalized_contact_forces_output_port(models.arm),
        contact_port=reader.contact_output,
        command_samples_port=touch_source.command_samples_output,
        torque_port=torque,
        control_plant=control_plant,
        tip_frame=control_models.tip_frame,
        sensor_frame=control_models.sensor_frame,
        tool_mass_kg=control_models.tool_mass_kg,
        surface=cell.surface,
        publish_period=scenario.time_step_s,
    )
    # visualization
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(publish_period=1 / 30, role=Role.kIllustration),
        )
    diagram = builder.Build()
    diagram.set_name(f"hcvae_station_{scenario.label}_{touch.name}_{tool}")
    handles = DiagramHandles(
        plant=plant,
        scene_graph=scene_graph,
        cell=cell,
        gains=gains,
        contact_solver=solver,
        models=models,
        stroke_order=stroke_order,
        touch=touch_source,
        sensor=sensor,
        controller=controller,
        contact_reader=reader,
        logger=logger,
        control_plant=control_plant,
        control_models=control_models,
        meshcat_visualizer=visualizer,
    )
    # the start pose of the default context, the one a new context starts from
    plant.SetDefaultPositions(models.arm, q_start)
    return diagram, handles
