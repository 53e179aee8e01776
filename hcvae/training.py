"""Training of `StrokeOrderVAE` (VAE_point) and `TouchCVAE` (CVAE_traj).

Two schedules per model:
- ``paper``: Table I exactly: Adam, batch 4 / 10, 10 000 / 50 000 epochs, lr 1e-3, the
  losses of eqs. (2) and (5) with the KL term at full weight. On 2 CPU cores this takes
  about 20 min for VAE_point and 20-40 h for CVAE_traj.
- ``fast`` (the default): the same networks and losses, trained in minutes: a warm-up and
  cosine-decayed learning rate, gradient clipping, a small KL weight ramped up from zero
  (the literal recipe collapses the posterior at once, see docs/), bf16 autocast for the
  2 x 256 LSTMs, and early stopping on held-out data (for CVAE_traj: the demonstrations
  rotated by angles between the 20 degree training steps).
"""

from __future__ import annotations

import contextlib
import copy
import functools
import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from hcvae.models import (
    StrokeOrderVAE,
    StrokeOrderVAEConfig,
    TouchCVAE,
    TouchCVAEConfig,
    kl_per_dimension,
)
from hcvae.preprocess import TouchDemos, rotation_augment, translate

POSITION_SCALE_M = 0.01  # touch positions are learned in units of 10 mm
# VAE_point's force channels are scaled by at least this [N], so that the force sensor's
# noise at the contact threshold does not weigh as much as millimetres of position
FORCE_SCALE_FLOOR = 0.5


# The learned models' quality targets: touch reconstruction RMSE in
# position and force, and a letter's worst stroke endpoint at z = 0; the benches judge
# their figures against these.
QUALITY_TARGETS = {"position_m": 5e-4, "force_n": 0.05, "endpoint_m": 2e-3}


def target_figures(model: dict) -> dict[str, float]:
    """The figures of one model's training summary entry (`hcvae.pipeline.train_models`'
    "models") that `QUALITY_TARGETS` judges: a touch's held-out position and force RMSE,
    a letter's worst stroke endpoint at z = 0. Empty for a movement-primitive baseline,
    which has no held-out figures of its own."""
    if model["kind"] == "touch":
        held = model["heldout_rotations"]
        return {"position_m": held["position_rmse_m"], "force_n": held["force_rmse_n"]}
    if model["kind"] == "stroke_order":
        return {"endpoint_m": model["zero_latent_max_endpoint_error_m"]}
    return {}


def missed_targets(model: dict) -> dict[str, float]:
    """The figures of `target_figures` over their `QUALITY_TARGETS`, by key."""
    return {k: v for k, v in target_figures(model).items() if not v <= QUALITY_TARGETS[k]}


@dataclass(frozen=True)
class Schedule:
    """Args:
    name: "fast" or "paper" (or your own).
    batch_size: samples per step; 0 means the whole training set.
    steps: optimizer steps; when 0, `epochs` passes over the training set are run.
    epochs: passes over the training set (used when steps == 0).
    lr: peak Adam learning rate.
    warmup_steps: linear warm-up; then cosine decay to 5 % (constant lr when cosine=False).
    cosine: decay the learning rate.
    beta: weight of the KL term (the paper's eqs. (2) and (5): 1).
    beta_ramp: fraction of the steps over which beta ramps up from 0.
    grad_clip: max gradient norm (0: none).
    bf16: bf16 autocast on the CPU, where it supports it (else fp32: `precision`).
    derivative_weight: weight of eq. (5)'s derivative term, on d/dtau with tau in [0, 1].
    force_weight: CVAE_traj's weight on the force channel in eq. (5), against the
        positions' 1 (each channel normalised as `train_touch` says).
    eval_every: steps between held-out evaluations (early stopping keeps the best).
    free_bits: per-dimension floor (nats) of the batch-mean KL that training minimises,
        so that the KL term stops pushing a dimension once it carries this little
        information (Kingma et al. 2016); 0 is the paper's plain eq. (3).
    early_stopping: keep the weights of the best held-out evaluation, not the last.
    latent_norm_freeze: CVAE_traj only: over this final fraction of the steps, the
        latent BatchNorm normalises with the whole training set's statistics (refreshed
        at each evaluation) instead of each batch's, so that the decoder's last steps see
        z as it is decoded after training. 0: batch statistics throughout.
    """

    name: str
    batch_size: int
    steps: int = 0
    epochs: int = 0
    lr: float = 1e-3
    warmup_steps: int = 0
    cosine: bool = False
    beta: float = 1.0
    beta_ramp: float = 0.0
    grad_clip: float = 0.0
    bf16: bool = False
    derivative_weight: float = 0.01
    force_weight: float = 1.0
    eval_every: int = 100
    free_bits: float = 0.0
    early_stopping: bool = True
    latent_norm_freeze: float = 0.0

    def __post_init__(self):
        if self.steps <= 0 and self.epochs <= 0:
            raise ValueError("a schedule needs steps > 0 or epochs > 0")
        if self.batch_size < 0 or self.lr <= 0 or self.beta < 0 or self.force_weight <= 0:
            raise ValueError("batch_size >= 0, lr > 0, beta >= 0 and force_weight > 0 are required")
        if not 0.0 <= self.latent_norm_freeze < 1.0:
            raise ValueError(f"latent_norm_freeze must be in [0, 1), got {self.latent_norm_freeze}")

    def total_steps(self, num_samples: int) -> int:
        if self.steps > 0:
            return self.steps
        batch = self.batch_size or num_samples
        return self.epochs * math.ceil(num_samples / batch)


