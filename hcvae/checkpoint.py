"""Checkpoints: one file per model, one plain dict, loaded without executing code.

The dict holds:
- ``format_version`` and ``kind`` ("stroke_order" for VAE_point, "touch" for CVAE_traj);
- ``name`` (the letter, or the touch such as "pen-short");
- ``tool``: for a touch, the tool it was demonstrated with ("pen", "grinder"), or None;
- ``config``: the model's dataclass as plain data;
- ``state_dict`` and ``weights_dtype`` (weights may be stored in half precision);
- ``normalization``: the statistics the adapter needs to map to and from SI units;
- ``latent``: mean and covariance of the training encodings, for seeded sampling;
- ``provenance``: data, seed, schedule, metrics and final losses;
- ``history``: the loss curves (subsampled).

`load_checkpoint` uses ``torch.load(weights_only=True)``, so a file carrying a pickled
object is refused instead of run.
"""

from __future__ import annotations

import io
import os
import pickle
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hcvae.models import StrokeOrderVAE, StrokeOrderVAEConfig, TouchCVAE, TouchCVAEConfig
from hcvae_common.atomic import atomic_write_bytes

FORMAT_VERSION = 1
KINDS = {
    "stroke_order": (StrokeOrderVAE, StrokeOrderVAEConfig),
    "touch": (TouchCVAE, TouchCVAEConfig),
}
REQUIRED = ("format_version", "kind", "name", "config", "state_dict", "normalization", "latent")


class CheckpointError(ValueError):
    """A checkpoint that is corrupt, truncated, of another format, or unsafe."""


@dataclass
class Checkpoint:
    """A loaded model and everything stored beside it."""

    model: torch.nn.Module
    kind: str
    name: str
    normalization: dict
    latent: dict
    provenance: dict
    history: dict
    path: str = ""
    tool: str | None = None


def plain(value):
    """Converts numpy scalars/arrays, tuples and str subclasses to plain Python data, the
    only kind a weights_only load accepts (with tensors)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, torch.Tensor):
        return value
    if isinstance(value, bool | int | float) or value is None:
        return value.item() if hasattr(value, "item") else value
    if isinstance(value, str):
        return str(value)
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in a checkpoint")


def save_checkpoint(
    path: str | os.PathLike,
    *,
    model: torch.nn.Module,
    kind: str,
    name: str,
    normalization: dict,
    latent: dict,
    provenance: dict,
    history: dict | None = None,
    tool: str | None = None,
    half: bool = False,
    max_history_points: int = 2000,
) -> None:
    """Writes a checkpoint atomically (an interrupted write leaves any old file intact)."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; expected one of {sorted(KINDS)}")
    dtype = torch.float16 if half else torch.float32
    history = dict(history or {})
    for key, values in list(history.items()):
        if isinstance(values, list) and len(values) > max_history_points:
            stride = -(-len(values) // max_history_points)
            history[key] = values[::stride]
    payload = plain(
        {
            "format_version": FORMAT_VERSION,
            "kind": kind,
            "name": name,
            "tool": tool,
            "config": model.config.to_dict(),
            "state_dict": {  # integer buffers (BatchNorm's batch count) keep their type
                k: (v.detach().to(dtype) if v.is_floating_point() else v.detach()).clone()
                for k, v in model.state_dict().items()
            },
            "weights_dtype": str(dtype).removeprefix("torch."),
            "normalization": normalization,
            "latent": latent,
            "provenance": provenance,
            "history": history,
        }
    )
    _check_fields(str(path), kind, model.config, payload)  # nor what would be refused
    buf = io.BytesIO()
    torch.save(payload, buf)
    buf.seek(0)
    torch.load(buf, weights_only=True)  # what cannot be read back safely is never written
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """Rebuilds a model from its checkpoint file alone.

    Raises:
        CheckpointError: the file is missing, corrupt, truncated, carries pickled objects,
            is of another format version, or its weights do not match its config.
    """
    path = str(path)
    if not Path(path).is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise CheckpointError(
            f"{path}: refused: the file carries objects that only a full unpickle could "
            f"build, and checkpoints are loaded with weights_only=True ({first})"
        ) from None
    except Exception as e:  # torch raises many types for corrupt zip/pickle data
        raise CheckpointError(
            f"{path}: corrupt or truncated checkpoint ({type(e).__name__}: {e})"
        ) from None
    if not isinstance(payload, dict) or any(k not in payload for k in REQUIRED):
        missing = [k for k in REQUIRED if not isinstance(payload, dict) or k not in payload]
        raise CheckpointError(f"{path}: not an hcvae checkpoint (missing {', '.join(missing)})")
    if payload["format_version"] != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: format version {payload['format_version']}, this code reads {FORMAT_VERSION}"
        )
    if payload["kind"] not in KINDS:
        raise CheckpointError(f"{path}: unknown model kind {payload['kind']!r}")
    module_cls, config_cls = KINDS[payload["kind"]]
    try:
        config = config_cls.from_dict(payload["config"])
        model = module_cls(config)
        state = {
            k: v.float() if v.is_floating_point() else v for k, v in payload["state_dict"].items()
        }
        model.load_state_dict(state, strict=True)
    except (TypeError, ValueError, RuntimeError, AttributeError) as e:
        msg = str(e).strip().splitlines()[0]
        raise CheckpointError(f"{path}: weights do not match the stored config ({msg})") from None
    _check_fields(path, payload["kind"], config, payload)
    model.eval()
    return Checkpoint(
        model=model,
        kind=payload["kind"],
        name=str(payload["name"]),
        normalization=payload["normalization"],
        latent=payload["latent"],
        provenance=payload.get("provenance", {}),
        history=payload.get("history", {}),
        path=path,
        tool=payload.get("tool"),
    )


