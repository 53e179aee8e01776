"""The station diagram: stroke order -> touch -> controller -> arm on the plate, at 1 ms."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from drake_systems.contact_force_reader import ContactForceReader
from drake_systems.drawing_source import DrawingSource
from drake_systems.faults import add_faults
from drake_systems.force_logger import ForceLogger
from drake_systems.impedance_dob_controller import ImpedanceDobController
from drake_systems.plan import Plan
from drake_systems.reach import start_posture
from drake_systems.station import StationModels, add_station_models
from drake_systems.stroke_order_source import StrokeOrderSource
from drake_systems.touch_trajectory_source import TouchTrajectorySource
from drake_systems.wrist_force_sensor import WristForceSensor


@dataclass(frozen=True)
class DiagramHandles:
    """The systems of a built station diagram, and the plan it was built from."""

    plan: Plan
    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: StationModels
    stroke_order: StrokeOrderSource | DrawingSource
    touch: TouchTrajectorySource
    sensor: WristForceSensor
    controller: ImpedanceDobController
    contact_reader: ContactForceReader
    logger: ForceLogger
    meshcat_visualizer: MeshcatVisualizer | None = None

    def command_trajectory(self, root_context: Context):
        """The command trajectory that `root_context`'s stroke order and touch decode to."""
        return self.touch.trajectory(self.touch.GetMyContextFromRoot(root_context))

    def command_samples(self, root_context: Context):
        """The same trajectory as its knots (`CommandSamples`), what the controller reads."""
        return self.touch.samples(self.touch.GetMyContextFromRoot(root_context))

    def stroke_points(self, root_context: Context) -> np.ndarray:
        """The (M, 6) stroke points of `root_context` (VAE_point's output, or the
        drawing's lines)."""
        return self.stroke_order.stroke_points(self.stroke_order.GetMyContextFromRoot(root_context))


def start_pose(handles: DiagramHandles, root_context: Context) -> np.ndarray:
    """The arm's joint positions with the tip at the first command of `root_context`,
    the tool along the surface normal there.

    Raises:
        OutOfReachError: the first command is outside the arm's reach.
    """
    first = handles.command_samples(root_context).at(0.0)
    p = handles.plan
    return start_posture(p.control_plant, p.control_models.tip_frame, p.cell.q_seed, first)


def set_start_pose(handles: DiagramHandles, root_context: Context) -> np.ndarray:
    """Puts the arm of `root_context` at `start_pose` of that context (before the
    simulator's initialization, which starts the controller there); returns q0."""
    q0 = start_pose(handles, root_context)
    plant_context = handles.plant.GetMyMutableContextFromRoot(root_context)
    handles.plant.SetPositions(plant_context, handles.models.arm, q0)
    handles.plant.SetVelocities(plant_context, handles.models.arm, np.zeros(len(q0)))
    return q0