POINT_SCHEDULES = {
    "fast": Schedule(
        "fast",
        batch_size=0,
        # at 600 steps and 3e-3, 'X' on seed 1 decoded z = 0 2.5 mm off its mean (the
        # worst case over seeds, docs/BENCHMARKS.md)
        steps=1000,
        lr=1e-3,
        warmup_steps=50,
        cosine=True,
        beta=1e-2,
        beta_ramp=0.2,
        grad_clip=1.0,
        eval_every=100,
    ),
    "paper": Schedule("paper", batch_size=4, epochs=10_000, lr=1e-3, beta=1.0, eval_every=1000),
}
TOUCH_SCHEDULES = {
    "fast": Schedule(
        "fast",
        batch_size=16,
        # the worst case over seeds meets the targets here (docs/BENCHMARKS.md, robust
        # training): at 3e-3 the held-out error swings by 2-4x between evaluations, and
        # the grinder's force needs the steps
        steps=3000,
        lr=1e-3,
        warmup_steps=50,
        cosine=True,
        beta=1e-4,
        beta_ramp=0.2,
        grad_clip=1.0,
        bf16=True,
        derivative_weight=0.002,
        eval_every=200,  # held-out evaluations for early stopping (docs/DESIGN.md)
        # the last 600 steps decode z normalised as after training: the worst seeds'
        # held-out force 0.0504 -> 0.0383 N and 0.0457 -> 0.0408 N (docs/BENCHMARKS.md)
        latent_norm_freeze=0.2,
    ),
    "paper": Schedule("paper", batch_size=10, epochs=50_000, lr=1e-3, beta=1.0, eval_every=2000),
}


@dataclass
class TrainResult:
    model: torch.nn.Module
    normalization: dict  # plain lists, saved in the checkpoint
    latent: dict  # mean and covariance of the training encodings
    history: dict = field(default_factory=dict)  # loss curves
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


def _lr_at(step: int, total: int, s: Schedule) -> float:
    if s.warmup_steps and step < s.warmup_steps:
        return s.lr * (step + 1) / s.warmup_steps
    if not s.cosine:
        return s.lr
    p = (step - s.warmup_steps) / max(1, total - s.warmup_steps)
    return s.lr * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(1.0, p))))


def _beta_at(step: int, total: int, s: Schedule) -> float:
    ramp = s.beta_ramp * total
    return s.beta * min(1.0, step / ramp) if ramp > 0 else s.beta


def active_units(mu: torch.Tensor, recon_error, threshold: float = 0.05) -> int:
    """Latent dimensions the decoder uses: those whose replacement, in every sample, by
    their mean over the data worsens `recon_error(z)` by more than `threshold` (relative).

    Burda et al.'s test (the posterior mean's variance over the data) cannot tell here:
    the latent BatchNorm of CVAE_traj holds that variance at 1 whether or not the
    decoder reads z.
    """
    base = recon_error(mu)
    used = 0
    for j in range(mu.shape[1]):
        z = mu.clone()
        z[:, j] = mu[:, j].mean()
        used += int(recon_error(z) > (1 + threshold) * base)
    return used


