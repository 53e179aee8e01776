"""The station diagram: stroke order -> touch -> controller -> arm on the plate, at 1 ms."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from drake_systems.contact_force_reader import ContactForceReader
from drake_systems.force_logger import ForceLogger
from drake_systems.impedance_dob_controller import ImpedanceDobController
from drake_systems.plate_mark_map import PlateMarkMap
from drake_systems.reach import Q_SEED, OutOfReachError, solve_tip_ik
from drake_systems.scenario import Scenario
from drake_systems.station import (
    LIFT_M,
    PRESS_DEPTH_M,
    add_station_models,
    make_control_plant,
    p_WPlate,
)
from drake_systems.stroke_order_source import StrokeOrderSource
from drake_systems.touch_trajectory_source import TouchTrajectorySource
from drake_systems.wrist_force_sensor import WristForceSensor
from hcvae.generate import stroke_order_model, touch_model


@dataclass
class DiagramHandles:
    """The systems of a built diagram, and what a run needs to read them."""

    plant: object
    scene_graph: object
    models: object
    stroke_order: StrokeOrderSource
    touch: TouchTrajectorySource
    sensor: WristForceSensor
    controller: ImpedanceDobController
    contact_reader: ContactForceReader
    mark_map: PlateMarkMap
    logger: ForceLogger
    control_plant: object
    q0: np.ndarray
    trajectory: object  # the command PiecewisePolynomial for the default context
    meshcat_visualizer: object | None = None
    z_point: np.ndarray | None = None


def build_diagram(scenario: Scenario, *, meshcat=None):
    """Builds the station for `scenario`; returns (diagram, DiagramHandles).

    Raises:
        UnknownModelError: the letter or touch has no model.
        OutOfReachError: the first command is outside the arm's reach.
    """
    tool = scenario.resolved_tool
    letter_model = stroke_order_model(scenario.char, scenario.model_dir)
    touch = touch_model(scenario.touch, scenario.model_dir)
    builder = DiagramBuilder()
    # the plant: discrete at Ts, hydroelastic contact only
    config = MultibodyPlantConfig(
        time_step=scenario.time_step_s,
        contact_model="hydroelastic",
        discrete_contact_approximation=scenario.contact_solver,
    )
    plant, scene_graph = AddMultibodyPlant(config, builder)
    # the models: arm, wrist sensor weld, tool, plate
    models = add_station_models(plant, tool)
    plant.Finalize()
    # the hierarchy: VAE_point decoder -> CVAE_traj decoder
    z_point = None
    if scenario.seed is not None:
        z_point = letter_model.sample_latent(np.random.default_rng([scenario.seed, 0]))
    stroke_order = builder.AddNamedSystem(
        "stroke_order", StrokeOrderSource(model=letter_model, z_point=z_point)
    )
    touch_source = builder.AddNamedSystem(
        "touch",
        TouchTrajectorySource(
            touch=touch,
            num_strokes=stroke_order.num_strokes,
            p_WLetter=p_WPlate,
            contact_z_offset_m=scenario.height_offset_mm * 1e-3 - PRESS_DEPTH_M[tool],
            lift_m=LIFT_M,
            seed=scenario.seed,
            dt=scenario.time_step_s,
        ),
    )
    builder.Connect(stroke_order.stroke_points_output, touch_source.stroke_points_input)
    # the start pose: IK above the first command (the same decode the sources will run)
    points = letter_model.decode(z_point)
    trajectory = touch_source.make_trajectory(points.reshape(-1))
    control_plant, control_models = make_control_plant(tool)
    q0 = solve_tip_ik(control_plant, control_models.tip_frame, trajectory.value(0.0)[:3, 0], Q_SEED)
    if q0 is None:
        raise OutOfReachError("the first command point is outside the arm's reach")
    plant.SetDefaultPositions(models.arm, q0)
    # the wrist force sensor and the controller
    sensor = builder.AddNamedSystem(
        "wrist_force_sensor", WristForceSensor(sensor_joint_index=models.sensor_joint.index())
    )
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.reaction_forces_input)
    controller = builder.AddNamedSystem(
        "impedance_dob_controller",
        ImpedanceDobController(
            control_plant=control_plant,
            tip_frame=control_models.tip_frame,
            sensor_frame=control_plant.GetFrameByName("tool_base"),
            tool_mass_kg=models.tool_mass_kg,
            gains=scenario.effective_gains(),
            q0=q0,
            period=scenario.time_step_s,
        ),
    )
    builder.Connect(plant.get_state_output_port(models.arm), controller.state_input)
    builder.Connect(sensor.wrench_output, controller.wrench_input)
    builder.Connect(touch_source.command_output, controller.command_input)
    builder.Connect(controller.torque_output, plant.get_actuation_input_port(models.arm))
    # the ground-truth contact, the mark on the plate and the log
    inspector = scene_graph.model_inspector()
    tool_ids = inspector.GetGeometries(
        plant.GetBodyFrameIdOrThrow(models.tool_body.index()), Role.kProximity
    )
    reader = builder.AddNamedSystem(
        "contact_force_reader", ContactForceReader(tool_geometry_ids=tool_ids)
    )
    builder.Connect(plant.get_contact_results_output_port(), reader.contact_results_input)
    mark_map = PlateMarkMap.AddToBuilder(
        builder=builder,
        contact_port=reader.contact_output,
        p_WCenter=p_WPlate,
        mode="ink" if tool == "pen" else "wear",
        period=scenario.time_step_s,
    )
    logger = ForceLogger.AddToBuilder(
        builder=builder,
        state_port=plant.get_state_output_port(models.arm),
        wrench_port=sensor.wrench_output,
        contact_port=reader.contact_output,
        command_port=touch_source.command_output,
        torque_port=controller.torque_output,
        control_plant=control_plant,
        tip_frame=control_models.tip_frame,
        sensor_frame=control_plant.GetFrameByName("tool_base"),
        tool_mass_kg=models.tool_mass_kg,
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
    diagram.set_name(f"hcvae_station_{scenario.char}_{touch.name}_{tool}")
    handles = DiagramHandles(
        plant=plant,
        scene_graph=scene_graph,
        models=models,
        stroke_order=stroke_order,
        touch=touch_source,
        sensor=sensor,
        controller=controller,
        contact_reader=reader,
        mark_map=mark_map,
        logger=logger,
        control_plant=control_plant,
        q0=q0,
        trajectory=trajectory,
        meshcat_visualizer=visualizer,
        z_point=z_point,
    )
    return diagram, handles
