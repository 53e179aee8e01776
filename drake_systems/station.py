"""The station's models: the arm, the wrist force sensor weld, the tool and the work
piece, and the cell that places them (`Cell`, `make_cell`).

The shipped arm and the tools are loaded from `models_urdf/`; any other arm from its own
file (`drake_systems.arm`); the work piece is a surface of `drake_systems.surfaces`.
Nothing is downloaded at run time.
"""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex, RigidBody, WeldJoint

from drake_systems.arm import SHIPPED_ARM, ArmDescription, describe_arm, scaled_xml
from drake_systems.surfaces import Surface, SurfaceSpec, make_surface, surface_half_extent_m
from hcvae.tool import tool_spec

PACKAGE_XML = Path(__file__).resolve().parents[1] / "models_urdf" / "package.xml"

# Where the shipped arm6's work piece centre sits in the world, in front of the arm.
p_WPlate = np.array([0.45, 0.0, 0.10])
LIFT_M = 0.005  # pen-up height above the surface
# How close to the work piece's edge a drawing may come [m]: the tool's tip needs the
# surface under its whole contact patch.
EDGE_MARGIN_M = 0.005
# A text's characters are laid out this far inside the work piece's edge [m]: the edge
# margin and room for a touch's swing beyond its lines.
TEXT_MARGIN_M = 0.012
MIN_CLEARANCE_M = 0.002  # the least pen-up height above the surface, whatever the offset


@dataclass(frozen=True)
class Cell:
    """Where things are: the arm (as loaded), its base pose X_WB, the work piece's
    surface placed in the world, and the arm's drawing posture at its centre (the IK
    seed of every solve).

    `placement` says how the work piece's centre was chosen: "shipped" (arm6's, at
    `p_WPlate`), "given" (``--work-piece``) or "searched" (`reach.find_work_piece`)."""

    arm: ArmDescription
    X_WB: RigidTransform
    surface: Surface
    q_seed: np.ndarray
    placement: str

    def summary(self) -> dict:
        return {
            **self.arm.summary(),
            "base_pose_xyz_rpy": [
                *self.X_WB.translation().tolist(),
                *RollPitchYaw(self.X_WB.rotation()).vector().tolist(),
            ],
            **self.surface.summary(),
            "work_piece_placement": self.placement,
        }


def base_transform(base_pose) -> RigidTransform:
    """X_WB of a base pose (x, y, z [m], roll, pitch, yaw [rad])."""
    x, y, z, roll, pitch, yaw = (float(v) for v in base_pose)
    return RigidTransform(RollPitchYaw(roll, pitch, yaw), [x, y, z])


@functools.cache
def make_cell(
    arm: str = SHIPPED_ARM,
    flange: str | None = None,
    base_pose: tuple = (0.0,) * 6,
    surface: str = "plate",
    work_piece: tuple | None = None,
    tool: str = "pen",
) -> Cell:
    """The cell of a scenario's arm and work piece (cached: the search runs once).

    The work piece's centre: `work_piece` where given; arm6 at its base's identity pose
    keeps the shipped `p_WPlate`; any other arm gets the centre `reach.find_work_piece`
    chooses in its dexterous workspace.

    Raises:
        ArmError, SurfaceError: an arm or surface that cannot be used.
        OutOfReachError: the given work piece is out of the arm's reach, or the search
            found no place for it.
    """
    from drake_systems.reach import (
        Q_SEED,
        OutOfReachError,
        arm_length,
        find_work_piece,
        solve_tip_ik,
    )

    description = describe_arm(arm, flange)
    spec = SurfaceSpec.parse(surface)
    X_WB = base_transform(base_pose)
    plant, models = _control_plant(tool, description, X_WB)
    q_seed = Q_SEED if description.is_shipped else None
    if work_piece is not None:
        centre, placement = np.asarray(work_piece, dtype=float), "given"
    elif description.is_shipped and X_WB.IsExactlyIdentity():
        centre, placement = p_WPlate, "shipped"
    else:
        joints = [plant.GetJointByName(j, models.arm) for j in description.joints]
        length = arm_length(plant, models.tip_frame, joints, X_WB)
        centre, q_seed = find_work_piece(plant, models.tip_frame, X_WB, length)
        placement = "searched"
    placed = make_surface(spec, centre)
    normal = placed.frames(np.zeros((1, 2)))[0, :, 2]
    seeds = [s for s in (q_seed, *posture_seeds(plant)) if s is not None]
    for seed in seeds:
        q = solve_tip_ik(plant, models.tip_frame, centre + LIFT_M * normal, seed, axis_W=-normal)
        if q is not None:
            break
    else:
        raise OutOfReachError(
            f"the work piece's centre ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) m is "
            f"outside the reach of {description.name} with the tool along the surface normal"
        )
    # the seed kept: arm6's own (its runs start as they always have), else this posture
    q_seed = Q_SEED if description.is_shipped else q
    return Cell(arm=description, X_WB=X_WB, surface=placed, q_seed=q_seed, placement=placement)


def posture_seeds(plant) -> list[np.ndarray]:
    """IK seeds spread over the joint ranges: their middle, and a few fixed draws."""
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    rng = np.random.default_rng(0)
    return [(lo + hi) / 2, *(rng.uniform(lo, hi) for _ in range(8))]


