"""Compiles the numba kernels that a run uses, once, into numba's cache: `make setup`
runs it after installing.

numba compiles a kernel the first time a process calls it and caches it beside its
source for every later process; a fresh install's first `hcvae-run` would otherwise
spend tens of seconds compiling the controller's steps, the command's samples, the
arm's kinematics, the plate's raster and the legibility's centre-line before its
progress bar shows. Simulating the shipped letter once, writing nothing, compiles each
of them with the types a run gives them. A kernel that only another scenario uses
(surface following, the hardware path) compiles on its first use."""

from __future__ import annotations

import time

from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae_app.run import simulate
from hcvae_common.cli import quiet_known_warnings


def warm_up() -> float:
    """Simulates the default scenario without writing files; returns the seconds taken."""
    quiet_known_warnings()
    t0 = time.perf_counter()
    simulate(make_plan(Scenario()), progress=False, record_html=False)
    return time.perf_counter() - t0


if __name__ == "__main__":
    print("compiling the run's numba kernels into their cache (once per install)", flush=True)
    print(f"done in {warm_up():.0f} s")
