"""The app around the station: running a scenario and writing its results (log, summary,
pictures, replay), the metrics, the reproduction report, and the command-line tools.

`hcvae` learns, `drake_systems` simulates, this package runs and reports. The names below
are imported on first use (see `drake_systems`).
"""

from hcvae_common.lazy import lazy_exports

_EXPORTS = {
    "RunResult": "hcvae_app.run",
    "SimulationFailure": "hcvae_app.run",
    "simulate": "hcvae_app.run",
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports("hcvae_app", _EXPORTS)
