"""The app around the station: running a scenario and writing its results (log, summary,
pictures, replay), the metrics, the reproduction report, and the command-line tools.

`hcvae` learns, `drake_systems` simulates, this package runs and reports.
"""

from hcvae_app.run import RunResult, SimulationFailure, simulate

__all__ = ["RunResult", "SimulationFailure", "simulate"]
