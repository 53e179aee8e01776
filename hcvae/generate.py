"""Hierarchical generation (Sec. II-B, Fig. 5) and the robot command.

The chain, for one letter and one touch:
1. the VAE_point decoder, with z_point (0 unless seeded), gives each stroke's start and end
   point with force;
2. the end point is offset by the start: x^end' = x^end - x^start;
3. the CVAE_traj decoder, given x^end' and z_traj, gives the offset trajectory;
4. the start is added back.

Any letter model combines with any touch model. A stroke longer than the touch model's
demonstrations is drawn as several touches end to end ("the repetition of this motion
makes one long line", Sec. II), because a CVAE cannot extrapolate to lengths it has never
seen, and stretching a touch changes its size and frequency (Sec. II-C).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Protocol

import numpy as np
import torch
from scipy.interpolate import CubicSpline

from hcvae.checkpoint import Checkpoint, CheckpointError, load_checkpoint
from hcvae.preprocess import rotate_xy, swing_amplitude
from hcvae.strokes import END_XY, START_XY
from hcvae.tool import TOUCH_METHODS, tool_from_name

PRETRAINED_DIR = Path(__file__).parent / "pretrained"
TOUCH_ALIASES = {"short": "pen-short", "long": "pen-long"}


class UnknownModelError(ValueError):
    """A letter or touch with no model. The message lists the available ones."""


# ----------------------------------------------------------------------------- adapters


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
        range the network's response is not learned, and it bent the pen's lines 4-6 mm
        across on a force change of 0.7 N (docs/DESIGN.md, "Force changes no touch was
        shown").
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
          retrain to the next, and a small letter's legibility followed it (the figures:
          docs/DESIGN.md, "Lines shorter than any demonstration").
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


def model_dirs(model_dir: str | os.PathLike | None = None) -> tuple[Path, ...]:
    """Where models are looked for, in order: `model_dir` (a user's), then the shipped ones.

    A user's folder may hold only some models, e.g. their own touch: the letters then come
    from the shipped set, and the reverse."""
    dirs = [Path(model_dir).resolve()] if model_dir is not None else []
    if PRETRAINED_DIR.resolve() not in [d.resolve() for d in dirs]:
        dirs.append(PRETRAINED_DIR)
    return tuple(dirs)


def _find(prefix: str, name: str, model_dir) -> Path | None:
    """The first ``<prefix><name>.pt`` in `model_dirs`; a baseline (a name with a
    ".<method>" suffix) may also sit in a folder's ``baselines/``, where the shipped ones
    are."""
    for folder in model_dirs(model_dir):
        for where in (folder, folder / "baselines") if "." in name else (folder,):
            path = where / f"{prefix}{name}.pt"
            if path.is_file():
                return path
    return None


def _names(prefix: str, model_dir) -> list[str]:
    names = {
        p.stem.removeprefix(prefix) for d in model_dirs(model_dir) for p in d.glob(f"{prefix}*.pt")
    }
    return sorted(names, key=lambda n: (n[:1].isdigit(), n))  # letters, then digits


def available_letters(model_dir: str | os.PathLike | None = None) -> list[str]:
    """The letters with a model in `model_dir` or among the shipped ones."""
    return _names("point_", model_dir)


def available_touches(model_dir: str | os.PathLike | None = None) -> list[str]:
    """The touches with a model in `model_dir` or among the shipped ones."""
    return _names("touch_", model_dir)


def resolve_touch(touch: str) -> str:
    return TOUCH_ALIASES.get(touch, touch)


@lru_cache(maxsize=64)
def _load_cached(path: str, mtime: float) -> Checkpoint:
    return load_checkpoint(path)


def _load(path: Path) -> Checkpoint:
    return _load_cached(str(path), path.stat().st_mtime)


def _searched(model_dir) -> str:
    return "" if model_dir is None else f" in {model_dir} or the shipped models"


def stroke_order_model(char: str, model_dir: str | os.PathLike | None = None) -> StrokeOrderModel:
    """The stroke-order model of `char`, from `model_dir` first, then the shipped ones."""
    path = _find("point_", char, model_dir)
    if path is None:
        raise UnknownModelError(
            f"no stroke-order model for character {char!r}{_searched(model_dir)}; glyphs "
            "available: " + (" ".join(available_letters(model_dir)) or "none")
        )
    return StrokeOrderModel(_load(path))


def touch_model(
    touch: str, model_dir: str | os.PathLike | None = None, method: str = "cvae"
) -> TouchGenerator:
    """The touch model `touch` (or its alias), from `model_dir` first, then the shipped ones.

    Args:
        method: "cvae" (CVAE_traj, ``touch_<name>.pt``) or a movement-primitive baseline,
            "promp" or "dmp" (``touch_<name>.<method>.pt``, `hcvae.baselines`); all of
            them are `TouchGenerator`s.
    """
    from hcvae.baselines import load_baseline

    if method not in TOUCH_METHODS:
        raise ValueError(f"unknown touch method {method!r}; available: {', '.join(TOUCH_METHODS)}")
    name = resolve_touch(touch)
    suffix = "" if method == "cvae" else f".{method}"
    path = _find("touch_", name + suffix, model_dir)
    if path is None:
        names = [
            n
            for n in available_touches(model_dir)
            if method == "cvae" or _find("touch_", n + suffix, model_dir) is not None
        ]
        aliases = [f"{a} (= {n})" for a, n in TOUCH_ALIASES.items() if n in names]
        what = "touch model" if method == "cvae" else f"{method} touch"
        raise UnknownModelError(
            f"no {what} {touch!r}{_searched(model_dir)}; available: "
            + (", ".join(names + aliases) or "none")
            + ("" if method == "cvae" else f" (fit one with hcvae-train --method {method})")
        )
    if method != "cvae":
        return load_baseline(path)
    return TouchModel(_load(path))


# ----------------------------------------------------------------------------- generation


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


@dataclass
class GeneratedLetter:
    char: str
    touch: str
    strokes: list[Stroke]
    points: np.ndarray  # (M, 6) VAE_point output
    seed: int | None = None
    meta: dict = field(default_factory=dict)


def _join_force(traj: np.ndarray, *, first: bool, last: bool, edge: float = 0.1) -> np.ndarray:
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
            traj = _join_force(trajs[j], first=j == a, last=j == b - 1)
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


def generate_letter(
    char: str,
    touch: str,
    seed: int | None = None,
    *,
    model_dir: str | os.PathLike | None = None,
    touch_dir: str | os.PathLike | None = None,
    touch_method: str = "cvae",
) -> GeneratedLetter:
    """Writes letter `char` with touch `touch` (e.g. "pen-short", or "short").

    Args:
        seed: None decodes z_point = 0 and z_traj = 0; a seed samples both
            (`latents_for_seed`), reproducibly and as the simulated station does.
        model_dir: folder of ``point_<char>.pt``, searched before the shipped models.
        touch_dir: folder of ``touch_<name>.pt`` (default: `model_dir`), searched before
            the shipped models.
        touch_method: "cvae" (CVAE_traj) or a baseline, "promp" or "dmp".

    Raises:
        UnknownModelError: no model for the letter or touch; the message lists them.
    """
    letter = stroke_order_model(char, model_dir)
    tm = touch_model(touch, touch_dir or model_dir, touch_method)
    points = letter.decode(latents_for_seed(seed, letter=letter).z_point)  # step 1
    z_traj = latents_for_seed(seed, touch=tm, num_pieces=sum(stroke_pieces(points, tm))).z_traj
    strokes = hierarchical_decode(
        points, tm, z_traj=z_traj, lines_per_stroke=letter.lines_per_stroke
    )
    return GeneratedLetter(char=char, touch=tm.name, strokes=strokes, points=points, seed=seed)


def text_models(text: str, model_dir: str | os.PathLike | None = None) -> dict:
    """The stroke-order model of each character of `text` (spaces aside), by character.

    Raises:
        UnknownModelError: a character has no model (the message lists the glyphs).
    """
    chars = dict.fromkeys(c for c in text if not c.isspace())
    return {c: stroke_order_model(c, model_dir) for c in chars}


def place_text(
    text: str, letters: dict, *, size_m: float | None, half_extent_m: np.ndarray
) -> list:
    """Where each character of `text` goes (`hcvae.text.layout`), each scaled by the box
    of its model's z = 0 decode; `letters` as `text_models` gives them.

    Raises:
        TextError: an empty text, or one that does not fit at this size.
    """
    from hcvae.text import box_of, layout

    boxes = {c: box_of(m.decode()) for c, m in letters.items()}
    return layout(text, boxes, size_m=size_m, half_extent_m=half_extent_m)


@dataclass
class GeneratedText:
    """A text written with one touch: its characters' line points placed on the work
    piece, and the strokes drawn (each with the character it belongs to)."""

    text: str
    touch: str
    placements: list  # hcvae.text.Placement, one per character written
    points: np.ndarray  # (M, 6) every character's lines, placed, in order
    strokes: list[Stroke]
    glyphs: list[int]  # for each stroke, its character's index in the text
    seed: int | None = None


def generate_text(
    text: str,
    touch: str,
    seed: int | None = None,
    *,
    size_m: float | None,
    half_extent_m: np.ndarray,
    model_dir: str | os.PathLike | None = None,
    touch_method: str = "cvae",
) -> GeneratedText:
    """Writes `text` with touch `touch`: each character by its stroke-order model, scaled
    to `size_m` high (None: `hcvae.text.layout`'s default) and laid out in lines within
    `half_extent_m` (`hcvae.text.layout`),
    then every line of the text drawn with the touch in one batched decode, as the
    station does.

    Raises:
        UnknownModelError: a character or the touch has no model (the message lists them).
        TextError: an empty text, or one that does not fit at this size.
    """
    from hcvae.text import place

    letters = text_models(text, model_dir)
    tm = touch_model(touch, model_dir, touch_method)
    placements = place_text(text, letters, size_m=size_m, half_extent_m=half_extent_m)
    points, lines, glyphs = [], [], []
    for p in placements:
        m = letters[p.char]
        z = latents_for_seed(seed, letter=m, index=p.index).z_point
        points.append(place(m.decode(z), p))
        lines.extend(m.lines_per_stroke)
        glyphs.extend([p.index] * len(m.lines_per_stroke))
    points = np.concatenate(points)
    z_traj = latents_for_seed(seed, touch=tm, num_pieces=sum(stroke_pieces(points, tm))).z_traj
    strokes = hierarchical_decode(points, tm, z_traj=z_traj, lines_per_stroke=tuple(lines))
    return GeneratedText(text, tm.name, placements, points, strokes, glyphs, seed)


# ----------------------------------------------------------------------------- robot command


@dataclass
class RobotCommand:
    """A continuous command at period `dt`, the paper's channels (x, y, fz, vx, vy) plus
    the pen height z and its velocity, accelerations for feed-forward, and bookkeeping.

    Attributes:
        t: (T,) times [s].
        position: (T, 3) x, y, z [m] in the work-surface frame (surface at z = 0).
        velocity: (T, 3) [m/s].
        acceleration: (T, 3) [m/s^2].
        force: (T,) fz reference [N], pressing positive.
        stroke: (T,) index of the line being drawn (a row of the letters' (M, 6) points,
            counted over the whole text), -1 while the pen is up.
        glyph: (T,) index of the character being drawn (from lowering onto its first
            stroke to lifting off its last), -1 between characters.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray
    stroke: np.ndarray
    dt: float
    glyph: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def paper_channels(self) -> np.ndarray:
        """(T, 5): x, y, fz, vx, vy, the commands of Sec. III-E."""
        return np.c_[self.position[:, :2], self.force, self.velocity[:, :2]]


def _quintic(p0: np.ndarray, p1: np.ndarray, duration: float, dt: float):
    """Rest-to-rest minimum-jerk move sampled at dt (excluding t = 0)."""
    n = max(1, int(round(duration / dt)))
    s = np.arange(1, n + 1) / n
    T = n * dt
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    acc = (60 * s - 180 * s**2 + 120 * s**3) / T**2
    d = (p1 - p0)[None]
    return p0 + pos[:, None] * d, vel[:, None] * d, acc[:, None] * d


def to_robot_command(
    strokes: list[Stroke],
    *,
    dt: float = 1e-3,
    lift_m: float = 0.005,
    travel_speed: float = 0.08,
    lower_s: float = 0.25,
    settle_s: float = 0.3,
    press_s: float = 0.3,
    approach_m: float = 1e-3,
    approach_s: float = 0.0,
    glyphs: list[int] | None = None,
) -> RobotCommand:
    """Joins strokes into one continuous command at `dt` (the paper's 1 ms).

    Each stroke is interpolated with a clamped cubic spline (zero velocity at its ends, as
    a tool at rest on the surface); between strokes the tool lifts by `lift_m`, moves at
    `travel_speed` with a minimum-jerk profile, and lowers, the force reference ramping
    along. The command starts hovering above the first stroke for `settle_s`.

    Before moving along a stroke, the tool presses at its start for `press_s` with the
    force the touch reaches after its pen-down ramp, and that ramp (the demonstrator's
    hand putting the pen down in ~60 ms) is replaced by the press: an impedance-controlled
    arm settles a force in ~0.1 s, not 60 ms. The press counts as part of the stroke.

    With `approach_s` > 0 the tool lowers to `approach_m` above the surface in `lower_s`
    and then onto it in `approach_s`, so that it lands slowly where the surface is not
    where the model says (`drake_systems.scenario.Scenario.surface_following`).

    Args:
        glyphs: for each stroke, the index of the character it belongs to (None: all 0).
    """
    if not strokes:
        raise ValueError("no strokes to command")
    glyphs = [0] * len(strokes) if glyphs is None else list(glyphs)
    if len(glyphs) != len(strokes):
        raise ValueError(f"{len(glyphs)} glyph indices for {len(strokes)} strokes")
    ps, vs, as_, fs, ks, gs = [], [], [], [], [], []
    glyph_now = -1  # hovering before the first character

    def push(p, v, a, f, k):
        ps.append(p)
        vs.append(v)
        as_.append(a)
        fs.append(f)
        ks.append(np.broadcast_to(k, len(p)))
        gs.append(np.full(len(p), glyph_now))

    first = np.r_[strokes[0].xyf[0, :2], lift_m]
    n0 = max(1, int(round(settle_s / dt)))
    push(np.tile(first, (n0, 1)), np.zeros((n0, 3)), np.zeros((n0, 3)), np.zeros(n0), -1)
    here = first
    for k, s in enumerate(strokes):
        start = np.r_[s.xyf[0, :2], lift_m]
        dist = float(np.linalg.norm(start[:2] - here[:2]))
        if k and glyphs[k] != glyphs[k - 1]:
            glyph_now = -1  # travelling from one character to the next
        if dist > 1e-6:
            p, v, a = _quintic(here, start, max(0.2, 1.5 * dist / travel_speed), dt)
            push(p, v, a, np.zeros(len(p)), -1)
        glyph_now = glyphs[k]
        line = s.line
        on_surface = np.r_[s.xyf[0, :2], 0.0]
        samples = _join_force(s.xyf[: len(s.xyf) // s.pieces], first=False, last=True)
        shaped = np.concatenate((samples, s.xyf[len(samples) :]))
        f_press = max(float(shaped[0, 2]), 0.0)
        if approach_s > 0:
            # down to approach_m above the surface, then slowly onto it, the force
            # reference ramping along the approach
            above = np.r_[s.xyf[0, :2], min(approach_m, lift_m / 2)]
            p, v, a = _quintic(start, above, lower_s, dt)
            push(p, v, a, np.zeros(len(p)), -1)
            p, v, a = _quintic(above, on_surface, approach_s, dt)
            ramp = np.arange(1, len(p) + 1) / len(p)
        else:
            p, v, a = _quintic(start, on_surface, lower_s, dt)
            ramp = np.clip(2 * np.arange(1, len(p) + 1) / len(p) - 1, 0, 1)  # second half
        push(p, v, a, ramp * f_press, -1)
        n_press = int(round(press_s / dt))
        if n_press:
            still = np.zeros((n_press, 3))
            push(
                np.tile(on_surface, (n_press, 1)), still, still, np.full(n_press, f_press), line[0]
            )
        # the stroke: a clamped cubic spline through the decoder's samples
        spline = CubicSpline(s.t, shaped, bc_type="clamped")
        n = max(1, int(round(s.t[-1] / dt)))
        tt = np.arange(1, n + 1) * (s.t[-1] / n)
        xyf, dxyf, ddxyf = spline(tt), spline(tt, 1), spline(tt, 2)
        zeros = np.zeros((n, 1))
        # each sample draws the line of the decoder's sample nearest in time
        nearest = np.minimum(np.searchsorted(s.t, tt), len(s.t) - 1)
        push(
            np.c_[xyf[:, :2], zeros],
            np.c_[dxyf[:, :2], zeros],
            np.c_[ddxyf[:, :2], zeros],
            np.maximum(xyf[:, 2], 0.0),
            line[nearest],
        )
        end = np.r_[xyf[-1, :2], 0.0]
        up = np.r_[xyf[-1, :2], lift_m]
        p, v, a = _quintic(end, up, lower_s, dt)
        ramp = np.clip(1 - 2 * np.arange(1, len(p) + 1) / len(p), 0, 1)  # first half
        push(p, v, a, ramp * max(xyf[-1, 2], 0.0), -1)
        here = up
    position = np.concatenate(ps)
    t = np.arange(len(position)) * dt
    return RobotCommand(
        t=t,
        position=position,
        velocity=np.concatenate(vs),
        acceleration=np.concatenate(as_),
        force=np.concatenate(fs),
        stroke=np.concatenate(ks).astype(int),
        dt=dt,
        glyph=np.concatenate(gs).astype(int),
    )