def _latent_stats(mu: np.ndarray) -> dict:
    cov = np.atleast_2d(np.cov(mu, rowvar=False)) if len(mu) > 1 else np.eye(mu.shape[1])
    return {"mean": mu.mean(axis=0).tolist(), "cov": cov.tolist()}


def _kl_term(mu: torch.Tensor, logvar: torch.Tensor, free_bits: float) -> torch.Tensor:
    """Batch-mean KL of eq. (3), each dimension floored at `free_bits` nats."""
    per_dim = kl_per_dimension(mu, logvar).mean(0)  # (J,)
    if free_bits > 0:
        per_dim = torch.clamp(per_dim, min=free_bits)
    return per_dim.sum()


@functools.cache
def bf16_autocast_works() -> bool:
    """Whether this CPU's torch can train an LSTM under bf16 autocast.

    oneDNN's bf16 LSTM needs AVX-512: on a CPU with AVX2 only (seen: an AMD EPYC, torch
    2.13.0) the forward pass raises "could not create a primitive descriptor". Probed
    once on a tiny LSTM, with the global RNG state restored, so that probing does not
    change what a seeded training run draws.
    """
    with torch.random.fork_rng(devices=[]):
        lstm = torch.nn.LSTM(2, 4, num_layers=2, batch_first=True)
        try:
            with torch.autocast("cpu", dtype=torch.bfloat16):
                out, _ = lstm(torch.zeros(2, 3, 2))
            out.float().sum().backward()
        except RuntimeError:
            return False
    return True


def precision(schedule: Schedule) -> str:
    """The arithmetic a schedule trains in on this machine: "bf16" (autocast) where it
    asks for it and the CPU supports it (`bf16_autocast_works`), else "fp32"."""
    return "bf16" if schedule.bf16 and bf16_autocast_works() else "fp32"


def _train_loop(
    model, *, loss_fn, evaluate, n_train, schedule, seed, desc, progress, train_mode=None
):
    """The shared loop: Adam, lr/beta schedules, clipping, autocast, early stopping.

    `train_mode(step, total)` puts the model in its training mode before each step
    (default: ``model.train()``)."""
    gen = torch.Generator().manual_seed(seed)
    total = schedule.total_steps(n_train)
    batch = schedule.batch_size or n_train
    opt = torch.optim.Adam(model.parameters(), lr=schedule.lr)
    history = {"step": [], "loss": [], "recon": [], "kl": [], "eval_step": [], "eval": []}
    best = (math.inf, copy.deepcopy(model.state_dict()), 0)
    perm, cursor = torch.randperm(n_train, generator=gen), 0
    autocast = (
        torch.autocast("cpu", dtype=torch.bfloat16)
        if precision(schedule) == "bf16"
        else contextlib.nullcontext()
    )
    bar = tqdm(range(total), desc=desc, disable=not progress, leave=False, mininterval=1.0)
    for step in bar:
        if cursor + batch > n_train:
            perm, cursor = torch.randperm(n_train, generator=gen), 0
        idx = perm[cursor : cursor + batch]
        cursor += batch
        for g in opt.param_groups:
            g["lr"] = _lr_at(step, total, schedule)
        if train_mode is None:
            model.train()
        else:
            train_mode(step, total)
        with autocast:
            recon, kl = loss_fn(idx, gen)
        loss = recon + _beta_at(step, total, schedule) * kl
        opt.zero_grad(set_to_none=True)
        loss.backward()
        if schedule.grad_clip:
            torch.nn.utils.clip_grad_norm_(model.parameters(), schedule.grad_clip)
        opt.step()
        history["step"].append(step)
        history["loss"].append(loss.item())
        history["recon"].append(recon.item())
        history["kl"].append(kl.item())
        if (step + 1) % schedule.eval_every == 0 or step + 1 == total:
            score = evaluate()
            history["eval_step"].append(step + 1)
            history["eval"].append(score)
            bar.set_postfix(loss=f"{loss.item():.4f}", heldout=f"{score:.3g}")
            if score < best[0] or not schedule.early_stopping:
                best = (score, copy.deepcopy(model.state_dict()), step + 1)
    model.load_state_dict(best[1])
    model.eval()
    return history, best[2]


# ----------------------------------------------------------------------------- VAE_point


