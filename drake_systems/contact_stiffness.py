"""The contact stiffness of a tool on a work piece, probed in Drake's own contact model,
and the normal force gain it sets (`derived_force_gain`).

The force loop of the impedance law closes through the contact: along the normal,
    z'' = -Kd_z z' - Kp_z (z - z_c) + Kf_z (F_ref - F),   F = F(penetration),
so near a pressing force F0 the loop is a second-order system with the stiffness
Kp_z + Kf_z k_c, k_c = dF/d(penetration) at F0. Its damping ratio is
zeta = Kd_z / (2 sqrt(Kp_z + Kf_z k_c)). Table II's Kf_z = 0.15 on the plate's stiff
hydroelastic contact makes it strongly overdamped: a slow pole near 1 Hz, so a pen's
6 Hz touch reaches the work piece at a quarter of its size. The derived gain places the
loop at `FORCE_LOOP_DAMPING` instead: Kf_z = ((Kd_z / (2 zeta))^2 - Kp_z) / k_c. The
loop's natural frequency is then Kd_z / (2 zeta) rad/s (21 Hz with Table II's Kd_z),
whatever the tool and the surface, and its stiffness Kf_z k_c is 17.7 kN/m; about twice
that (Kf_z 4 on the pen, 37 kN/m) makes the xArm 6 oscillate
(bench/bench_force_tracking.py).

k_c is probed, not assumed: a continuous MultibodyPlant holds the tool as a free body
and the work piece, the tool's tip is set at depths along the surface's normal at its
centre, and the hydroelastic force is read from the plant's ContactResults (zero
velocity, so no dissipation). That is the very contact the simulation integrates, with
the tool's and the surface's meshes, not a Hertz formula for one tip shape.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from drake_systems.surfaces import SurfaceSpec, make_surface

# The force loop's damping ratio the derived gain places, a little over 1/sqrt(2) (the
# quickest second-order loop whose gain has no resonance peak). Measured with 'A' and
# pen-short (bench/bench_force_tracking.py): 0.9 gave arm6 0.82 of the touch's
# oscillation, 12 ms late; 1/sqrt(2) gave the light xArm 6, the shipped arm nearest to
# oscillating, a force RMSE of 0.066 N; 0.75 gives every shipped arm 0.87-0.88, 9-10 ms,
# 0.033-0.054 N. The sampled loop's delay and the DOB take some of the ideal loop's speed.
FORCE_LOOP_DAMPING = 0.75
MAX_DEPTH_M = 3e-3  # the deepest probe: no tool presses its tip further in


class ContactProbeError(ValueError):
    """A tool and work piece whose contact cannot be probed at the asked force."""


@dataclass(frozen=True)
class ContactStiffness:
    """The probed contact: the normal force F0 it was probed at [N], the tip's
    penetration there [m], and the stiffness dF/d(penetration) there [N/m]."""

    force_n: float
    depth_m: float
    stiffness_n_per_m: float

    def summary(self) -> dict:
        return {
            "probed_force_n": self.force_n,
            "probed_depth_m": self.depth_m,
            "contact_stiffness_n_per_m": self.stiffness_n_per_m,
        }


class _Probe:
    """The tool as a free body over the work piece at its centre."""

    def __init__(self, tool: str, surface_spec: str):
        from drake_systems.station import _add_model, _tool_xml, make_parser

        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=0.0, contact_model="hydroelastic"), builder
        )
        self.surface = make_surface(surface_spec)
        self.surface.add_to(plant)
        # the tool's axis (its tip frame's z) along the inward normal at the centre
        frame = self.surface.frames(np.zeros((1, 2)))[0]
        self.normal = frame[:, 2]
        self.R_WT = RotationMatrix(np.c_[frame[:, 0], -frame[:, 1], -frame[:, 2]])
        self.centre = self.surface.point(np.zeros((1, 2)))[0]
        instance = _add_model(make_parser(plant), _tool_xml(tool, 1.0), "urdf")
        plant.Finalize()
        self.plant, self.diagram = plant, builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.body = plant.GetBodyByName("tool_base", instance)
        self.X_BT = plant.CalcRelativeTransform(
            self.plant_context, self.body.body_frame(), plant.GetFrameByName("tip", instance)
        )

    def force(self, depth_m: float) -> float:
        """The normal force on the tool with its tip `depth_m` inside the surface."""
        X_WT = RigidTransform(self.R_WT, self.centre - depth_m * self.normal)
        self.plant.SetFreeBodyPose(
            self.plant_context, self.body, X_WT.multiply(self.X_BT.inverse())
        )
        results = self.plant.get_contact_results_output_port().Eval(self.plant_context)
        total = np.zeros(3)
        for i in range(results.num_hydroelastic_contacts()):
            f = results.hydroelastic_contact_info(i).F_Ac_W().translational()
            # F_Ac_W is the force on the body of the contact's geometry M; count it on
            # the tool, whichever side the tool is
            total += f
        return abs(float(total @ self.normal))

    def depth_at(self, force_n: float) -> float:
        """The penetration at which the normal force is `force_n` (bisection: the force
        grows with depth)."""
        lo, hi = 0.0, MAX_DEPTH_M
        if self.force(hi) < force_n:
            raise ContactProbeError(
                f"the tool does not reach {force_n:g} N within {MAX_DEPTH_M * 1e3:g} mm "
                "of the work piece"
            )
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.force(mid) < force_n else (lo, mid)
        return 0.5 * (lo + hi)


@functools.cache
def contact_stiffness(tool: str, surface: str, force_n: float) -> ContactStiffness:
    """The contact stiffness of `tool` pressing on `surface` (a `SurfaceSpec` text) with
    the normal force `force_n` [N]: the secant of the probed force over the depths where
    it is 0.5 and 1.5 times `force_n` (the force's curvature with depth, a sphere's
    F ~ depth^2, is averaged out by the symmetric span; a mesh's facets by its width).

    Raises:
        ContactProbeError: a force that is not positive, or not reached.
    """
    if not (force_n > 0 and math.isfinite(force_n)):
        raise ContactProbeError(f"a contact is probed at a positive force, not {force_n!r} N")
    probe = _Probe(tool, SurfaceSpec.parse(surface).label)
    low, depth, high = (probe.depth_at(k * force_n) for k in (0.5, 1.0, 1.5))
    return ContactStiffness(
        force_n=float(force_n),
        depth_m=float(depth),
        stiffness_n_per_m=float(force_n / (high - low)),
    )


def derived_force_gain(kp_z: float, kd_z: float, stiffness_n_per_m: float) -> float:
    """The normal force gain Kf_z [m/(N s^2)] that places the force loop's damping ratio
    at `FORCE_LOOP_DAMPING` on a contact of this stiffness (module docstring); 0 where the
    impedance alone is already that quick."""
    loop = (kd_z / (2 * FORCE_LOOP_DAMPING)) ** 2 - kp_z
    return max(loop, 0.0) / stiffness_n_per_m


def scenario_force_gain(
    gains, *, rule: str, force_control: bool, tool: str, surface: str, fz_command: np.ndarray
):
    """`gains` (a `ControllerGains`) with the normal force gain a scenario's `rule` asks
    for (`Scenario.force_gain`), and what it came from (summary.json's
    ``controller.force_gain``): Table II's (``gains.kf`` as given) for "table2" or with
    force control off, or, for "contact", the one derived from the contact stiffness of
    `tool` on `surface` (a `SurfaceSpec` text) at the mean of the commanded normal forces
    `fz_command` in contact (`derived_force_gain`).

    Raises:
        ContactProbeError: the contact cannot be probed at that force.
    """
    if rule == "table2" or not force_control:
        return gains, {"rule": rule if force_control else "off", "kf_z": gains.kf[2]}
    pressing = fz_command[fz_command > 0]
    if not len(pressing):  # no force commanded anywhere: the gain does not act
        return gains, {"rule": "table2", "kf_z": gains.kf[2], "why": "no force commanded"}
    probed = contact_stiffness(tool, surface, float(np.mean(pressing)))
    kf_z = derived_force_gain(gains.kp[2], gains.kd[2], probed.stiffness_n_per_m)
    kf = (*gains.kf[:2], kf_z, *gains.kf[3:])
    return replace(gains, kf=kf), {"rule": "contact", "kf_z": kf_z, **probed.summary()}
