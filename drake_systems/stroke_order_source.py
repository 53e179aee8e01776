"""StrokeOrderSource: the upper level of the paper's hierarchy (VAE_point's decoder)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hcvae.generate import StrokeOrderModel


class StrokeOrderSource(LeafSystem):
    """Emits a letter's stroke (start, end) points, decoded by a VAE_point model.

    .. pydrake_system::

        name: StrokeOrderSource
        output_ports:
        - stroke_points

    ``stroke_points`` has 6 M values: for each stroke m, (x_s, y_s, fz_s, x_e, y_e, fz_e)
    in the letter's frame (metres, on the surface) and newtons.

    The latent z_point is a numeric parameter of the Context (z = 0 by default, the mean
    of the training encodings), so a different letter variant is a different context, not
    a different system.
    """

    def __init__(self, *, model: StrokeOrderModel, z_point: np.ndarray | None = None):
        super().__init__()
        self.model = model
        latent_dim = model.net.config.latent_dim
        z = np.zeros(latent_dim) if z_point is None else np.asarray(z_point, dtype=float)
        if z.shape != (latent_dim,):
            raise ValueError(f"z_point must have {latent_dim} values, got {z.shape}")
        self._z_index = self.DeclareNumericParameter(BasicVector(z))
        self.num_strokes = model.num_strokes
        self.stroke_points_output = self.DeclareVectorOutputPort(
            "stroke_points",
            6 * self.num_strokes,
            self._calc_stroke_points,
            prerequisites_of_calc={self.all_parameters_ticket()},  # z_point alone
        )

    @property
    def z_point_parameter_index(self) -> int:
        """The index of the numeric parameter that holds z_point."""
        return self._z_index

    def stroke_points(self, context) -> np.ndarray:
        """The (M, 6) stroke points that this context's z_point decodes to."""
        return self.stroke_points_output.Eval(context).reshape(self.num_strokes, 6)

    def _calc_stroke_points(self, context, output):
        z = context.get_numeric_parameter(self._z_index).get_value()
        output.SetFromVector(self.model.decode(z).reshape(-1))
