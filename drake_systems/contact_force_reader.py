"""ContactForceReader: the ground-truth tool-plate contact, from the plant's contact results."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem

from drake_systems.signals import Contact, index, size, span

_FORCE, _CENTROID = span(Contact, "fx", "fz"), span(Contact, "cx", "cz")
_AREA, _N_HYDRO, _N_POINT = (index(Contact, f) for f in ("area", "num_hydroelastic", "num_point"))


class ContactForceReader(LeafSystem):
    """Sums the tool's contact with the plate from the plant's contact results.

    .. pydrake_system::

        name: ContactForceReader
        input_ports:
        - contact_results
        output_ports:
        - contact

    ``contact`` (`signals.Contact`): the contact force on the tool in the world frame
    [N], the area-weighted patch centroid in the world frame [m], the total patch area
    [m^2], and the numbers of hydroelastic and of point contacts. A contact counts where
    one of its geometries is the tool's (`tool_geometry_ids`); its force is the one on
    the tool whichever of the pair Drake names first.
    """

    def __init__(self, *, tool_geometry_ids):
        super().__init__()
        self._tool_ids = set(tool_geometry_ids)
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self.contact_output = self.DeclareVectorOutputPort(
            "contact", size(Contact), self._calc_contact
        )

    def _calc_contact(self, context, output):
        results = self.contact_results_input.Eval(context)
        n_hydro = results.num_hydroelastic_contacts()
        n_point = results.num_point_pair_contacts()
        value = np.zeros(size(Contact))
        value[_N_HYDRO], value[_N_POINT] = n_hydro, n_point
        for i in range(n_hydro):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            # F_Ac_W acts on the body of geometry M
            f = info.F_Ac_W().translational()
            value[_FORCE] += f if surface.id_M() in self._tool_ids else -f
            a = surface.total_area()
            value[_CENTROID] += a * surface.centroid()
            value[_AREA] += a
        if value[_AREA] > 0:
            value[_CENTROID] /= value[_AREA]
        for i in range(n_point):
            info = results.point_pair_contact_info(i)
            # contact_force is applied on body B
            f = info.contact_force()
            value[_FORCE] += f if info.point_pair().id_B in self._tool_ids else -f
            value[_CENTROID] = info.contact_point()
        output.SetFromVector(value)