def train_stroke_order(
    points: np.ndarray,
    *,
    schedule: Schedule = POINT_SCHEDULES["fast"],
    seed: int = 0,
    translation_copies: int = 5,
    translation_m: float = 0.005,
    heldout_fraction: float = 0.2,
    progress: bool = True,
    desc: str = "VAE_point",
    lines_per_stroke: tuple[int, ...] | None = None,
) -> TrainResult:
    """Trains VAE_point on (R, M, 6) line points of one letter (metres, newtons).

    `lines_per_stroke` (`hcvae.preprocess.LetterLines`) says which of the M lines make
    one pen-down stroke; None: each line is a stroke of its own (the paper's letters).

    A fifth of the demonstrations is held out for early stopping; all are used for the
    normalisation statistics. The training set is translation-augmented (Sec. II-C).
    """
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    r, m, _ = points.shape
    order = rng.permutation(r)
    n_held = max(1, int(round(heldout_fraction * r))) if r >= 5 else 0
    held, train = points[order[:n_held]], points[order[n_held:]]
    train = translate(train, translation_copies, translation_m, rng)
    mean = points.reshape(-1, 6).mean(axis=0)
    floor = [1e-3, 1e-3, FORCE_SCALE_FLOOR] * 2
    scale = np.maximum(points.reshape(-1, 6).std(axis=0), floor)
    to_t = lambda a: torch.as_tensor((a - mean) / scale, dtype=torch.float32)  # noqa: E731
    x_train, x_held = to_t(train), to_t(held if n_held else train)
    model = StrokeOrderVAE(StrokeOrderVAEConfig(num_strokes=m))
    scale_t = torch.as_tensor(scale, dtype=torch.float32)

    def loss_fn(idx, gen):
        x = x_train[idx]
        x_hat, mu, logvar = model(x)
        recon = (x_hat - x).pow(2).sum(-1).mean()  # eq. (2): 1/M sum_m |x^ - x|^2
        return recon, _kl_term(mu, logvar, schedule.free_bits)  # eq. (3)

    def evaluate():  # held-out endpoint RMSE in metres
        model.eval()
        with torch.no_grad():
            x_hat, _, _ = model(x_held)
        err = ((x_hat - x_held) * scale_t).view(-1, 2, 3)[..., :2]
        return float(err.pow(2).sum(-1).mean().sqrt())

    history, best_step = _train_loop(
        model,
        loss_fn=loss_fn,
        evaluate=evaluate,
        n_train=len(x_train),
        schedule=schedule,
        seed=seed,
        desc=desc,
        progress=progress,
    )
    x_all = to_t(points)
    with torch.no_grad():
        mu, _ = model.encode(x_all)
        centre = mu.mean(0, keepdim=True)  # the adapter's z_point = 0 (centred latent)
        zero = model.decode(centre)[0].numpy() * scale + mean
        used = active_units(mu, lambda z: float((model.decode(z) - x_all).pow(2).mean()))
    mu = mu.numpy()
    demo_mean = points.mean(axis=0)
    endpoint_err = np.linalg.norm((zero - demo_mean).reshape(-1, 2, 3)[..., :2], axis=-1)
    metrics = {
        "heldout_point_rmse_m": float(min(history["eval"])),
        "best_step": best_step,
        "zero_latent_max_endpoint_error_m": float(endpoint_err.max()),
        "active_units": used,
        "latent_dim": model.config.latent_dim,
        "final_loss": history["loss"][-1],
        "precision": precision(schedule),
    }
    lines = tuple(lines_per_stroke or (1,) * m)
    if sum(lines) != m:
        raise ValueError(f"lines_per_stroke {lines} does not add up to the {m} lines")
    norm = {"mean": mean.tolist(), "scale": scale.tolist(), "lines_per_stroke": list(lines)}
    return TrainResult(model, norm, _latent_stats(mu), history, metrics, time.perf_counter() - t0)


# ----------------------------------------------------------------------------- CVAE_traj


def duration_fit(demos: TouchDemos) -> list[float]:
    """Least-squares stroke duration [s] = a + b * length [m] over the demonstrations."""
    if len(demos.durations_s) < 2 or np.ptp(demos.lengths_m) < 1e-6:
        return [float(np.mean(demos.durations_s)), 0.0]
    b, a = np.polyfit(demos.lengths_m, demos.durations_s, 1)
    return [float(a), float(b)]


