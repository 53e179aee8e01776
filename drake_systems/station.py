"""The station's models: the arm, the wrist force sensor weld, the tool and the work
piece, and the cell that places them (`Cell`, `make_cell`).

The shipped arm and the tools are loaded from `models_urdf/`; any other arm from its own
file (`drake_systems.arm`); the work piece is a surface of `drake_systems.surfaces`.
Nothing is downloaded at run time.
"""

from __future__ import annotations

import functools
import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex, RigidBody, WeldJoint

from drake_systems.arm import DRAKE_NS, SHIPPED_ARM, ArmDescription, ArmError, describe_arm
from drake_systems.chain_kinematics import SerialChain
from drake_systems.surfaces import Surface, surface_half_extent_m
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
    `p_WPlate`), "given" (``--work-piece``) or "searched" (`reach.find_work_piece`).
    `control_plant` is the arm and the tool alone, as the controller's kinematics, the
    logger and the start posture's IK know them (the real cell's faults aside)."""

    arm: ArmDescription
    X_WB: RigidTransform
    surface: Surface
    q_seed: np.ndarray
    placement: str
    control_plant: MultibodyPlant  # the nominal arm and tool alone, finalized
    control_models: StationModels  # its handles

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
    from drake_systems.reach import place_work_piece

    description = describe_arm(arm, flange)
    X_WB = base_transform(base_pose)
    plant, models = _control_plant(tool, description, X_WB)
    shipped = p_WPlate if description.is_shipped and X_WB.IsExactlyIdentity() else None
    placed, q_seed, placement = place_work_piece(
        plant,
        models,
        description,
        X_WB,
        surface,
        given=None if work_piece is None else np.asarray(work_piece, dtype=float),
        shipped=shipped,
        lift_m=LIFT_M,
    )
    return Cell(
        arm=description,
        X_WB=X_WB,
        surface=placed,
        q_seed=q_seed,
        placement=placement,
        control_plant=plant,
        control_models=models,
    )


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


def scaled_xml(xml: str, *, mass: float = 1.0, friction: float = 1.0) -> str:
    """`xml` (URDF or SDF) with its masses and inertias times `mass` and its friction
    coefficients times `friction` (a fault: the real cell against its model)."""
    if mass == 1.0 and friction == 1.0:
        return xml
    ET.register_namespace("drake", DRAKE_NS)
    root = ET.fromstring(xml)
    for element in root.iter("mass"):
        if element.get("value") is not None:  # URDF
            element.set("value", repr(float(element.get("value")) * mass))
        elif element.text:  # SDF
            element.text = repr(float(element.text) * mass)
    for element in root.iter("inertia"):
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if element.get(key) is not None:
                element.set(key, repr(float(element.get(key)) * mass))
            child = element.find(key)
            if child is not None and child.text:
                child.text = repr(float(child.text) * mass)
    for tag in ("mu_dynamic", "mu_static"):
        for element in root.iter(f"{{{DRAKE_NS}}}{tag}"):
            element.set("value", repr(float(element.get("value")) * friction))
    return ET.tostring(root, encoding="unicode")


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
    return scaled_xml(_tool_source(tool), mass=mass)


@functools.cache
def _tool_source(tool: str) -> str:
    """The tool's model file, read once (a plan's cell reads it; a diagram built later
    from the plan reads no file)."""
    return (PACKAGE_XML.parent / tool_spec(tool).urdf).read_text()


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


class FlangeKinematics:
    """The pose of an arm's flange in its root frame from joint positions given by name:
    what a robot log of joint states alone gives the tool pose by (`hcvae.bags`,
    ``--joint-topic`` with ``--arm`` and ``--flange``). The arm is read by Drake, and
    its forward kinematics is the controller's compiled chain
    (`chain_kinematics.SerialChain`): a long log's million samples in one call, where
    the plant's own calls cost tens of microseconds a sample.

    Called with the joint names (any order; names that are not the arm's joints, a
    gripper's, are ignored) and (K, n) positions [rad], it gives (K, 7) rows of x, y, z
    [m] and the quaternion qw, qx, qy, qz.

    Raises (on call):
        ArmError: a joint of the arm's chain that the names do not give.
    """

    def __init__(self, arm: str, flange: str | None = None):
        self.description = describe_arm(arm, flange)
        d = self.description
        self._plant = MultibodyPlant(0.0)
        instance = _add_model(make_parser(self._plant), d.xml, d.format)
        self._root = self._plant.GetFrameByName(d.root, instance)
        self._plant.WeldFrames(self._plant.world_frame(), self._root)
        self._flange = self._plant.GetFrameByName(d.flange, instance)
        self._plant.Finalize()
        self._chain = SerialChain.of(self._plant, self._flange)
        # each chain joint's place in the plant's positions
        self._position = np.array(
            [self._plant.GetJointByName(j, instance).position_start() for j in d.joints]
        )

    @property
    def joints(self) -> tuple[str, ...]:
        """The arm's chain joints, root to flange: the positions' order where a log
        gives no names."""
        return self.description.joints

    def summary(self) -> dict:
        """What an import's record says of the kinematics: the arm, its file, root,
        flange and joints."""
        return self.description.summary()

    def __call__(self, names, q: np.ndarray) -> np.ndarray:
        d = self.description
        missing = [j for j in d.joints if j not in names]
        if missing:
            raise ArmError(
                f"the joint states name {', '.join(names)}; the arm {d.name} also needs "
                + ", ".join(missing)
            )
        from scipy.spatial.transform import Rotation

        columns = [list(names).index(j) for j in d.joints]
        q = np.atleast_2d(np.asarray(q, dtype=float))[:, columns]
        q_plant = np.zeros((len(q), self._plant.num_positions()))
        q_plant[:, self._position] = q
        X = self._chain.tip_kinematics(q_plant)[0]
        xyzw = Rotation.from_matrix(X[:, :, :3]).as_quat()
        return np.c_[X[:, :, 3], xyzw[:, 3], xyzw[:, :3]]
