"""Text: characters laid out left to right in lines that fit the work piece.

Each character is written by its own stroke-order model (`hcvae.adapters`), scaled to
the letter height asked for and placed in a line; a space is a gap; lines break between
words (a word too long for a line breaks between its characters). The layout is in the
work piece's frame, centred on its origin. Where no size is asked for, the largest that
fits with every word whole is taken (at most `DEFAULT_SIZE_M`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hcvae.strokes import END_XY, START_XY

# proportions of the letter height
LETTER_GAP = 0.3  # between two characters of a word
SPACE = 0.6  # a space, in place of a letter gap
LINE_PITCH = 1.5  # from one line's baseline to the next


class TextError(ValueError):
    """A text that cannot be written: empty, or too big for the work piece."""


@dataclass(frozen=True)
class Placement:
    """Where one character goes: its stroke points are `scale * p + offset` (p centred on
    the character's own box, as the stroke-order model decodes it).

    Attributes:
        index: the character's position in the text (the log's ``glyph`` column).
        char: the character.
        scale: the model's size to the size asked for.
        offset: (2,) the centre of the character's box in the work-piece frame [m].
    """

    index: int
    char: str
    scale: float
    offset: np.ndarray


def _shown(text: str, limit: int = 40) -> str:
    """A user's text as a message quotes it: cut to `limit` characters."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def _lines(text: str) -> list[list[tuple[int, str]] | None]:
    """The text's words as (index, char) runs, in order; None where a newline starts a
    new line."""
    words, word = [], []
    for i, c in enumerate(text):
        if c.isspace():
            if word:
                words.append(word)
            word = []
            if c == "\n":
                words.append(None)
        else:
            word.append((i, c))
    if word:
        words.append(word)
    return words


DEFAULT_SIZE_M = 0.04  # a text's letter height when none is asked for, if it fits
MIN_SIZE_M = 0.008  # smaller letters would be lost in a touch's own motion


def layout(
    text: str,
    boxes: dict[str, tuple[float, float]],
    *,
    size_m: float | None,
    half_extent_m: np.ndarray,
) -> list[Placement]:
    """Lays `text` out on a work piece of half-size `half_extent_m` (x, y), in lines.

    Args:
        boxes: each character's decoded (width, height) [m] at its model's own size.
        size_m: the letter height; None takes `DEFAULT_SIZE_M`, or the largest height
            that fits where that does not (but not under `MIN_SIZE_M`).

    Raises:
        TextError: an empty text, or one that does not fit at `size_m` (the message gives
            the largest size that fits).
    """
    if not text.strip():
        raise TextError("the text is empty")
    if size_m is None:
        fits = largest_size(text, boxes, half_extent_m)
        if fits < MIN_SIZE_M:
            raise TextError(
                f"the text {_shown(text)} fits the work piece only in letters up to "
                f"{np.floor(fits * 1e4) / 10:g} mm high, under the {MIN_SIZE_M * 1e3:g} mm "
                "a touch can write"
            )
        size_m = min(DEFAULT_SIZE_M, fits)
    placements = _try_layout(text, boxes, size_m, np.asarray(half_extent_m, dtype=float))
    if placements is None:
        fits = largest_size(text, boxes, half_extent_m)
        raise TextError(
            f"the text {_shown(text)} does not fit the work piece at {size_m * 1e3:g} mm letter "
            f"height; it fits at up to {np.floor(fits * 1e4) / 10:g} mm (--size-mm)"
        )
    return placements


def place_text(
    text: str, letters: dict, *, size_m: float | None, half_extent_m: np.ndarray
) -> list:
    """Where each character of `text` goes (`layout`), each scaled by the box of its
    model's z = 0 decode; `letters` as `hcvae.registry.text_models` gives them.

    Raises:
        TextError: an empty text, or one that does not fit at this size.
    """
    boxes = {c: box_of(m.decode()) for c, m in letters.items()}
    return layout(text, boxes, size_m=size_m, half_extent_m=half_extent_m)


def largest_size(text: str, boxes: dict, half_extent_m: np.ndarray) -> float:
    """The largest letter height [m] at which `text` fits with its words whole, or,
    where no size lets them, with the longest broken (bisection over the size)."""
    half = np.asarray(half_extent_m, dtype=float)
    for whole in (True, False):
        lo, hi = 0.0, float(2 * half.max())
        for _ in range(40):
            mid = (lo + hi) / 2
            if _try_layout(text, boxes, mid, half, whole_words=whole) is None:
                hi = mid
            else:
                lo = mid
        if lo >= MIN_SIZE_M:
            return lo
    return lo


def _try_layout(text, boxes, size_m, half, whole_words: bool = False) -> list[Placement] | None:
    if size_m <= 0:
        return None
    width = {c: boxes[c][0] * size_m / boxes[c][1] for c in set(text) if not c.isspace()}
    gap, space = LETTER_GAP * size_m, SPACE * size_m

    def row_width(row):  # row: (index, char, starts_a_word) items
        if not row:
            return 0.0
        joins = sum(space if new else gap for _, _, new in row[1:])
        return sum(width[c] for _, c, _ in row) + joins

    rows: list[list[tuple[int, str, bool]]] = [[]]
    words = _lines(text)
    while words and words[-1] is None:  # newlines after the last word add no line
        words.pop()
    for k, word in enumerate(words):
        if word is None:  # a newline: the next word starts a line (two: a blank line)
            if any(w is not None for w in words[:k]):  # none before the first word
                rows.append([])
            continue
        items = [(i, c, k == 0) for k, (i, c) in enumerate(word)]
        if rows[-1] and row_width(rows[-1] + items) > 2 * half[0]:
            rows.append([])  # the word starts the next line
        if whole_words and row_width(items) > 2 * half[0]:
            return None
        for item in items:  # a word longer than a line breaks between its letters
            if rows[-1] and row_width(rows[-1] + [item]) > 2 * half[0]:
                rows.append([])
            if row_width([item]) > 2 * half[0]:
                return None
            rows[-1].append(item if rows[-1] else (item[0], item[1], True))
    height = size_m * (1 + LINE_PITCH * (len(rows) - 1))
    if height > 2 * half[1]:
        return None
    out = []
    for k, row in enumerate(rows):
        y = height / 2 - size_m / 2 - k * LINE_PITCH * size_m
        x = -row_width(row) / 2  # each line centred
        for j, (i, c, new) in enumerate(row):
            if j:
                x += space if new else gap
            out.append(Placement(i, c, size_m / boxes[c][1], np.array([x + width[c] / 2, y])))
            x += width[c]
    return out


def box_of(points: np.ndarray) -> tuple[float, float]:
    """(width, height) [m] of (M, 6) stroke points: what `layout` scales a character by."""
    xy = np.asarray(points, dtype=float).reshape(-1, 2, 3)[..., :2].reshape(-1, 2)
    return max(float(np.ptp(xy[:, 0])), 1e-3), max(float(np.ptp(xy[:, 1])), 1e-3)


def place(points: np.ndarray, placement: Placement) -> np.ndarray:
    """(M, 6) stroke points of a character moved to its placement (forces unchanged)."""
    out = np.array(points, dtype=float)
    for cols in (START_XY, END_XY):
        out[:, cols] = placement.scale * out[:, cols] + placement.offset
    return out