def touch_errors(
    model: TouchCVAE,
    x: torch.Tensor,
    scale: np.ndarray,
    z: torch.Tensor | None = None,
    channel_weight: torch.Tensor | None = None,
) -> dict:
    """Reconstruction errors in SI units of normalised trajectories x (B, N, 3), decoded
    from their posterior means (or from the given z); with `channel_weight`, also
    ``weighted_mse``: eq. (5)'s first term in the normalised units, channels weighted."""
    model.eval()
    with torch.no_grad():
        x_hat = model.decode(model.encode(x, x[:, -1])[0] if z is None else z, x[:, -1])
    err = (x_hat - x).numpy() * scale
    out = {
        "position_rmse_m": float(np.sqrt(np.mean(np.sum(err[..., :2] ** 2, -1)))),
        "force_rmse_n": float(np.sqrt(np.mean(err[..., 2] ** 2))),
        "endpoint_error_m": float(np.mean(np.linalg.norm(err[:, -1, :2], axis=-1))),
    }
    if channel_weight is not None:
        out["weighted_mse"] = float(((x_hat - x).pow(2) * channel_weight).sum(-1).mean())
    return out


def demonstration_errors(
    model: TouchCVAE,
    trajectories: np.ndarray,
    scale: np.ndarray,
    latent_mean: np.ndarray,
    rotation_step_deg: float = 20.0,
) -> dict:
    """A touch model's errors in SI units on demonstrations (R, N, 3), offset as
    `touch_demos` gives them, each rotated into the directions of the held-out rotations
    (`train_touch`: half a step past the training steps), so that on the training
    demonstrations this is the held-out-rotations figure: ``reconstruction``, each decoded
    from its own encoding, and ``z_mean``, each decoded from the training encodings' mean
    (what a latent that knows nothing of the demonstration gives). On demonstrations the
    model was not trained on, the first is its generalisation error, and the gap between
    the two is what the latent learned that carries over to them."""
    rotated = rotation_augment(np.asarray(trajectories), rotation_step_deg, rotation_step_deg / 2)
    x = torch.as_tensor(rotated / scale, dtype=torch.float32)
    z = torch.as_tensor(np.asarray(latent_mean), dtype=torch.float32).expand(len(x), -1)
    return {
        "demonstrations": len(trajectories),
        "reconstruction": touch_errors(model, x, scale),
        "z_mean": touch_errors(model, x, scale, z=z),
    }


def _recalibrate_latent_norm(model: TouchCVAE, x: torch.Tensor) -> None:
    """Sets the latent BatchNorm's statistics to those of the whole training set (its
    running averages only follow the last few dozen batches)."""
    norm = model.latent_norm
    if not isinstance(norm, torch.nn.BatchNorm1d) or len(x) < 2:
        return
    momentum = norm.momentum
    norm.reset_running_stats()
    norm.momentum = None  # a cumulative average: after one pass, the set's own statistics
    model.eval()
    norm.train()
    with torch.no_grad():
        model.encode(x, x[:, -1])
    norm.momentum = momentum
    model.eval()


