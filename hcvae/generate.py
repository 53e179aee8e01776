"""The library's front door: a letter, a text or a drawing written with a touch, decoded
through the hierarchy (`hcvae.decode`) from the models by name.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from hcvae.decode import (
    Stroke,
    hierarchical_decode,
    latents_for_seed,
    line_end_force,
    touch_latents,
)
from hcvae.registry import stroke_order_model, text_models, touch_model
from hcvae.text import place, place_text


@dataclass
class GeneratedLetter:
    char: str
    touch: str
    strokes: list[Stroke]
    points: np.ndarray  # (M, 6) VAE_point output
    seed: int | None = None
    meta: dict = field(default_factory=dict)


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
    z_traj = touch_latents(seed, tm, points)
    strokes = hierarchical_decode(
        points, tm, z_traj=z_traj, lines_per_stroke=letter.lines_per_stroke
    )
    return GeneratedLetter(char=char, touch=tm.name, strokes=strokes, points=points, seed=seed)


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
    z_traj = touch_latents(seed, tm, points)
    strokes = hierarchical_decode(points, tm, z_traj=z_traj, lines_per_stroke=tuple(lines))
    return GeneratedText(text, tm.name, placements, points, strokes, glyphs, seed)


def generate_drawing(
    drawing,
    touch: str,
    seed: int | None = None,
    *,
    force_n: float | None = None,
    model_dir: str | os.PathLike | None = None,
    touch_method: str = "cvae",
) -> GeneratedText:
    """Writes a fitted `hcvae.drawing.Drawing` with touch `touch`: its lines, pressed
    with `force_n` along them (None: the touch's tool's `drawing_force_n`;
    `line_end_force`), drawn in one batched decode as the station does; each stroke's
    ``glyphs`` entry is its path's index in `Drawing.names`.

    Raises:
        UnknownModelError: the touch has no model (the message lists them).
        ValueError: the touch records no tool and no force is given.
    """
    from hcvae.tool import tool_spec

    tm = touch_model(touch, model_dir, touch_method)
    if force_n is None:
        if tm.tool is None:
            raise ValueError(f"touch {tm.name!r} records no tool: give the force (--force-n)")
        force_n = tool_spec(tm.tool).drawing_force_n
    points = drawing.stroke_points(line_end_force(tm, force_n))
    z_traj = touch_latents(seed, tm, points)
    strokes = hierarchical_decode(
        points, tm, z_traj=z_traj, lines_per_stroke=drawing.lines_per_stroke
    )
    name = os.path.basename(drawing.source)
    return GeneratedText(name, tm.name, [], points, strokes, list(drawing.path_of_stroke), seed)
