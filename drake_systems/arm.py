"""Any 6- or 7-DOF arm from a URDF or SDF file: what the station needs to know of it.

`describe_arm` reads the file once and prepares what Drake's parser is given:

- the root link is found (the one link that is no joint's child); a link named
  ``world`` and the joints from it are dropped, because the station welds the root
  itself, at the base pose, whatever the file says;
- the chain is the path of joints from the root to the flange (``--flange``; by
  default the last link of the chain: from the child of the last revolute joint on, as
  long as one fixed joint leads to one further link); its revolute joints are the arm's
  joints, and there must be 6 or 7 of them;
- every other movable joint (a gripper's fingers, a prismatic joint) is held: made
  fixed at its zero, and named in the run's summary;
- every joint of the arm gets an actuator (a ``<transmission>`` where the file has
  none; its ``<limit effort>`` is the actuator's limit);
- the arm's collision geometry is dropped: the tool is the one thing that touches the
  work piece (and self-collision is not modelled);
- a visual whose mesh file is missing, or of a kind Drake does not load, is dropped
  (counted in the summary): a missing mesh gives no visual, never a failed run;
- ``package://NAME/...`` mesh paths are looked up as the folder NAME next to the file or
  above it, as in a ROS workspace; relative paths are relative to the file.

Written with ElementTree rather than a URDF library: the preparation is an edit of the
file's own XML for Drake's parser, which no URDF library we know of keeps intact.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

MODELS = Path(__file__).resolve().parents[1] / "models_urdf"
DRAKE_NS = "http://drake.mit.edu"
SHIPPED_ARM = "arm6"
# The arms known by name: the shipped one, and three real arms the pybullet wheel's
# pybullet_data ships offline (licences in models_urdf/ARMS.md).
PYBULLET_ARMS = {
    "xarm6": "xarm/xarm6_robot.urdf",
    "panda": "franka_panda/panda.urdf",
    "iiwa": "kuka_iiwa/model.urdf",
}
ARM_NAMES = (SHIPPED_ARM, *PYBULLET_ARMS)
# mesh files Drake's parser and Meshcat take for a visual
_MESH_SUFFIXES = {".obj", ".gltf", ".glb", ".stl", ".dae", ".vtk"}
_MOVABLE = {"revolute", "continuous", "prismatic", "floating", "planar", "ball", "universal"}
_REVOLUTE = {"revolute", "continuous"}


class ArmError(ValueError):
    """An arm file that cannot be used: unreadable, too few joints, no such flange."""


@dataclass(frozen=True)
class ArmDescription:
    """An arm as the station loads it (see the module docstring)."""

    name: str  # the name asked for: a known arm's name, or the file's path
    path: str  # the file read
    format: str  # "urdf" or "sdf"
    xml: str  # the prepared file text Drake's parser is given
    model_name: str
    root: str  # the root link
    flange: str  # the link (or frame) the tool is welded to
    joints: tuple[str, ...]  # the arm's revolute joints, root to flange
    held: tuple[str, ...]  # movable joints made fixed
    dropped_visuals: int  # visuals without a loadable mesh

    @property
    def num_joints(self) -> int:
        return len(self.joints)

    @property
    def is_shipped(self) -> bool:
        return self.name == SHIPPED_ARM

    def summary(self) -> dict:
        return {
            "arm": self.name,
            "file": self.path,
            "model": self.model_name,
            "root": self.root,
            "flange": self.flange,
            "joints": list(self.joints),
            "held_joints": list(self.held),
            "dropped_visuals": self.dropped_visuals,
        }


def arm_path(name_or_path: str) -> Path:
    """The file of a known arm's name, or the path given.

    Raises:
        ArmError: the file does not exist, or pybullet_data is not installed.
    """
    if name_or_path == SHIPPED_ARM:
        return MODELS / "arm6.urdf"
    if name_or_path in PYBULLET_ARMS:
        try:
            import pybullet_data
        except ImportError:
            raise ArmError(
                f"--arm {name_or_path}: needs the pybullet wheel's pybullet_data "
                "(pip install pybullet==3.2.7)"
            ) from None
        return Path(pybullet_data.getDataPath()) / PYBULLET_ARMS[name_or_path]
    path = Path(name_or_path).expanduser()
    if not path.is_file():
        raise ArmError(
            f"--arm {name_or_path}: no such file (or give one of {', '.join(ARM_NAMES)})"
        )
    if path.suffix.lower() not in (".urdf", ".sdf"):
        raise ArmError(f"--arm {name_or_path}: expected a .urdf or .sdf file")
    return path


@functools.cache
def describe_arm(name_or_path: str = SHIPPED_ARM, flange: str | None = None) -> ArmDescription:
    """Reads and prepares the arm (see the module docstring); cached per (arm, flange).

    Raises:
        ArmError: unreadable file, fewer than 6 (or more than 7) revolute joints on the
            chain, or a flange that is no link of the arm.
    """
    path = arm_path(name_or_path)
    try:
        root_element = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ArmError(f"--arm {name_or_path}: cannot read {path}: {e}") from None
    ET.register_namespace("drake", DRAKE_NS)
    fmt = "sdf" if root_element.tag == "sdf" else "urdf"
    if fmt == "urdf" and root_element.tag != "robot":
        raise ArmError(f"--arm {name_or_path}: {path} is neither URDF (<robot>) nor SDF (<sdf>)")
    tree = _SdfTree(root_element) if fmt == "sdf" else _UrdfTree(root_element)
    if not tree.links:
        raise ArmError(f"--arm {name_or_path}: {path} has no links")
    tree.drop_world()
    root = tree.root(name_or_path)
    chain_end = flange if flange is not None else tree.default_flange(root)
    if chain_end not in tree.links:
        raise ArmError(
            f"--flange {chain_end}: no such link in {path.name}; its links are "
            + ", ".join(tree.links)
        )
    path_joints = tree.path(root, chain_end)
    joints = tuple(j for j in path_joints if tree.joint_type(j) in _REVOLUTE)
    if not 6 <= len(joints) <= 7:
        hint = ""
        if len(joints) > 7:  # an arm with a hand or gripper: the flange is along the way
            hint = (
                f"; if it carries a hand or gripper, name the arm's flange with --flange "
                f"(the link after the 6th revolute joint is {tree.child(joints[5])}, after "
                f"the 7th {tree.child(joints[6])})"
            )
        raise ArmError(
            f"--arm {name_or_path}: {len(joints)} revolute joint{'' if len(joints) == 1 else 's'} "
            f"from {root} to {chain_end}; "
            f"a 6- or 7-DOF arm is needed{hint}"
        )
    held = tuple(j for j in tree.joints if j not in joints and tree.joint_type(j) in _MOVABLE)
    for j in held:
        tree.make_fixed(j)
    tree.actuate(joints)
    tree.drop_collisions()
    dropped = tree.resolve_meshes(path)
    return ArmDescription(
        name=name_or_path,
        path=str(path),
        format=fmt,
        xml=ET.tostring(root_element, encoding="unicode"),
        model_name=tree.model_name,
        root=root,
        flange=chain_end,
        joints=joints,
        held=held,
        dropped_visuals=dropped,
    )


def _find_mesh(uri: str, base: Path) -> Path | None:
    """The mesh file of `uri` in a file at `base`, or None where there is none."""
    if uri.startswith("package://"):
        package, _, rest = uri.removeprefix("package://").partition("/")
        for folder in (base.parent, *base.parents):
            candidate = folder / package / rest
            if candidate.is_file():
                return candidate
        return None
    if uri.startswith("model://"):
        rest = uri.removeprefix("model://")
        for folder in (base.parent, *base.parents):
            if (folder / rest).is_file():
                return folder / rest
        return None
    path = Path(uri.removeprefix("file://"))
    path = path if path.is_absolute() else base.parent / path
    return path if path.is_file() else None


class _UrdfTree:
    """The links and joints of a URDF's XML, edited in place."""

    def __init__(self, root: ET.Element):
        self.element = root
        self.model_name = root.get("name", "arm")
        self.links = [link.get("name") for link in root.findall("link")]
        self.joints = {j.get("name"): j for j in root.findall("joint")}

    def joint_type(self, name: str) -> str:
        return self.joints[name].get("type", "fixed")

    def parent(self, joint: str) -> str:
        return self.joints[joint].find("parent").get("link")

    def child(self, joint: str) -> str:
        return self.joints[joint].find("child").get("link")

    def drop_world(self):
        for link in self.element.findall("link"):
            if link.get("name") == "world":
                self.element.remove(link)
                self.links.remove("world")
        for name, joint in list(self.joints.items()):
            if self.parent(name) == "world":
                self.element.remove(joint)
                del self.joints[name]

    def root(self, label: str) -> str:
        children = {self.child(j) for j in self.joints}
        roots = [link for link in self.links if link not in children]
        if len(roots) != 1:
            raise ArmError(f"--arm {label}: expected one root link, found {roots or 'none'}")
        return roots[0]

    def _children(self, link: str) -> list[str]:
        return [j for j in self.joints if self.parent(j) == link]

    def default_flange(self, root: str) -> str:
        # follow the chain through the subtree with the most revolute joints ...
        link, last_revolute_child = root, root
        while True:
            out = self._children(link)
            if not out:
                break
            j = max(out, key=lambda j: self._revolute_below(j))
            if self._revolute_below(j) == 0:
                break
            link = self.child(j)
            if self.joint_type(j) in _REVOLUTE:
                last_revolute_child = link
        # ... then on from the last revolute joint's child along single fixed joints
        link = last_revolute_child
        while True:
            out = self._children(link)
            if len(out) != 1 or self.joint_type(out[0]) != "fixed":
                return link
            link = self.child(out[0])

    def _revolute_below(self, joint: str) -> int:
        n = int(self.joint_type(joint) in _REVOLUTE)
        return n + sum(self._revolute_below(j) for j in self._children(self.child(joint)))

    def path(self, root: str, link: str) -> list[str]:
        """The joints from `root` to `link`, in order."""
        by_child = {self.child(j): j for j in self.joints}
        out = []
        while link != root:
            joint = by_child[link]
            out.append(joint)
            link = self.parent(joint)
        return out[::-1]

    def make_fixed(self, joint: str):
        self.joints[joint].set("type", "fixed")
        for transmission in self.element.findall("transmission"):
            if any(j.get("name") == joint for j in transmission.iter("joint")):
                self.element.remove(transmission)

    def actuate(self, joints):
        # the file's own transmissions of the arm's joints are kept (with any rotor
        # inertia and gear ratio), their actuators named after the joint (files repeat
        # names); the others are dropped
        have = set()
        for t in self.element.findall("transmission"):
            names = [j.get("name") for j in t.iter("joint")]
            actuator = t.find("actuator")
            if len(names) != 1 or names[0] not in joints or actuator is None or names[0] in have:
                self.element.remove(t)
                continue
            actuator.set("name", f"{names[0]}_motor")
            have.add(names[0])
        for joint in joints:
            if joint in have:
                continue
            t = ET.SubElement(self.element, "transmission", name=f"{joint}_transmission")
            ET.SubElement(t, "type").text = "transmission_interface/SimpleTransmission"
            ET.SubElement(
                ET.SubElement(t, "joint", name=joint), "hardwareInterface"
            ).text = "hardware_interface/EffortJointInterface"
            ET.SubElement(t, "actuator", name=f"{joint}_motor")

    def drop_collisions(self):
        for link in self.element.findall("link"):
            for collision in link.findall("collision"):
                link.remove(collision)

    def resolve_meshes(self, base: Path) -> int:
        """Points each visual's mesh at its file; drops those with none (their count)."""
        dropped = 0
        for link in self.element.findall("link"):
            for visual in link.findall("visual"):
                uri = self._mesh_uri(visual)
                if uri is None:
                    continue
                found = _find_mesh(uri, base)
                if found is None or found.suffix.lower() not in _MESH_SUFFIXES:
                    link.remove(visual)
                    dropped += 1
                else:
                    self._set_mesh_uri(visual, found.resolve().as_uri())
        return dropped

    def _mesh_uri(self, visual) -> str | None:
        mesh = visual.find("geometry/mesh")
        return None if mesh is None else mesh.get("filename", "")

    def _set_mesh_uri(self, visual, uri: str):
        visual.find("geometry/mesh").set("filename", uri)


