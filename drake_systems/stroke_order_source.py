"""StrokeOrderSource: the upper level of the paper's hierarchy (VAE_point's decoder)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from hcvae.adapters import StrokeOrderModel
from hcvae.text import Placement, place


class StrokeOrderSource(LeafSystem):
    """Emits the line points of a letter, or of a text, decoded by VAE_point models.

    .. pydrake_system::

        name: StrokeOrderSource
        output_ports:
        - stroke_points

    ``stroke_points`` has 6 M values: for each line m, (x_s, y_s, fz_s, x_e, y_e, fz_e) in
    the work piece's frame (metres, on the surface) and newtons. A letter's pen-down
    stroke is one line or several (`lines_per_stroke`); a text's lines are its
    characters' in order, each character scaled and placed by its `Placement`
    (`hcvae.text.layout`).

    Each character's latent z_point is a numeric parameter of the Context (z = 0 by
    default, the mean of the training encodings), so a different variant is a different
    context, not a different system.
    """

    def __init__(
        self,
        *,
        model: StrokeOrderModel | None = None,
        z_point: np.ndarray | None = None,
        models: Sequence[StrokeOrderModel] | None = None,
        placements: Sequence[Placement] | None = None,
        z_points: Sequence[np.ndarray | None] | None = None,
    ):
        """One letter (`model`, `z_point`, at its own size and place), or a text
        (`models`, one per character, with their `placements` and `z_points`)."""
        super().__init__()
        if (model is None) == (models is None):
            raise ValueError("give either model (one letter) or models (a text)")
        self.models = [model] if model is not None else list(models)
        self.placements = None if placements is None else list(placements)
        if self.placements is not None and len(self.placements) != len(self.models):
            raise ValueError(f"{len(self.placements)} placements for {len(self.models)} models")
        zs = [z_point] if model is not None else list(z_points or [None] * len(self.models))
        if len(zs) != len(self.models):
            raise ValueError(f"{len(zs)} latents for {len(self.models)} models")
        self._z_indices = []
        for m, z in zip(self.models, zs, strict=True):
            dim = m.net.config.latent_dim
            z = np.zeros(dim) if z is None else np.asarray(z, dtype=float)
            if z.shape != (dim,):
                raise ValueError(f"z_point must have {dim} values, got {z.shape}")
            self._z_indices.append(self.DeclareNumericParameter(BasicVector(z)))
        self.num_strokes = sum(m.num_strokes for m in self.models)
        self.lines_per_stroke = tuple(k for m in self.models for k in m.lines_per_stroke)
        # for each pen-down stroke, the index of the character it belongs to
        indices = [p.index for p in self.placements] if self.placements else [0]
        self.glyph_of_stroke = tuple(
            i for m, i in zip(self.models, indices, strict=True) for _ in m.lines_per_stroke
        )
        self.stroke_points_output = self.DeclareVectorOutputPort(
            "stroke_points",
            6 * self.num_strokes,
            self._calc_stroke_points,
            prerequisites_of_calc={self.all_parameters_ticket()},  # the latents alone
        )

    @property
    def glyph_of_line(self) -> np.ndarray:
        """(M,) the index of the character each line belongs to."""
        return np.repeat(self.glyph_of_stroke, self.lines_per_stroke).astype(int)

    @property
    def model(self) -> StrokeOrderModel:
        """The (first) character's model."""
        return self.models[0]

    @property
    def z_point_parameter_index(self) -> int:
        """The index of the numeric parameter that holds the (first) character's z_point."""
        return self._z_indices[0]

    @property
    def z_point_parameter_indices(self) -> list[int]:
        """The numeric parameters of each character's z_point, in order."""
        return list(self._z_indices)

    def stroke_points(self, context) -> np.ndarray:
        """The (M, 6) line points that this context's latents decode to."""
        return self.stroke_points_output.Eval(context).reshape(self.num_strokes, 6)

    def _calc_stroke_points(self, context, output):
        z_points = [context.get_numeric_parameter(i).get_value() for i in self._z_indices]
        output.SetFromVector(decode_points(self.models, z_points, self.placements).reshape(-1))


def decode_points(
    models: Sequence[StrokeOrderModel],
    z_points: Sequence[np.ndarray | None],
    placements: Sequence[Placement] | None = None,
) -> np.ndarray:
    """The (M, 6) line points of the characters `models` decode to at `z_points` (None:
    z = 0), each placed by its placement (None: a single letter at its own size)."""
    rows = []
    for i, (m, z) in enumerate(zip(models, z_points, strict=True)):
        p = m.decode(z)
        rows.append(p if placements is None else place(p, placements[i]))
    return np.concatenate(rows)