def build_diagram(
    plan: Plan, *, meshcat: Meshcat | None = None, fixed_command: bool = False
) -> tuple[Diagram, DiagramHandles]:
    """Builds the station of `plan`; returns (diagram, DiagramHandles). It only connects
    systems: everything they are made of was resolved in the plan (`make_plan`).

    The controller and the log take the command the touch decodes from the Context's
    stroke points and latents; with `fixed_command`, `plan.command` as it stands instead
    (a test signal or a recorded command put in the plan: `bench_force_tracking`'s
    sinusoidal force), from a constant source.

    The default context starts the arm at the plan's start posture, that of the default
    latents; a context that carries other latents is put at its own with
    `set_start_pose`.
    """
    s = plan.scenario
    builder = DiagramBuilder()
    stroke_order, touch = add_trajectory_sources(builder, plan)
    plant, scene_graph, models, sensor = add_station_plant(builder, plan, "wrist_force_sensor")
    controller = add_controller(builder, plan)
    # the real cell's faults between them: the sensor's signal and the motors' torque
    wrench, torque = add_faults(
        builder,
        wrench_port=sensor.wrench_output,
        torque_port=controller.torque_output,
        faults=s.faults,
        dt=s.time_step_s,
    )
    builder.Connect(plant.get_state_output_port(models.arm), controller.state_input)
    builder.Connect(wrench, controller.wrench_input)
    command = touch.command_samples_output
    if fixed_command:
        command = builder.AddNamedSystem(
            "fixed_command", ConstantValueSource(AbstractValue.Make(plan.command))
        ).get_output_port()
    builder.Connect(command, controller.command_input)
    builder.Connect(torque, plant.get_actuation_input_port(models.arm))
    # the ground-truth contact and the log (the mark is computed from it after the run,
    # hcvae_app.marks)
    reader, logger = _add_contact_and_log(
        builder, plan, plant, scene_graph, models, wrench=wrench, torque=torque, command=command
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
    diagram.set_name(plan.name)
    # the start posture of the default context, the one a new context starts from
    plant.SetDefaultPositions(models.arm, plan.q_start)
    handles = DiagramHandles(
        plan=plan,
        plant=plant,
        scene_graph=scene_graph,
        models=models,
        stroke_order=stroke_order,
        touch=touch,
        sensor=sensor,
        controller=controller,
        contact_reader=reader,
        logger=logger,
        meshcat_visualizer=visualizer,
    )
    return diagram, handles


def add_trajectory_sources(builder: DiagramBuilder, plan: Plan):
    """The hierarchy, VAE_point decoder(s) -> CVAE_traj decoder; returns both sources.
    A drawing's stroke order is given, not learned: its lines come from a
    `DrawingSource` in the VAE_point decoder's place."""
    if plan.drawing is not None:
        stroke_order = builder.AddNamedSystem("stroke_order", DrawingSource(plan.stroke_points))
    else:
        stroke_order = builder.AddNamedSystem(
            "stroke_order",
            StrokeOrderSource(
                models=plan.letters, placements=plan.placements, z_points=plan.z_points
            ),
        )
    touch = builder.AddNamedSystem(
        "touch",
        TouchTrajectorySource(
            num_strokes=len(plan.stroke_points), seed=plan.scenario.seed, **plan.touch_args
        ),
    )
    builder.Connect(stroke_order.stroke_points_output, touch.stroke_points_input)
    return stroke_order, touch


def add_station_plant(builder: DiagramBuilder, plan: Plan, sensor_name: str):
    """The simulated cell: the plant (discrete at Ts, hydroelastic contact only) with the
    arm, the wrist sensor weld, the tool and the work piece (the plan's faults applied),
    and the wrist force sensor; returns (plant, scene_graph, models, sensor)."""
    s = plan.scenario
    config = MultibodyPlantConfig(
        time_step=s.time_step_s,
        contact_model="hydroelastic",
        discrete_contact_approximation=plan.contact_solver,
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    models = add_station_models(plant, plan.tool.name, s.faults, plan.cell)
    plant.Finalize()
    sensor = builder.AddNamedSystem(
        sensor_name, WristForceSensor(sensor_joint_index=models.sensor_joint.index())
    )
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.reaction_forces_input)
    return plant, scene_graph, models, sensor


def add_controller(builder: DiagramBuilder, plan: Plan, offset: float = 0.0):
    """The impedance/DOB controller of the plan's gains, on the nominal arm and tool (the
    model's tool mass, whatever the real tool's), updating `offset` into each period."""
    control = plan.control_models
    return builder.AddNamedSystem(
        "impedance_dob_controller",
        ImpedanceDobController(
            control_plant=plan.control_plant,
            tip_frame=control.tip_frame,
            sensor_frame=control.sensor_frame,
            tool_mass_kg=control.tool_mass_kg,
            gains=plan.gains,
            period=plan.scenario.time_step_s,
            offset=offset,
        ),
    )


def _add_contact_and_log(
    builder, plan: Plan, plant, scene_graph, models, *, wrench, torque, command
):
    """The tool's ground-truth contact (`ContactForceReader`) and the run's log
    (`ForceLogger`) of the station's signals; returns both."""
    control = plan.control_models
    tool_ids = scene_graph.model_inspector().GetGeometries(
        plant.GetBodyFrameIdOrThrow(models.tool_body.index()), Role.kProximity
    )
    reader = builder.AddNamedSystem(
        "contact_force_reader", ContactForceReader(tool_geometry_ids=tool_ids)
    )
    builder.Connect(plant.get_contact_results_output_port(), reader.contact_results_input)
    logger = ForceLogger.AddToBuilder(
        builder=builder,
        state_port=plant.get_state_output_port(models.arm),
        wrench_port=wrench,
        contact_forces_port=plant.get_generalized_contact_forces_output_port(models.arm),
        contact_port=reader.contact_output,
        command_samples_port=command,
        torque_port=torque,
        control_plant=plan.control_plant,
        tip_frame=control.tip_frame,
        sensor_frame=control.sensor_frame,
        tool_mass_kg=control.tool_mass_kg,
        surface=plan.cell.surface,
        publish_period=plan.scenario.time_step_s,
    )
    return reader, logger