class _SdfTree(_UrdfTree):
    """The same edits on an SDF's one <model>."""

    def __init__(self, root: ET.Element):
        model = root.find("model")
        world = root.find("world")
        if model is None and world is not None:  # a world file: its first model, alone
            model = world.find("model")
            if model is not None:
                root.remove(world)
                root.append(model)
        if model is None:
            raise ArmError("the SDF file has no <model>")
        self.sdf = root
        self.element = model
        self.model_name = model.get("name", "arm")
        self.links = [link.get("name") for link in model.findall("link")]
        self.joints = {j.get("name"): j for j in model.findall("joint")}

    def parent(self, joint: str) -> str:
        return self.joints[joint].findtext("parent").strip()

    def child(self, joint: str) -> str:
        return self.joints[joint].findtext("child").strip()

    def make_fixed(self, joint: str):
        self.joints[joint].set("type", "fixed")
        for axis in self.joints[joint].findall("axis"):
            self.joints[joint].remove(axis)

    def actuate(self, joints):
        # Drake's SDF parser adds an actuator to a joint whose effort limit is non-zero
        for joint in joints:
            axis = self.joints[joint].find("axis")
            axis = axis if axis is not None else ET.SubElement(self.joints[joint], "axis")
            limit = axis.find("limit")
            limit = limit if limit is not None else ET.SubElement(axis, "limit")
            effort = limit.find("effort")
            if effort is None:
                effort = ET.SubElement(limit, "effort")
                effort.text = "1e3"
            elif not effort.text or float(effort.text) == 0.0:
                effort.text = "1e3"

    def _mesh_uri(self, visual) -> str | None:
        uri = visual.find("geometry/mesh/uri")
        return None if uri is None else (uri.text or "").strip()

    def _set_mesh_uri(self, visual, uri: str):
        visual.find("geometry/mesh/uri").text = uri
