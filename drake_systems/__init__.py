"""Drake systems of the letter-writing station: the learned decoders as trajectory
sources, the impedance/DOB controller (its kinematics compiled in `chain_kinematics`), the
wrist sensor, the contact reader, the force logger, the named signals, and the 1 ms
diagram (the marks are computed after a run, in `hcvae_app.marks`).

Running a scenario, its metrics and pictures live in `hcvae_app`.

The names below are imported on first use, so that importing one module of the package
(``drake_systems.scenario`` for a CLI's ``--help``) does not load Drake and torch.
"""

from hcvae_common.lazy import lazy_exports

_EXPORTS = {
    "ControllerGains": "drake_systems.scenario",
    "Scenario": "drake_systems.scenario",
    "DiagramHandles": "drake_systems.diagram",
    "build_diagram": "drake_systems.diagram",
    "set_start_pose": "drake_systems.diagram",
    "start_pose": "drake_systems.diagram",
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports("drake_systems", _EXPORTS)