def train_touch(
    demos: TouchDemos,
    *,
    schedule: Schedule = TOUCH_SCHEDULES["fast"],
    seed: int = 0,
    rotation_step_deg: float = 20.0,
    config: TouchCVAEConfig | None = None,
    progress: bool = True,
    desc: str = "CVAE_traj",
) -> TrainResult:
    """Trains CVAE_traj on one touch's demonstrations.

    Training set: the demonstrations rotated in `rotation_step_deg` steps. Held-out set
    (early stopping and the reported RMSE): the same demonstrations rotated half a step
    further, at directions the training set never shows them in.
    """
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    config = config or TouchCVAEConfig(seq_len=demos.trajectories.shape[1])
    train = rotation_augment(demos.trajectories, rotation_step_deg)
    held = rotation_augment(demos.trajectories, rotation_step_deg, phase_deg=rotation_step_deg / 2)
    force_scale = max(float(np.std(train[..., 2])), 0.05)
    scale = np.array([POSITION_SCALE_M, POSITION_SCALE_M, force_scale])
    x_train = torch.as_tensor(train / scale, dtype=torch.float32)
    x_held = torch.as_tensor(held / scale, dtype=torch.float32)
    model = TouchCVAE(config)
    n = config.seq_len
    w_d = schedule.derivative_weight

    channel_weight = torch.tensor([1.0, 1.0, schedule.force_weight])

    def loss_fn(idx, gen):
        x = x_train[idx]
        label = x[:, -1]  # x^traj'_N, given to the encoder and the decoder
        x_hat, mu, logvar = model(x, label)
        recon = ((x_hat - x).pow(2) * channel_weight).sum(-1).mean()  # eq. (5), first term
        dx_hat, dx = (n - 1) * x_hat.diff(dim=1), (n - 1) * x.diff(dim=1)
        # eq. (5), derivative term
        recon = recon + w_d * ((dx_hat - dx).pow(2) * channel_weight).sum(-1).mean()
        return recon, _kl_term(mu, logvar, schedule.free_bits)

    # early stopping sees every demonstration once, each at another of the held-out
    # rotations (rotation_augment stacks the R demonstrations per angle)
    r, k = len(demos.trajectories), len(x_held) // len(demos.trajectories)
    x_eval = x_held[torch.arange(r) + r * (torch.arange(r) % k)]
    eval_errors = {"eval_position_rmse_m": [], "eval_force_rmse_n": []}

    def evaluate():
        """The held-out reconstruction loss, eq. (5)'s first term in the training's own
        normalised units, so that the force counts as the training weighs it; the
        position and force RMSE are recorded beside it. Each candidate is scored with
        the latent BatchNorm's statistics of the whole training set, as it is kept and
        reported (running averages over the last batches made the score swing by 2x
        between evaluations at the end of the schedule)."""
        _recalibrate_latent_norm(model, x_train)
        errors = touch_errors(model, x_eval, scale, channel_weight=channel_weight)
        eval_errors["eval_position_rmse_m"].append(errors["position_rmse_m"])
        eval_errors["eval_force_rmse_n"].append(errors["force_rmse_n"])
        return errors["weighted_mse"]

    frozen = [False]

    def train_mode(step, total):
        """Batch statistics in the latent BatchNorm, except over the schedule's final
        `latent_norm_freeze` of the steps: the training set's (refreshed by each
        evaluation; BatchNorm in eval mode leaves them alone)."""
        if step >= (1.0 - schedule.latent_norm_freeze) * total and schedule.latent_norm_freeze:
            if not frozen[0]:
                _recalibrate_latent_norm(model, x_train)
                frozen[0] = True
            model.train()
            model.latent_norm.eval()
        else:
            model.train()

    history, best_step = _train_loop(
        model,
        loss_fn=loss_fn,
        evaluate=evaluate,
        n_train=len(x_train),
        schedule=schedule,
        seed=seed,
        desc=desc,
        progress=progress,
        train_mode=train_mode,
    )
    history.update(eval_errors)
    return _touch_result(model, demos, x_train, x_held, scale, history, best_step, schedule, t0)


def _touch_result(model, demos, x_train, x_held, scale, history, best_step, schedule, t0):
    """A trained CVAE_traj's `TrainResult`: its figures, normalisation and latents."""
    # the kept weights carry the training set's latent statistics: `evaluate` set them
    # before the candidate was scored and copied
    with torch.no_grad():
        mu, _ = model.encode(x_train, x_train[:, -1])
        used = active_units(
            mu, lambda z: float((model.decode(z, x_train[:, -1]) - x_train).pow(2).mean())
        )
    centre = mu.mean(0, keepdim=True).expand(len(x_held), -1)
    mu = mu.numpy()
    metrics = {
        "train": touch_errors(model, x_train, scale),
        "heldout_rotations": touch_errors(model, x_held, scale),
        # what z carries: the held-out set decoded from the training encodings' mean
        "heldout_rotations_z_mean": touch_errors(model, x_held, scale, z=centre),
        "best_step": best_step,
        "active_units": used,
        "latent_dim": model.config.latent_dim,
        "final_loss": history["loss"][-1],
        "precision": precision(schedule),
    }
    lengths = demos.lengths_m
    norm = {
        "scale": scale.tolist(),
        "duration_fit": duration_fit(demos),
        "length_range_m": [float(lengths.min()), float(lengths.max())],
        # what the decoder is shown of a label's force change (`TouchModel.decode`)
        "force_change_range_n": force_change_range(demos),
    }
    return TrainResult(model, norm, _latent_stats(mu), history, metrics, time.perf_counter() - t0)