def shipped_cell() -> Cell:
    """arm6 on the plate at `p_WPlate`."""
    return make_cell()


@dataclass
class StationModels:
    """Handles to what `add_station_models` put in the plant."""

    arm: ModelInstanceIndex
    tool: ModelInstanceIndex
    sensor_joint: WeldJoint  # the flange-tool weld: its reaction is the measured wrench
    tip_frame: Frame
    sensor_frame: Frame  # the weld's child frame, where the wrist sensor measures
    tool_body: RigidBody
    tool_mass_kg: float
    flange_frame: Frame


def make_parser(plant: MultibodyPlant) -> Parser:
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    return parser


class _Gather(logging.Handler):
    def __init__(self):
        super().__init__()
        self.messages = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def _add_model(parser: Parser, xml: str, fmt: str) -> ModelInstanceIndex:
    """Parses one model from text. Drake's parser warnings (a real arm's URDF has many:
    unsupported tags, an inertia that fails the triangle inequality) are gathered into
    one debug line instead of a screenful per run."""
    logger = logging.getLogger("drake")
    gather, propagate = _Gather(), logger.propagate
    logger.addHandler(gather)
    logger.propagate = False
    try:
        (instance,) = parser.AddModelsFromString(xml, fmt)
    finally:
        logger.removeHandler(gather)
        logger.propagate = propagate
    if gather.messages:
        logging.getLogger(__name__).debug(
            "Drake's parser: %d warnings, the first: %s", len(gather.messages), gather.messages[0]
        )
    return instance


def _tool_xml(tool: str, mass: float) -> str:
    return scaled_xml((PACKAGE_XML.parent / tool_spec(tool).urdf).read_text(), mass=mass)


def _add_arm_and_tool(
    plant: MultibodyPlant,
    tool: str,
    arm: ArmDescription,
    X_WB: RigidTransform,
    *,
    link_mass: float = 1.0,
    tool_mass: float = 1.0,
) -> StationModels:
    """The arm welded to the world at its root at X_WB, `tool` welded to its flange."""
    parser = make_parser(plant)
    instance = _add_model(parser, scaled_xml(arm.xml, mass=link_mass), arm.format)
    tool_instance = _add_model(parser, _tool_xml(tool, tool_mass), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(arm.root, instance), X_WB)
    flange = plant.GetFrameByName(arm.flange, instance)
    sensor_joint = plant.WeldFrames(flange, plant.GetFrameByName("tool_base", tool_instance))
    tool_body = plant.GetBodyByName("tool_base", tool_instance)
    return StationModels(
        arm=instance,
        tool=tool_instance,
        sensor_joint=sensor_joint,
        tip_frame=plant.GetFrameByName("tip", tool_instance),
        sensor_frame=plant.GetFrameByName("tool_base", tool_instance),
        tool_body=tool_body,
        tool_mass_kg=tool_body.default_mass(),
        flange_frame=flange,
    )


def add_station_models(
    plant: MultibodyPlant, tool: str, faults=None, cell: Cell | None = None
) -> StationModels:
    """Adds the arm welded to the world at its root, `tool` welded to the flange (the
    sensor weld), and the work piece.

    `cell`: the arm, its base pose and the surface (None: the shipped cell). `faults`
    (`scenario.Faults`) changes the real cell against the nominal models: link and tool
    masses, the work piece's friction and its tilt about its x axis. The controller's own
    plant (`make_control_plant`) is always the nominal one.
    """
    cell = shipped_cell() if cell is None else cell
    f = faults
    models = _add_arm_and_tool(
        plant,
        tool,
        cell.arm,
        cell.X_WB,
        link_mass=f.link_mass_factor if f else 1.0,
        tool_mass=f.tool_mass_factor if f else 1.0,
    )
    tilt = RigidTransform(RollPitchYaw(np.deg2rad(f.tilt_deg if f else 0.0), 0.0, 0.0), np.zeros(3))
    cell.surface.add_to(plant, friction_factor=f.friction_factor if f else 1.0, X_SS_real=tilt)
    return models


def _control_plant(tool: str, arm: ArmDescription, X_WB: RigidTransform):
    """The arm and tool alone, finalized (before a Cell exists: for its search)."""
    plant = MultibodyPlant(0.0)
    models = _add_arm_and_tool(plant, tool, arm, X_WB)
    plant.Finalize()
    return plant, models


def make_control_plant(tool: str, cell: Cell | None = None) -> tuple[MultibodyPlant, StationModels]:
    """A finalized plant of the arm and tool alone, for the controller's kinematics."""
    cell = shipped_cell() if cell is None else cell
    return _control_plant(tool, cell.arm, cell.X_WB)


def text_half_extent_m(surface: str = "plate") -> np.ndarray:
    """(u, v) half sizes [m] of the area a text is laid out in on `surface`: where a
    drawing may go less `TEXT_MARGIN_M` (the same as `hcvae-run` lays a text out in,
    for the tools that lay one out without building the station)."""
    return surface_half_extent_m(surface) - TEXT_MARGIN_M
