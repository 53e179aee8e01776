"""Inference adapters of the two networks: what a Drake system or a command touches of
`VAE_point` (`StrokeOrderModel`) and `CVAE_traj` (`TouchModel`): no gradients, the
normalisation undone, SI units in and out. Any touch model, CVAE_traj or a baseline, is a
`TouchGenerator`."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch

from hcvae.checkpoint import Checkpoint, CheckpointError
from hcvae.preprocess import rotate_xy, swing_amplitude
from hcvae.tool import tool_from_name


class StrokeOrderModel:
    """Inference adapter of VAE_point: latent -> (M, 6) stroke points in SI units.

    Latents are centred: z = 0 is the mean of the training encodings. With the small KL
    weight that avoids posterior collapse, the encodings do not centre on the network's
    own origin, and decoding that origin gives a letter off the demonstrations' mean.
    """

    def __init__(self, ckpt: Checkpoint):
        if ckpt.kind != "stroke_order":
            raise CheckpointError(f"{ckpt.path}: a {ckpt.kind} checkpoint, not a stroke-order one")
        self.name = ckpt.name
        self.net = ckpt.model
        self.mean = np.asarray(ckpt.normalization["mean"])
        self.scale = np.asarray(ckpt.normalization["scale"])
        self.latent_mean = np.asarray(ckpt.latent["mean"])
        self.latent_cov = np.asarray(ckpt.latent["cov"])
        self.checkpoint = ckpt
        # which of the decoded lines make one pen-down stroke (older checkpoints: one each)
        self.lines_per_stroke: tuple[int, ...] = tuple(
            ckpt.normalization.get("lines_per_stroke", [1] * self.num_strokes)
        )

    @property
    def num_strokes(self) -> int:
        """The decoded lines (rows of `decode`); a pen-down stroke is one or several."""
        return self.net.config.num_strokes

    def sample_latent(self, rng: np.random.Generator) -> np.ndarray:
        """A centred z from the Gaussian fitted to the training encodings (not N(0, I),
        which a weakly regularised latent does not fill)."""
        return rng.multivariate_normal(np.zeros_like(self.latent_mean), self.latent_cov)

    @torch.no_grad()
    def decode(self, z: np.ndarray | None = None) -> np.ndarray:
        """(M, 6) rows (x_s, y_s, fz_s, x_e, y_e, fz_e) in m and N, for a centred z."""
        z = self.latent_mean + (0.0 if z is None else np.asarray(z))
        out = self.net.decode(torch.as_tensor(z, dtype=torch.float32)[None])[0].numpy()
        return join_lines(out * self.scale + self.mean, self.lines_per_stroke)


def join_lines(points: np.ndarray, lines_per_stroke: tuple[int, ...]) -> np.ndarray:
    """(M, 6) line points with the joints of consecutive lines of one stroke made one:
    the decoder gives a line's end and the next one's start separately, and the pen,
    which stays down there, takes their mean."""
    if sum(lines_per_stroke) != len(points):
        raise ValueError(f"lines_per_stroke {lines_per_stroke} is not {len(points)} lines")
    out = np.array(points, dtype=float)
    first = 0
    for k in lines_per_stroke:
        for i in range(first, first + k - 1):
            joint = (out[i, 3:] + out[i + 1, :3]) / 2
            out[i, 3:] = out[i + 1, :3] = joint
        first += k
    return out


class TouchGenerator(Protocol):
    """What the hierarchy and the station need of a touch model: CVAE_traj's adapter
    (`TouchModel`) and the movement-primitive baselines (`hcvae.baselines`) are all one.

    Attributes:
        name: the touch ("pen-short"); tool: what it was demonstrated with, or None;
        seq_len: samples of one decoded trajectory; length_range_m: the demonstrated
        line lengths (longer strokes are drawn as several touches); path: its file.
    """

    name: str
    tool: str | None
    seq_len: int
    length_range_m: tuple[float, float]
    path: str

    def duration(self, length_m: float) -> float: ...

    def sample_latent(self, rng: np.random.Generator, n: int) -> np.ndarray: ...

    def decode(self, end_offsets: np.ndarray, z: np.ndarray | None = None) -> np.ndarray: ...


class TouchModel:
    """Inference adapter of CVAE_traj: (end offset, z) -> offset trajectory in SI units."""

    def __init__(self, ckpt: Checkpoint):
        if ckpt.kind != "touch":
            raise CheckpointError(f"{ckpt.path}: a {ckpt.kind} checkpoint, not a touch one")
        self.name = ckpt.name
        self.net = ckpt.model
        self.scale = np.asarray(ckpt.normalization["scale"])
        self.duration_fit = ckpt.normalization["duration_fit"]
        self.length_range_m = tuple(ckpt.normalization["length_range_m"])
        # the demonstrations' own force change from start to end; checkpoints written
        # before it was recorded decode every label as it is
        self.force_change_range_n = tuple(
            ckpt.normalization.get("force_change_range_n", (-np.inf, np.inf))
        )
        self.latent_mean = np.asarray(ckpt.latent["mean"])
        self.latent_cov = np.asarray(ckpt.latent["cov"])
        self.checkpoint = ckpt
        # the tool the touch was demonstrated with; older checkpoints imply it by name
        self.tool: str | None = ckpt.tool or tool_from_name(ckpt.name)

    @property
    def seq_len(self) -> int:
        return self.net.config.seq_len

    @property
    def path(self) -> str:
        return self.checkpoint.path

    def sample_latent(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n centred z from the Gaussian fitted to the training encodings."""
        return rng.multivariate_normal(np.zeros_like(self.latent_mean), self.latent_cov, size=n)

    def duration(self, length_m: float) -> float:
        """Stroke duration [s] for a line of this length, fitted on the demonstrations."""
        a, b = self.duration_fit
        return float(max(0.2, a + b * length_m))

    @torch.no_grad()
    def decode(self, end_offsets: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """end_offsets (B, 3) of (dx, dy, dfz) -> (B, N, 3) offset trajectories (eq. 4).

        z: (B, J) centred latents (z = 0 is the training encodings' mean), or None for 0.

        Labels outside the demonstrations' range are brought into it (`shown_labels`).
        A letter's line may ask for a force change (dfz) the touch was never shown: a
        stroke's first line, say, from the touchdown force to the writing force, against
        demonstrations that end at the force they start with. The network is given dfz
        clipped to the demonstrations' range (`force_change_range_n`), and the rest is
        added as a ramp along the piece, as the chord residual adds the label: out of
        range the network's response is not learned, and it bent the pen's lines by
        millimetres (docs/DESIGN.md, "Models").
        """
        end_offsets = np.atleast_2d(np.asarray(end_offsets, dtype=float))
        b = len(end_offsets)
        z = self.latent_mean + (
            np.zeros((b, len(self.latent_mean))) if z is None else np.atleast_2d(z)
        )
        shown, shrink = self.shown_labels(end_offsets)
        label = torch.as_tensor(shown / self.scale, dtype=torch.float32)
        out = self.net.decode(torch.as_tensor(z, dtype=torch.float32), label).numpy() * self.scale
        out[..., :2] *= shrink[:, None, None]
        tau = self.net.tau.numpy()  # the chord residual's ramp
        out[..., 2] += tau[None, :] * (end_offsets[:, 2] - shown[:, 2])[:, None]
        return out

    def shown_labels(self, end_offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The labels (B, 3) the network is given for `end_offsets`, and the factor (B,)
        its motion in the plane is then scaled by: each label brought into the
        demonstrations' range, where the network's response was learned.

        - A force change past `force_change_range_n` is clipped to it (`decode` ramps the
          rest in).
        - A line shorter than the shortest demonstrated one (`length_range_m`) is given at
          that length in its own direction, and the decoded motion is scaled down to the
          line's length: the touch is drawn as its shortest demonstration made smaller.
          Below that length the network's swing is an extrapolation that differs from one
          retrain to the next, and a small letter's legibility followed it
          (docs/DESIGN.md, "Models").
        """
        shown = np.array(end_offsets, dtype=float)
        shown[:, 2] = np.clip(shown[:, 2], *self.force_change_range_n)
        length = np.linalg.norm(shown[:, :2], axis=1)
        shortest = self.length_range_m[0]
        short = length < shortest
        direction = np.where(
            (length > 1e-9)[:, None], shown[:, :2] / np.maximum(length, 1e-9)[:, None], [1.0, 0.0]
        )
        shown[short, :2] = direction[short] * shortest
        shrink = np.where(short, length / shortest, 1.0)
        return shown, shrink


def swing_by_length(touch, trajectories: np.ndarray, parts: int = 3) -> list[dict]:
    """Whether a touch generator draws its demonstrations' back-and-forth swing, from
    the shortest demonstrations to the longest.

    The demonstrations (R, N, 3), offset as `touch_demos` gives them, are sorted by
    length and cut into `parts`; each part's end labels, turned into the held-out
    directions (half of 20 deg past their own), are decoded with z at the training
    mean (as a stroke is drawn by default), and the parts' mean `swing_amplitude`s
    [m] are compared: ``ratio`` is drawn / demonstrated. The held-out figures cannot
    tell this: a network that draws every stroke with the swing of a middling one is
    off by a fraction of a millimetre in RMSE, and its small letters' marks are
    narrower than the demonstrations' would make them."""
    trajectories = np.asarray(trajectories)
    lengths = np.linalg.norm(trajectories[:, -1, :2], axis=1)
    out = []
    for part in np.array_split(np.argsort(lengths), parts):
        demos = trajectories[part]
        labels = rotate_xy(demos, np.deg2rad(10.0))[:, -1]
        drawn = touch.decode(labels)
        demonstrated = float(np.mean([swing_amplitude(t) for t in demos]))
        swing = float(np.mean([swing_amplitude(t) for t in drawn]))
        out.append(
            {
                "lengths_m": [float(lengths[part].min()), float(lengths[part].max())],
                "demonstrations": len(part),
                "demonstrated_swing_m": demonstrated,
                "drawn_swing_m": swing,
                "ratio": swing / demonstrated,
            }
        )
    return out
