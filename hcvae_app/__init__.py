"""The app around the station: running a scenario and writing its results (log, summary,
pictures, replay), the metrics, the reproduction report, and the command-line tools.

`hcvae` learns, `drake_systems` simulates, this package runs and reports. The names below
are imported on first use (see `drake_systems`).
"""

import importlib

_EXPORTS = {
    "RunResult": "hcvae_app.run",
    "SimulationFailure": "hcvae_app.run",
    "simulate": "hcvae_app.run",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'hcvae_app' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
