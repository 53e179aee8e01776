"""ContactForceReader: the ground-truth tool-plate contact, from the plant's contact results."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem

from drake_systems.signals import Contact, index, size

_FX, _FY, _FZ, _CX, _CY, _CZ = (index(Contact, f) for f in ("fx", "fy", "fz", "cx", "cy", "cz"))
_AREA, _N_HYDRO, _N_POINT = (index(Contact, f) for f in ("area", "num_hydroelastic", "num_point"))


def _pack(fx, fy, fz, cx, cy, cz, area, n_hydro, n_point) -> list[float]:
    """The values in `signals.Contact`'s order."""
    value = [0.0] * size(Contact)
    value[_FX], value[_FY], value[_FZ] = fx, fy, fz
    value[_CX], value[_CY], value[_CZ] = cx, cy, cz
    value[_AREA], value[_N_HYDRO], value[_N_POINT] = area, n_hydro, n_point
    return value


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

    In the station the logger samples it every `force_logger.CONTACT_PATCH_PERIOD_S`
    for the patch (the marks); the logged force comes from the plant's generalized
    contact forces every step (`force_logger.ForceLogger.contact_forces_W`).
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
        # plain floats: numpy on 3-vectors costs more than this arithmetic, every 1 ms
        results = self.contact_results_input.Eval(context)
        n_hydro = results.num_hydroelastic_contacts()
        n_point = results.num_point_pair_contacts()
        fx = fy = fz = cx = cy = cz = area = 0.0
        for i in range(n_hydro):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            x, y, z = info.F_Ac_W().translational().tolist()
            sign = 1.0 if surface.id_M() in self._tool_ids else -1.0
            fx, fy, fz = fx + sign * x, fy + sign * y, fz + sign * z
            a = surface.total_area()
            px, py, pz = surface.centroid().tolist()
            cx, cy, cz, area = cx + a * px, cy + a * py, cz + a * pz, area + a
        if area > 0:
            cx, cy, cz = cx / area, cy / area, cz / area
        for i in range(n_point):
            info = results.point_pair_contact_info(i)
            x, y, z = info.contact_force().tolist()
            sign = 1.0 if info.point_pair().id_B in self._tool_ids else -1.0
            fx, fy, fz = fx + sign * x, fy + sign * y, fz + sign * z
            cx, cy, cz = info.contact_point().tolist()
        output.SetFromVector(_pack(fx, fy, fz, cx, cy, cz, area, n_hydro, n_point))
