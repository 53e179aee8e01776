"""ContactForceReader: the ground-truth tool-plate contact, from the plant's contact results."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem

CONTACT_SIZE = 9  # f_W on the tool (3), centroid p_WC (3), area [m^2], hydroelastic, point


class ContactForceReader(LeafSystem):
    """Sums the tool's contact with the plate from the plant's contact results.

    .. pydrake_system::

        name: ContactForceReader
        input_ports:
        - contact_results
        output_ports:
        - contact

    ``contact`` (9): the contact force on the tool in the world frame [N], the
    area-weighted patch centroid in the world frame [m], the total patch area [m^2], the
    number of hydroelastic contacts and of point contacts.
    """

    def __init__(self, *, tool_geometry_ids):
        super().__init__()
        self._tool_ids = set(tool_geometry_ids)
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self.contact_output = self.DeclareVectorOutputPort(
            "contact", CONTACT_SIZE, self._calc_contact
        )

    def _calc_contact(self, context, output):
        results = self.contact_results_input.Eval(context)
        n_hydro = results.num_hydroelastic_contacts()
        n_point = results.num_point_pair_contacts()
        value = np.zeros(CONTACT_SIZE)  # force (3), centroid (3), area, counts
        value[7], value[8] = n_hydro, n_point
        for i in range(n_hydro):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            # F_Ac_W acts on the body of geometry M
            f = info.F_Ac_W().translational()
            value[0:3] += f if surface.id_M() in self._tool_ids else -f
            a = surface.total_area()
            value[3:6] += a * surface.centroid()
            value[6] += a
        if value[6] > 0:
            value[3:6] /= value[6]
        for i in range(n_point):
            info = results.point_pair_contact_info(i)
            # contact_force is applied on body B
            f = info.contact_force()
            value[0:3] += f if info.point_pair().id_B in self._tool_ids else -f
            value[3:6] = info.contact_point()
        output.SetFromVector(value)
