"""The station's models: arm, wrist force sensor, tool and plate, from `models_urdf/`.

Everything is loaded through our own ``package://hcvae_models/...`` URIs, so nothing is
downloaded at run time.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex, RigidBody, WeldJoint

PACKAGE_XML = Path(__file__).resolve().parents[1] / "models_urdf" / "package.xml"
ARM_URL = "package://hcvae_models/arm6.urdf"
TOOL_URLS = {
    "pen": "package://hcvae_models/tools/pen.urdf",
    "grinder": "package://hcvae_models/tools/grinder.urdf",
}
PLATE_URL = "package://hcvae_models/plate.urdf"
DRAKE_NS = "http://drake.mit.edu"

# Where the plate's top surface centre sits in the world, in front of the arm.
p_WPlate = np.array([0.45, 0.0, 0.10])
# How far below the surface the position command presses in contact, per tool, so that
# position control alone (no force information) gives about the demonstrated force.
PRESS_DEPTH_M = {"pen": 3.2e-4, "grinder": 3.3e-4}
LIFT_M = 0.005  # pen-up height above the surface
# How close to the plate's edge a drawing may come [m]: the tool's tip needs the surface
# under its whole contact patch.
EDGE_MARGIN_M = 0.005
# A text's characters are laid out this far inside the plate's edge [m]: the edge margin
# and room for a touch's swing beyond its lines.
TEXT_MARGIN_M = 0.012
MIN_CLEARANCE_M = 0.002  # the least pen-up height above the surface, whatever the offset


@dataclass
class StationModels:
    """Handles to what `add_station_models` put in the plant."""

    arm: ModelInstanceIndex
    tool: ModelInstanceIndex
    plate: ModelInstanceIndex
    sensor_joint: WeldJoint  # the flange-tool weld: its reaction is the measured wrench
    tip_frame: Frame
    sensor_frame: Frame  # the weld's child frame, where the wrist sensor measures
    tool_body: RigidBody
    tool_mass_kg: float


def make_parser(plant: MultibodyPlant) -> Parser:
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


def _scaled_model(parser: Parser, url: str, *, mass: float = 1.0, friction: float = 1.0):
    """Adds the URDF at `url` with its masses and inertias times `mass` and its friction
    coefficients times `friction` (a fault: the real cell against its model)."""
    import xml.etree.ElementTree as ET

    if mass == 1.0 and friction == 1.0:
        return parser.AddModelsFromUrl(url)
    package, _, rest = url.removeprefix("package://").partition("/")
    path = Path(parser.package_map().GetPath(package)) / rest
    ET.register_namespace("drake", DRAKE_NS)
    root = ET.parse(path).getroot()
    for element in root.iter("mass"):
        element.set("value", repr(float(element.get("value")) * mass))
    for element in root.iter("inertia"):
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if element.get(key) is not None:
                element.set(key, repr(float(element.get(key)) * mass))
    for tag in ("mu_dynamic", "mu_static"):
        for element in root.iter(f"{{{DRAKE_NS}}}{tag}"):
            element.set("value", repr(float(element.get("value")) * friction))
    return parser.AddModelsFromString(ET.tostring(root, encoding="unicode"), "urdf")


def add_station_models(plant: MultibodyPlant, tool: str, faults=None) -> StationModels:
    """Adds the arm welded to the world, `tool` welded to the flange, and the plate.

    `faults` (`scenario.Faults`) changes the real cell against the nominal models: link
    and tool masses, the plate's friction and its tilt about its x axis. The controller's
    own plant (`make_control_plant`) is always the nominal one.
    """
    parser = make_parser(plant)
    f = faults
    (arm,) = _scaled_model(parser, ARM_URL, mass=f.link_mass_factor if f else 1.0)
    (tool_instance,) = _scaled_model(parser, TOOL_URLS[tool], mass=f.tool_mass_factor if f else 1.0)
    (plate,) = _scaled_model(parser, PLATE_URL, friction=f.friction_factor if f else 1.0)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", arm))
    sensor_joint = plant.WeldFrames(
        plant.GetFrameByName("flange", arm), plant.GetFrameByName("tool_base", tool_instance)
    )
    tilt = RollPitchYaw(np.deg2rad(f.tilt_deg if f else 0.0), 0.0, 0.0)
    plant.WeldFrames(
        plant.world_frame(), plant.GetFrameByName("plate", plate), RigidTransform(tilt, p_WPlate)
    )
    tool_body = plant.GetBodyByName("tool_base", tool_instance)
    return StationModels(
        arm=arm,
        tool=tool_instance,
        plate=plate,
        sensor_joint=sensor_joint,
        tip_frame=plant.GetFrameByName("tip", tool_instance),
        sensor_frame=plant.GetFrameByName("tool_base", tool_instance),
        tool_body=tool_body,
        tool_mass_kg=tool_body.default_mass(),
    )


def make_control_plant(tool: str, time_step: float = 0.0) -> tuple[MultibodyPlant, StationModels]:
    """A finalized plant of the arm and tool alone, for the controller's kinematics."""
    plant = MultibodyPlant(time_step)
    models = add_station_models(plant, tool)
    plant.Finalize()
    return plant, models


@functools.cache
def _shipped_plate_half_extent_m() -> tuple[float, float]:
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (plate,) = make_parser(plant).AddModelsFromUrl(PLATE_URL)
    plant.Finalize()
    return tuple(plate_half_extent_m(plant, scene_graph, plate))


def text_half_extent_m() -> np.ndarray:
    """(x, y) half sizes [m] of the area a text is laid out in: the shipped plate's top
    surface less `TEXT_MARGIN_M` (the same as `hcvae-run` lays a text out in, for the
    tools that lay one out without building the station; the plate is read once)."""
    return np.asarray(_shipped_plate_half_extent_m()) - TEXT_MARGIN_M


def plate_half_extent_m(plant: MultibodyPlant, scene_graph, models) -> np.ndarray:
    """(x, y) half sizes [m] of the plate's top surface, from its collision box (the
    one place its size is given is models_urdf/plate.urdf). `models`: the station's
    `StationModels`, or the plate's model instance."""
    from pydrake.geometry import Box

    inspector = scene_graph.model_inspector()
    plate = models.plate if isinstance(models, StationModels) else models
    body = plant.GetBodyByName("plate", plate)
    for geometry in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry)
        if isinstance(shape, Box):
            return np.array([shape.width() / 2, shape.depth() / 2])
    raise ValueError("the plate has no box collision geometry")
