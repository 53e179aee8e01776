"""DrawingSource: a drawing's lines, given, in the stroke-order decoder's place."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class DrawingSource(LeafSystem):
    """Emits the lines of a drawing (`hcvae.drawing.Drawing.stroke_points`): the stroke
    order of an SVG or a seam is given, not learned, so it takes VAE_point's place.

    .. pydrake_system::

        name: DrawingSource
        output_ports:
        - stroke_points

    ``stroke_points`` has 6 M values, as `StrokeOrderSource`'s: for each line m,
    (x_s, y_s, fz_s, x_e, y_e, fz_e) in the work piece's frame [m] and newtons. They are
    a numeric parameter of the Context, and the port depends on it alone. (Drake's
    ConstantVectorSource declares its output as depending on time too, so the touch's
    trajectory cached downstream of it would be decoded again at every step.)
    """

    def __init__(self, stroke_points: np.ndarray):
        super().__init__()
        points = np.asarray(stroke_points, dtype=float).reshape(-1, 6)
        self.num_strokes = len(points)
        self._index = self.DeclareNumericParameter(BasicVector(points.reshape(-1)))
        self.stroke_points_output = self.DeclareVectorOutputPort(
            "stroke_points",
            points.size,
            lambda context, out: out.SetFromVector(
                context.get_numeric_parameter(self._index).get_value()
            ),
            prerequisites_of_calc={self.all_parameters_ticket()},
        )

    def stroke_points(self, context) -> np.ndarray:
        """The (M, 6) lines of this context."""
        return self.stroke_points_output.Eval(context).reshape(self.num_strokes, 6)
