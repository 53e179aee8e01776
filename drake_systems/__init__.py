"""Drake systems of the letter-writing station: the learned decoders as trajectory
sources, the impedance/DOB controller, the wrist sensor, contact reader and mark map, the
force logger, the named signals, and the 1 ms diagram.

Running a scenario, its metrics and pictures live in `hcvae_app`.
"""

from drake_systems.diagram import DiagramHandles, build_diagram, set_start_pose, start_pose
from drake_systems.scenario import ControllerGains, Scenario

__all__ = [
    "ControllerGains",
    "DiagramHandles",
    "Scenario",
    "build_diagram",
    "set_start_pose",
    "start_pose",
]
