"""WristForceSensor: the 6-axis force sensor between the flange and the tool."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.systems.framework import LeafSystem

GRAVITY_W = np.array([0.0, 0.0, -9.81])


def contact_force_W(R_WS: np.ndarray, f_S: np.ndarray, tool_mass_kg: float) -> np.ndarray:
    """The contact force on the tool, in the world frame, from the sensor's force f_S
    (what the flange applies to the tool, in the sensor frame S; R_WS as a 3x3 array):
    f = -R_WS f_S - m_tool g, the tool's weight removed (its inertia is not). Also
    sample by sample: R_WS (K, 3, 3) and f_S (K, 3) give (K, 3)."""
    return -np.einsum("...ij,...j->...i", R_WS, f_S) - tool_mass_kg * GRAVITY_W


class WristForceSensor(LeafSystem):
    """Reads the flange-tool weld's reaction as a 6-axis sensor does.

    .. pydrake_system::

        name: WristForceSensor
        input_ports:
        - reaction_forces
        output_ports:
        - wrench

    ``reaction_forces`` is the plant's reaction-forces port. ``wrench`` (6) is
    (torque, force) that the flange applies to the tool, at the sensor frame (the weld's
    child frame) and expressed in it. Like a real sensor it includes the tool's weight and
    inertia; the controller removes the weight.
    """

    def __init__(self, *, sensor_joint_index: int):
        super().__init__()
        self._joint = int(sensor_joint_index)
        self.reaction_forces_input = self.DeclareAbstractInputPort(
            "reaction_forces", AbstractValue.Make([SpatialForce()])
        )
        self.wrench_output = self.DeclareVectorOutputPort("wrench", 6, self._calc_wrench)

    def _calc_wrench(self, context, output):
        # a SpatialForce's coefficients are (torque, force)
        output.SetFromVector(self.reaction_forces_input.Eval(context)[self._joint].get_coeffs())
