"""Movement-primitive baselines of the touch model, from dfki-ric's `movement_primitives`:
what a researcher would reach for before a CVAE.

Both learn the same thing as CVAE_traj, from the same offset trajectories (eq. 4: x, y,
fz from the stroke's start, resampled to N samples), and plug into the hierarchy and the
station through the same interface as `hcvae.adapters.TouchModel` (`TouchGenerator`):
`decode(end_offsets, z)`, `sample_latent`, `duration`, `length_range_m`, `seq_len`,
`name`, `tool`, `path`.

- `ProMPTouch`: a ProMP over (x, y, fz) on normalised time, its weight distribution fitted
  to the rotation-augmented training set CVAE_traj trains on (the demonstrations rotated in
  20 deg steps), then conditioned on the start (0) and on the label, the end offset: a
  conditional ProMP. z = 0 decodes the conditional mean; a seeded z samples the
  conditional weight distribution.
- `DMPTouch`: a DMP per demonstration, fitted in the line's own frame (chord along x), so
  that goal generalisation changes the line's length and force, and a rotation its
  direction; a new stroke runs the DMP to the goal (L, 0, dfz) and rotates it onto the
  stroke. z = 0 uses the demonstrations' mean weights; a seeded z samples the Gaussian
  fitted to their weights.

Files are plain dicts of tensors and numbers (``touch_<name>.<method>.pt``), written
atomically and loaded with ``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import io
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hcvae.preprocess import TouchDemos, rotate_xy, rotation_augment
from hcvae.tool import TOUCH_METHODS
from hcvae.training import duration_fit
from hcvae_common.atomic import atomic_write_bytes

METHODS = TOUCH_METHODS
BASELINE_METHODS = ("promp", "dmp")
FORMAT_VERSION = 1
N_WEIGHTS_PER_DIM = 40  # radial basis functions per dimension, for both (docs/BASELINES.md)


class BaselineError(ValueError):
    """A baseline file that is missing, corrupt or of another format."""


def baseline_filename(name: str, method: str) -> str:
    return f"touch_{name}.{method}.pt"


@dataclass
class _Touch:
    """What every touch generator carries beside its model (see `TouchGenerator`)."""

    name: str
    tool: str | None
    length_range_m: tuple[float, float]
    duration_fit: list[float]
    seq_len: int
    mean: np.ndarray  # the weights decoded for z = 0
    cov: np.ndarray  # the weights' covariance, for seeded samples
    path: str = ""
    fit_time_s: float = 0.0

    def duration(self, length_m: float) -> float:
        """Stroke duration [s] for a line of this length, fitted on the demonstrations
        (the same fit as CVAE_traj's)."""
        a, b = self.duration_fit
        return float(max(0.2, a + b * length_m))

    def sample_latent(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """n standard-normal z, one per weight: decoded through the weights' covariance."""
        return rng.standard_normal((n, len(self.mean)))

    def _weights(self, mean: np.ndarray, cov: np.ndarray, z: np.ndarray | None) -> np.ndarray:
        """mean + S z with S S^T = cov: a symmetric square root, which exists for the
        rank-deficient covariances of a few demonstrations (a Cholesky factor does not)."""
        if z is None:
            return mean
        values, vectors = np.linalg.eigh((cov + cov.T) / 2)
        return mean + vectors @ (np.sqrt(np.clip(values, 0.0, None)) * (vectors.T @ z))

    def _common(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "tool": self.tool,
            "length_range_m": list(self.length_range_m),
            "duration_fit": list(self.duration_fit),
            "seq_len": self.seq_len,
            "mean": torch.as_tensor(self.mean),
            "cov": torch.as_tensor(self.cov),
            "fit_time_s": self.fit_time_s,
        }

    def save(self, path: str | os.PathLike) -> None:
        """Writes the model atomically, as plain data."""
        buf = io.BytesIO()
        torch.save({"method": self.method, **self._common(), **self._extra()}, buf)
        atomic_write_bytes(path, buf.getvalue())
        self.path = str(path)

    def _extra(self) -> dict:
        return {}

    @classmethod
    def _from_weights(cls, weights, demos, name, tool, n_weights_per_dim, t0):
        """The fitted model: the weights' mean and covariance, and the demonstrations'
        line lengths and duration fit (as CVAE_traj keeps them)."""
        lengths = demos.lengths_m
        cov = np.cov(weights.T) if len(weights) > 1 else np.zeros((weights.shape[1],) * 2)
        return cls(
            name=name,
            tool=tool,
            length_range_m=(float(lengths.min()), float(lengths.max())),
            duration_fit=duration_fit(demos),
            seq_len=demos.trajectories.shape[1],
            mean=weights.mean(axis=0),
            cov=cov,
            n_weights_per_dim=n_weights_per_dim,
            fit_time_s=time.perf_counter() - t0,
        )


_TIGHT = np.eye(3) * 1e-12  # a ProMP's conditioning points are met exactly


def _time_grid(n: int) -> np.ndarray:
    return np.linspace(0.0, 1.0, n)


class ProMPTouch(_Touch):
    """A conditional ProMP touch (module docstring)."""

    method = "promp"

    def __init__(self, *, n_weights_per_dim: int = N_WEIGHTS_PER_DIM, **kw):
        super().__init__(**kw)
        self.n_weights_per_dim = n_weights_per_dim
        from movement_primitives.promp import ProMP

        promp = ProMP(n_dims=3, n_weights_per_dim=n_weights_per_dim)
        promp.from_weight_distribution(self.mean, self.cov)
        # every offset trajectory starts at 0 (eq. 4): conditioned on that once, here
        self._from_start = promp.condition_position(np.zeros(3), y_cov=_TIGHT, t=0.0, t_max=1.0)

    @classmethod
    def fit(
        cls,
        demos: TouchDemos,
        *,
        name: str,
        tool: str | None,
        rotation_step_deg: float = 20.0,
        n_weights_per_dim: int = N_WEIGHTS_PER_DIM,
    ) -> ProMPTouch:
        """Fits the weight distribution to CVAE_traj's training set: the demonstrations
        rotated in `rotation_step_deg` steps; each trajectory's weights by the library's
        least squares, then their mean and covariance."""
        from movement_primitives.promp import ProMP

        t0 = time.perf_counter()
        train = rotation_augment(demos.trajectories, rotation_step_deg)
        n = train.shape[1]
        promp = ProMP(n_dims=3, n_weights_per_dim=n_weights_per_dim)
        grid = _time_grid(n)
        weights = np.array([promp.weights(grid, y) for y in train])
        return cls._from_weights(weights, demos, name, tool, n_weights_per_dim, t0)

    def decode(self, end_offsets: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """end_offsets (B, 3) -> (B, N, 3): the ProMP conditioned on starting at 0 and
        ending at the label; z (B, D) samples the conditional weights (None: the mean)."""
        end_offsets = np.atleast_2d(end_offsets)
        grid = _time_grid(self.seq_len)
        out = []
        for i, end in enumerate(end_offsets):
            c = self._from_start.condition_position(
                np.asarray(end, float), y_cov=_TIGHT, t=1.0, t_max=1.0
            )
            w = self._weights(c.weight_mean, c.weight_cov, None if z is None else z[i])
            out.append(c.trajectory_from_weights(grid, w))
        return np.array(out)

    def _extra(self) -> dict:
        return {"n_weights_per_dim": self.n_weights_per_dim}


class DMPTouch(_Touch):
    """A DMP touch with goal generalisation in the line's frame (module docstring)."""

    method = "dmp"

    def __init__(self, *, n_weights_per_dim: int = N_WEIGHTS_PER_DIM, **kw):
        super().__init__(**kw)
        self.n_weights_per_dim = n_weights_per_dim

    def _dmp(self):
        from movement_primitives.dmp import DMP

        return DMP(
            n_dims=3,
            execution_time=1.0,
            dt=1.0 / (self.seq_len - 1),
            n_weights_per_dim=self.n_weights_per_dim,
        )

    @classmethod
    def fit(
        cls,
        demos: TouchDemos,
        *,
        name: str,
        tool: str | None,
        n_weights_per_dim: int = N_WEIGHTS_PER_DIM,
    ) -> DMPTouch:
        """One DMP per demonstration, imitated in the line's frame (its chord along +x);
        the mean and covariance of their weights."""
        from movement_primitives.dmp import DMP

        t0 = time.perf_counter()
        n = demos.trajectories.shape[1]
        grid = _time_grid(n)
        weights = []
        for y, angle in zip(demos.trajectories, demos.angles_rad, strict=True):
            dmp = DMP(
                n_dims=3, execution_time=1.0, dt=1.0 / (n - 1), n_weights_per_dim=n_weights_per_dim
            )
            dmp.imitate(grid, rotate_xy(y, -angle))
            weights.append(dmp.get_weights())
        return cls._from_weights(np.array(weights), demos, name, tool, n_weights_per_dim, t0)

    def decode(self, end_offsets: np.ndarray, z: np.ndarray | None = None) -> np.ndarray:
        """end_offsets (B, 3) -> (B, N, 3): the DMP run from 0 to the goal (L, 0, dfz) in
        the line's frame, then rotated onto the stroke's direction."""
        end_offsets = np.atleast_2d(end_offsets)
        grid = _time_grid(self.seq_len)
        dmp = self._dmp()
        out = []
        for i, end in enumerate(end_offsets):
            length = float(np.hypot(end[0], end[1]))
            angle = float(np.arctan2(end[1], end[0]))
            dmp.set_weights(self._weights(self.mean, self.cov, None if z is None else z[i]))
            dmp.configure(start_y=np.zeros(3), goal_y=np.array([length, 0.0, end[2]]))
            t, y = dmp.open_loop()
            y = np.stack([np.interp(grid, t / t[-1], y[:, k]) for k in range(3)], axis=1)
            out.append(rotate_xy(y, angle))
        return np.array(out)

    def _extra(self) -> dict:
        return {"n_weights_per_dim": self.n_weights_per_dim}


_CLASSES = {"promp": ProMPTouch, "dmp": DMPTouch}


def fit_baseline(method: str, demos: TouchDemos, *, name: str, tool: str | None):
    """Fits the baseline `method` ("promp" or "dmp") to a touch's demonstrations."""
    if method not in _CLASSES:
        raise ValueError(f"unknown baseline {method!r}; available: {', '.join(BASELINE_METHODS)}")
    return _CLASSES[method].fit(demos, name=name, tool=tool)


def load_baseline(path: str | os.PathLike):
    """A baseline touch from its file (no code runs: weights_only)."""
    path = str(path)
    if not Path(path).is_file():
        raise BaselineError(f"{path}: no such baseline file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for corrupt or unsafe files
        raise BaselineError(f"{path}: corrupt, truncated or unsafe ({type(e).__name__})") from None
    if not isinstance(payload, dict) or payload.get("method") not in _CLASSES:
        raise BaselineError(f"{path}: not a baseline touch file")
    if payload.get("format_version") != FORMAT_VERSION:
        raise BaselineError(
            f"{path}: format version {payload.get('format_version')}, this code reads {FORMAT_VERSION}"
        )
    cls = _CLASSES[payload["method"]]
    return cls(
        name=str(payload["name"]),
        tool=payload["tool"],
        length_range_m=tuple(payload["length_range_m"]),
        duration_fit=list(payload["duration_fit"]),
        seq_len=int(payload["seq_len"]),
        mean=payload["mean"].numpy(),
        cov=payload["cov"].numpy(),
        n_weights_per_dim=int(payload["n_weights_per_dim"]),
        fit_time_s=float(payload.get("fit_time_s", 0.0)),
        path=path,
    )
