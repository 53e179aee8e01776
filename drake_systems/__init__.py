"""Drake systems of the letter-writing station: the learned decoders as trajectory
sources, the impedance/DOB controller, the wrist sensor, contact reader, mark map and
logger, and the 1 ms diagram."""

from drake_systems.diagram import DiagramHandles, build_diagram
from drake_systems.run import RunResult, SimulationFailure, simulate
from drake_systems.scenario import ControllerGains, Scenario

__all__ = [
    "ControllerGains",
    "DiagramHandles",
    "RunResult",
    "Scenario",
    "SimulationFailure",
    "build_diagram",
    "simulate",
]