def fold_split(count: int, folds: int, seed: int = 0) -> list[np.ndarray]:
    """The indices of `count` demonstrations, shuffled by `seed` and cut into `folds`
    held-out folds of (nearly) equal size, for cross-validation: every demonstration is
    held out exactly once, and each training set keeps at least two."""
    if folds < 2:
        raise ValueError(f"cross-validation needs at least 2 folds, got {folds}")
    largest = math.ceil(count / folds)
    if folds > count or count - largest < 2:
        raise ValueError(
            f"{count} demonstrations are too few for {folds} folds "
            "(each fold needs one to hold out and the rest two or more to train on)"
        )
    order = np.random.default_rng(seed).permutation(count)
    return [np.sort(f) for f in np.array_split(order, folds)]


def train_and_score(
    train: TouchDemos,
    unseen: TouchDemos,
    *,
    schedule: Schedule = TOUCH_SCHEDULES["fast"],
    seed: int = 0,
    config: TouchCVAEConfig | None = None,
    progress: bool = False,
    desc: str = "CVAE_traj",
) -> dict:
    """CVAE_traj trained on `train` as `train_touch` trains it, then scored on `unseen`,
    which neither its training nor its early stopping sees (`demonstration_errors`). The
    training's own figures (its training set and held-out rotations) come beside them."""
    result = train_touch(
        train, schedule=schedule, seed=seed, config=config, progress=progress, desc=desc
    )
    scale = np.asarray(result.normalization["scale"])
    scored = demonstration_errors(
        result.model, unseen.trajectories, scale, np.asarray(result.latent["mean"])
    )
    return {
        "trained_on": len(train.trajectories),
        "held_out": list(unseen.sources),
        "train": result.metrics["train"],
        "heldout_rotations": result.metrics["heldout_rotations"],
        "unseen": scored,
        "best_step": result.metrics["best_step"],
        "wall_time_s": result.wall_time_s,
    }


def train_without_fold(
    demos: TouchDemos,
    fold: int,
    folds: int,
    *,
    schedule: Schedule = TOUCH_SCHEDULES["fast"],
    seed: int = 0,
    config: TouchCVAEConfig | None = None,
    progress: bool = False,
) -> dict:
    """One fold of a touch's cross-validation: `train_and_score` on the demonstrations
    outside fold `fold` of `fold_split(len, folds, seed)`, scored on the fold's own."""
    held = fold_split(len(demos.trajectories), folds, seed)[fold]
    kept = np.setdiff1d(np.arange(len(demos.trajectories)), held)
    scored = train_and_score(
        demos.subset(kept),
        demos.subset(held),
        schedule=schedule,
        seed=seed,
        config=config,
        progress=progress,
        desc=f"CVAE_traj fold {fold + 1}/{folds}",
    )
    return {"fold": fold, **scored}


def pool_folds(folds: list[dict]) -> dict:
    """The folds' errors on their unseen demonstrations, pooled over every demonstration
    (each fold's RMSE weighted by its number of demonstrations), and the worst fold's."""
    counts = np.array([f["unseen"]["demonstrations"] for f in folds], dtype=float)
    out = {"demonstrations": int(counts.sum())}
    for decoded in ("reconstruction", "z_mean"):
        for key in ("position_rmse_m", "force_rmse_n"):
            values = np.array([f["unseen"][decoded][key] for f in folds])
            out[f"{decoded}_{key}"] = float(np.sqrt(np.sum(counts * values**2) / counts.sum()))
            out[f"{decoded}_{key}_worst_fold"] = float(values.max())
    for figure in ("train", "heldout_rotations"):
        for key in ("position_rmse_m", "force_rmse_n"):
            out[f"{figure}_{key}_mean"] = float(np.mean([f[figure][key] for f in folds]))
    return out


def force_change_range(demos) -> list[float]:
    """[min, max] of the demonstrations' force change from start to end [N]: the force
    of the labels x^traj'_N the decoder is trained on (the trajectories start at 0)."""
    dfz = np.asarray(demos.trajectories)[:, -1, 2]
    return [float(dfz.min()), float(dfz.max())]


def schedule_dict(s: Schedule) -> dict:
    return asdict(s)
