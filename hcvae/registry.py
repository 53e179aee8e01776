"""Where the models are: the shipped checkpoints and a user's folder searched before
them, by name (a letter's ``point_<char>.pt``, a touch's ``touch_<name>.pt`` or a
baseline's ``touch_<name>.<method>.pt``), each loaded once."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

from hcvae.adapters import StrokeOrderModel, TouchGenerator, TouchModel
from hcvae.checkpoint import Checkpoint, load_checkpoint
from hcvae.tool import TOUCH_METHODS

PRETRAINED_DIR = Path(__file__).parent / "pretrained"


TOUCH_ALIASES = {"short": "pen-short", "long": "pen-long"}


class UnknownModelError(ValueError):
    """A letter or touch with no model. The message lists the available ones."""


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


def text_models(text: str, model_dir: str | os.PathLike | None = None) -> dict:
    """The stroke-order model of each character of `text` (spaces aside), by character.

    Raises:
        UnknownModelError: a character has no model (the message lists the glyphs).
    """
    chars = dict.fromkeys(c for c in text if not c.isspace())
    return {c: stroke_order_model(c, model_dir) for c in chars}
