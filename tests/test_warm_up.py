"""`python -m hcvae_app.warm_up` (run by `make setup`): in a fresh process it compiles
the kernels a run calls, and writes nothing but numba's cache."""

import subprocess
import sys

import pytest

KERNELS = {
    "drake_systems.controller_steps": ("control_step",),
    "drake_systems.command_samples": ("_commands_at",),
    "drake_systems.chain_kinematics": ("_tip_kinematics",),
    "hcvae_app.legibility": ("_onto_local_quadratics", "_neighbours_of_each"),
    "hcvae_app.marks": ("_rasterize",),
}
CHECK = f"""
import importlib, json
kernels = {KERNELS!r}
def compiled():
    return {{f"{{m}}.{{k}}": bool(getattr(importlib.import_module(m), k).signatures)
            for m, names in kernels.items() for k in names}}
before = compiled()
from hcvae_app.warm_up import warm_up
warm_up()
print(json.dumps({{"before": before, "after": compiled()}}))
"""


@pytest.mark.slow  # a simulated letter in a fresh process
def test_the_warm_up_compiles_the_kernels_of_a_run_and_writes_no_files(tmp_path):
    import json

    r = subprocess.run(
        [sys.executable, "-c", CHECK], capture_output=True, text=True, cwd=tmp_path, timeout=600
    )
    assert r.returncode == 0, r.stderr[-2000:]
    state = json.loads(r.stdout.strip().splitlines()[-1])
    assert not any(state["before"].values())  # a fresh process has compiled none
    assert all(state["after"].values()), state["after"]
    assert list(tmp_path.iterdir()) == []
