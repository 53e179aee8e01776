"""The hierarchy's decoding (Sec. II-B, Fig. 5): line points and latents in, strokes out.

The chain, for one letter's (M, 6) line points and one touch:
1. the VAE_point decoder, with z_point (0 unless seeded), gives each stroke's start and end
   point with force (`hcvae.adapters.StrokeOrderModel.decode`);
2. the end point is offset by the start: x^end' = x^end - x^start;
3. the CVAE_traj decoder, given x^end' and z_traj, gives the offset trajectory;
4. the start is added back (`hierarchical_decode`, steps 2-4).

Any letter model combines with any touch model. A stroke longer than the touch model's
demonstrations is drawn as several touches end to end ("the repetition of this motion
makes one long line", Sec. II), because a CVAE cannot extrapolate to lengths it has never
seen, and stretching a touch changes its size and frequency (Sec. II-C).

The seed's one map to both levels' latents (`latents_for_seed`, `touch_latents`) is here,
so the library's front door (`hcvae.generate`), the plan and the touch level's Drake
system all draw the same latents for a seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hcvae.adapters import StrokeOrderModel, TouchGenerator
from hcvae.strokes import END_XY, START_XY


@dataclass
class Stroke:
    """One generated stroke, in drawing order.

    Attributes:
        t: (N,) times [s] from the stroke's first contact.
        xyf: (N, 3) rows (x [m], y [m], fz [N]), pressing force positive.
        via: (K + 1, 3) the stroke's VAE_point via points (x, y, fz), start to end: the K
            lines it is drawn along (K = 1 for a straight stroke).
        line: (N,) for each sample, the line (row of the letter's (M, 6) points) it draws.
        pieces: how many touches make up the stroke.
    """

    t: np.ndarray
    xyf: np.ndarray
    via: np.ndarray
    line: np.ndarray
    pieces: int = 1

    @property
    def start(self) -> np.ndarray:
        """The VAE_point start point (x, y, fz)."""
        return self.via[0]

    @property
    def end(self) -> np.ndarray:
        """The VAE_point end point (x, y, fz)."""
        return self.via[-1]


def join_force(traj: np.ndarray, *, first: bool, last: bool, edge: float = 0.1) -> np.ndarray:
    """Removes a touch's force ramp at the ends where it joins another touch of the same
    stroke: there the tool stays down, so the demonstrations' pen-down and pen-up ramps
    would be a dip to the contact threshold. Within the first/last `edge` of the samples,
    the force is held at least at the level it has once the ramp is over."""
    if first and last:
        return traj
    traj = traj.copy()
    n = len(traj)
    m = max(1, int(edge * n))
    if not first:
        traj[:m, 2] = np.maximum(traj[:m, 2], traj[m, 2])
    if not last:
        traj[-m:, 2] = np.maximum(traj[-m:, 2], traj[-m - 1, 2])
    return traj


@dataclass(frozen=True)
class Latents:
    """The latents of one hierarchical decode, centred (z = 0 is the training encodings'
    mean).

    Attributes:
        z_point: (J_point,) for VAE_point, or None for z = 0.
        z_traj: (K, J_traj) for CVAE_traj, one row per touch piece, or None for z = 0.
    """

    z_point: np.ndarray | None = None
    z_traj: np.ndarray | None = None


def latents_for_seed(
    seed: int | None,
    *,
    letter: StrokeOrderModel | None = None,
    touch: TouchGenerator | None = None,
    num_pieces: int = 0,
    index: int = 0,
) -> Latents:
    """The one map from a seed to the latents of both levels.

    z_point is drawn from the stream ``[seed, 0]`` and the pieces' z_traj from the
    stream ``[seed, 1]``, each from the Gaussian fitted to its model's training
    encodings. The streams are independent, so the stroke order's latent can be drawn
    before the number of touch pieces is known (it depends on the decoded points; see
    `stroke_pieces`), by the caller that knows it. A seed of None gives z = 0.

    Args:
        letter: the stroke-order model whose z_point to draw (None: not drawn).
        touch: the touch model whose z_traj to draw (None: not drawn).
        num_pieces: how many touch pieces to draw z_traj for.
        index: the character's position in a text: the k-th character's z_point comes
            from the stream ``[seed, 0, k]`` (the first's from ``[seed, 0]``, a single
            letter's), so that repeated characters of a text differ as handwriting does.
    """
    if seed is None:
        return Latents()
    z_point = z_traj = None
    if letter is not None:
        stream = [seed, 0] if index == 0 else [seed, 0, index]
        z_point = letter.sample_latent(np.random.default_rng(stream))
    if touch is not None:
        z_traj = touch.sample_latent(np.random.default_rng([seed, 1]), num_pieces)
    return Latents(z_point=z_point, z_traj=z_traj)


def stroke_pieces(points: np.ndarray, touch: TouchGenerator) -> list[int]:
    """How many touches end to end draw each stroke of (M, 6) points: a stroke longer
    than the touch's longest demonstration is split into equal pieces that are not."""
    hi = touch.length_range_m[1]
    lengths = np.linalg.norm(points[:, END_XY] - points[:, START_XY], axis=1)
    return [max(1, math.ceil(float(length) / (hi * 1.02))) for length in lengths]


def touch_latents(seed: int | None, touch: TouchGenerator, points: np.ndarray):
    """The (pieces, J) z_traj that `seed` gives `touch` on the (M, 6) line `points`, one
    row per touch piece (`stroke_pieces`); None for z = 0."""
    pieces = sum(stroke_pieces(np.asarray(points, dtype=float).reshape(-1, 6), touch))
    return latents_for_seed(seed, touch=touch, num_pieces=pieces).z_traj


def _strokes_of(lines_per_stroke: tuple[int, ...] | None, num_lines: int) -> list[range]:
    lines = (1,) * num_lines if lines_per_stroke is None else tuple(lines_per_stroke)
    if sum(lines) != num_lines:
        raise ValueError(f"lines_per_stroke {lines} is not {num_lines} lines")
    bounds = np.r_[0, np.cumsum(lines)]
    return [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def hierarchical_decode(
    points: np.ndarray,
    touch: TouchGenerator,
    *,
    z_traj: np.ndarray | None = None,
    lines_per_stroke: tuple[int, ...] | None = None,
) -> list[Stroke]:
    """Steps 2-4 of the chain for (M, 6) line points: one batched CVAE_traj decode.

    Each line is drawn with the touch (as several pieces when it is longer than the
    touch's demonstrations); the lines of one pen-down stroke follow each other with the
    tool kept down.

    Args:
        z_traj: (sum of `stroke_pieces`, J) centred latents, one per piece in drawing
            order, or None for z = 0.
        lines_per_stroke: how many consecutive lines make each pen-down stroke
            (`StrokeOrderModel.lines_per_stroke`); None: each line is a stroke.
    """
    pieces_per_line, starts, offsets = stroke_pieces(points, touch), [], []
    for p, k in zip(points, pieces_per_line, strict=True):
        start, end = p[:3], p[3:]
        for i in range(k):
            a = start + (end - start) * i / k
            b = start + (end - start) * (i + 1) / k
            starts.append(a)
            offsets.append(b - a)  # step 2: x^end' = x^end - x^start
    if z_traj is not None and np.shape(z_traj)[0] != len(offsets):
        raise ValueError(f"z_traj has {np.shape(z_traj)[0]} rows for {len(offsets)} touch pieces")
    trajs = touch.decode(np.asarray(offsets), z_traj)
    # eq. (4)'s trajectories start at 0: the decoder's first sample is 0 up to its error,
    # which is larger on lines shorter than it was shown (a curve's); it is faded out
    # along the piece so that the piece starts where its line does
    fade = np.linspace(1.0, 0.0, trajs.shape[1])[None, :, None]
    trajs[..., :2] -= fade * trajs[:, :1, :2]
    trajs = trajs + np.asarray(starts)[:, None]  # steps 3-4
    first_piece = np.r_[0, np.cumsum(pieces_per_line)]
    line_of_piece = np.repeat(np.arange(len(points)), pieces_per_line)
    strokes = []
    n = touch.seq_len
    for rows in _strokes_of(lines_per_stroke, len(points)):
        a, b = first_piece[rows.start], first_piece[rows.stop]
        parts, times, lines, t0 = [], [], [], 0.0
        for j in range(a, b):
            traj = join_force(trajs[j], first=j == a, last=j == b - 1)
            dur = touch.duration(float(np.linalg.norm(offsets[j][:2])))
            t = t0 + np.linspace(0.0, dur, n)
            if j > a:  # the pieces share their joint sample
                traj, t = traj[1:], t[1:]
            parts.append(traj)
            times.append(t)
            lines.append(np.full(len(t), line_of_piece[j]))
            t0 = float(t[-1])
        strokes.append(
            Stroke(
                t=np.concatenate(times),
                xyf=np.concatenate(parts),
                via=np.r_[points[rows.start, :3][None], points[list(rows), 3:]],
                line=np.concatenate(lines),
                pieces=int(b - a),
            )
        )
    return strokes


def touch_force_rise(touch: TouchGenerator) -> float:
    """How much a touch's force rises above the force at its line's ends, on average
    over the middle half of a line [N]: its demonstrations start at the touchdown
    force and press harder along the line. Decoded at z = 0 on a line of the middle of
    its demonstrated lengths, with no force change."""
    length = float(np.mean(touch.length_range_m))
    force = touch.decode(np.array([[length, 0.0, 0.0]]))[0, :, 2]
    n = len(force)
    return float(np.mean(force[n // 4 : n - n // 4]))


# A drawing's line ends are pressed with at least this [N], so that the touch's force
# stays on the surface where it asks for little more than its own rise
MIN_END_FORCE_N = 0.05


def line_end_force(touch: TouchGenerator, force_n: float) -> float:
    """The force at a drawing's line ends that makes `touch` press with `force_n` along
    its lines (`touch_force_rise` taken off; at least `MIN_END_FORCE_N`)."""
    return max(MIN_END_FORCE_N, force_n - touch_force_rise(touch))