def _check_fields(path: str, kind: str, config, payload: dict) -> None:
    """Every tensor, and every normalisation and latent vector, of the shape and the
    finiteness its config implies: a checkpoint edited or written by other code is one
    line naming the file and the field, not a run that draws the wrong force.

    Raises:
        CheckpointError: naming the file and the field.
    """
    for key, tensor in payload["state_dict"].items():
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise CheckpointError(f"{path}: state_dict.{key} holds NaN or infinite weights")
    norm, latent = payload["normalization"], payload["latent"]
    if not isinstance(norm, dict) or not isinstance(latent, dict):
        raise CheckpointError(f"{path}: normalization and latent must be mappings")
    dim = config.latent_dim
    _vector(path, latent, "latent", "mean", dim)
    cov = _vector(path, latent, "latent", "cov", (dim, dim))
    if not np.allclose(cov, cov.T, atol=1e-9) or np.linalg.eigvalsh(cov).min() < -1e-9:
        raise CheckpointError(f"{path}: latent.cov is not a covariance (symmetric, PSD)")
    if kind == "stroke_order":
        _vector(path, norm, "normalization", "mean", config.point_dim)
        _vector(path, norm, "normalization", "scale", config.point_dim, positive=True)
        lines = norm.get("lines_per_stroke", [1] * config.num_strokes)
        if (
            not isinstance(lines, list)
            or not all(isinstance(k, int) and k > 0 for k in lines)
            or sum(lines) != config.num_strokes
        ):
            raise CheckpointError(
                f"{path}: normalization.lines_per_stroke {lines} does not make the config's "
                f"{config.num_strokes} lines"
            )
    elif kind == "touch":
        _vector(path, norm, "normalization", "scale", config.channels, positive=True)
        _vector(path, norm, "normalization", "duration_fit", 2)
        lo, hi = _vector(path, norm, "normalization", "length_range_m", 2)
        if not 0 <= lo <= hi:
            raise CheckpointError(
                f"{path}: normalization.length_range_m [{lo}, {hi}] is not a range"
            )
        if "force_change_range_n" in norm:
            lo, hi = _vector(path, norm, "normalization", "force_change_range_n", 2, finite=False)
            if not lo <= hi:
                raise CheckpointError(f"{path}: normalization.force_change_range_n is not a range")


def _vector(path, group: dict, group_name: str, key: str, shape, *, positive=False, finite=True):
    where = f"{group_name}.{key}"
    if key not in group:
        raise CheckpointError(f"{path}: {where} is missing")
    try:
        value = np.asarray(group[key], dtype=float)
    except (TypeError, ValueError):
        raise CheckpointError(f"{path}: {where} is not a list of numbers") from None
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    if value.shape != shape:
        raise CheckpointError(
            f"{path}: {where} has shape {list(value.shape)}, its config needs {list(shape)}"
        )
    if (finite and not np.isfinite(value).all()) or np.isnan(value).any():
        raise CheckpointError(f"{path}: {where} holds NaN or infinite values")
    if positive and not (value > 0).all():
        raise CheckpointError(f"{path}: {where} must be positive")
    return value
