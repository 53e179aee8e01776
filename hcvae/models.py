"""The two networks of the paper (Table I), as pure `nn.Module`s that know nothing of
recordings, normalisation or Drake.

- `StrokeOrderVAE` is the paper's VAE_point: a letter's sequence of M stroke (start, end)
  points with force, x^p_m of eq. (1), through a 1 x 64 LSTM encoder and decoder and a
  6-dimensional z.
- `TouchCVAE` is the paper's CVAE_traj: one stroke's offset trajectory x^traj'_n, n = 1..N
  (eq. 4), conditioned on its offset end point x^traj'_N, which both the encoder and the
  decoder receive; 2 x 256 LSTMs and a 3-dimensional z.

Both follow the usual VAE vocabulary: `encode`, `reparameterize`, `decode`, `forward`;
`kl_divergence` is eq. (3).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class StrokeOrderVAEConfig:
    """Args:
    num_strokes: M, the letter's number of strokes.
    point_dim: channels of one stroke: (x, y, fz) at start and end.
    hidden: LSTM units (Table I: 64).
    layers: LSTM layers (Table I: 1).
    latent_dim: dimension of z_point (Table I: 6).
    fnn_hidden: width of the tanh FNN between the LSTM and z.
    """

    num_strokes: int
    point_dim: int = 6  # (x, y, fz) start + (x, y, fz) end
    hidden: int = 64  # Table I
    layers: int = 1  # Table I
    latent_dim: int = 6  # Table I
    fnn_hidden: int = 64  # tanh FNN (Table I: "FNN2 activation function tanh")

    def __post_init__(self):
        for name in ("num_strokes", "point_dim", "hidden", "layers", "latent_dim", "fnn_hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> StrokeOrderVAEConfig:
        return cls(**d)


@dataclass(frozen=True)
class TouchCVAEConfig:
    """Args:
    seq_len: N, samples per stroke (the paper's 100).
    channels: (x, y, fz) of the offset trajectory.
    hidden: LSTM units (Table I: 256). The shipped recipe trains the demonstrator's
        touches with 128 and `decoder_chord_frame` (`hcvae.pipeline.SHIPPED_TOUCH_CONFIG`).
    layers: LSTM layers (Table I: 2).
    latent_dim: dimension of z_traj (Table I: 3).
    fnn_hidden: width of the tanh FNNs.
    chord_residual: the decoder predicts the deviation from the straight chord
        label * n / (N - 1), so that the end point follows the label exactly where the
        network predicts zero deviation. It changes no layer of Table I.
    time_features: the decoder sees the time index tau = n / (N - 1) and, for k up to
        this number, sin and cos of 2 pi k tau (a positional encoding, so that the LSTM
        need not build the touch's oscillation from a ramp). 0 gives tau alone.
    encoder_chord_frame: the encoder reads the stroke in its own frame: the deviation
        from the chord along and across it, the force, and the label's length and end
        force. The stroke's direction, which the label already gives the decoder, is then
        no longer the largest variation the encoder sees, and z is free to hold the
        touch's style (tempo, amplitude, pressure). Needs channels == 3 (x, y, fz).
        Without it the encoder learned nothing in minutes of training (z unused).
    latent_batchnorm: batch normalisation, without affine parameters, of the posterior
        mean (BN-VAE, Zhu et al. 2020): the mean's spread over a batch is held at 1, so
        the KL of eq. (3) cannot reach 0 and the posterior cannot collapse.
    encoder_frames_per_step: samples that one step of the encoder's LSTM reads, side by
        side: Tacotron's reduction factor (Wang et al. 2017), on the encoder only. 1 is
        Table I, one step a sample. At r the encoder runs N / r steps of the same LSTM
        (the decoder, which writes the touch, keeps one step a sample: at 2 or more
        samples a step it missed the position target). N must be a multiple of it. The shipped recipe trains with 10 (`hcvae.pipeline.SHIPPED_TOUCH_CONFIG`).
    decoder_layers: the decoder's LSTM layers; None gives `layers` (Table I: 2 each
        way). The encoder keeps `layers`. One decoder layer trains faster but missed the
        targets.
    decoder_chord_frame: the decoder writes the stroke in its own frame, as the encoder
        reads it: it is shown the label's invariants (chord length and end force) instead
        of the label, writes the deviation along and across the chord and the force, and
        that is rotated onto the label's direction. The decoder is then equivariant to a
        rotation of the stroke by construction, which is what the rotation augmentation
        of Sec. II-C teaches it from the data (the paper rotates one direction's
        demonstrations into all 18). It changes no layer of Table I, only the first
        layers' input width (the label's 3 numbers become 2). With 24 time features it
        fits about twice as well as Table I's decoder at the same steps, and at 128 LSTM
        units still better than Table I's at 256: the shipped recipe's network
        (docs/DESIGN.md, "Models").
    """

    seq_len: int = 100  # N
    channels: int = 3  # x, y, fz
    hidden: int = 256  # Table I
    layers: int = 2  # Table I
    latent_dim: int = 3  # Table I
    fnn_hidden: int = 128
    chord_residual: bool = True
    time_features: int = 8  # sin/cos of 2*pi*k*tau, k = 1..8, beside tau in the decoder input
    encoder_chord_frame: bool = True
    latent_batchnorm: bool = True
    encoder_frames_per_step: int = 1  # Table I
    decoder_layers: int | None = None  # None: `layers` (Table I)
    decoder_chord_frame: bool = False

    # what checkpoints written before a field existed were trained with
    LEGACY_DEFAULTS = {"encoder_chord_frame": False, "latent_batchnorm": False}

    def __post_init__(self):
        names = ("seq_len", "channels", "hidden", "layers", "latent_dim", "fnn_hidden")
        for name in (*names, "encoder_frames_per_step", "decoder_layers"):
            value = getattr(self, name)
            if value is None and name == "decoder_layers":  # as deep as the encoder
                continue
            if not isinstance(value, int) or isinstance(value, bool):
                raise ValueError(f"{name} must be an integer, got {value!r}")
            if value < 1:
                raise ValueError(f"{name} must be >= 1, got {value}")
        if self.time_features < 0:
            raise ValueError(f"time_features must be >= 0, got {self.time_features}")
        if self.seq_len < 2:
            raise ValueError("seq_len must be >= 2")
        if self.seq_len % self.encoder_frames_per_step:
            raise ValueError(
                f"seq_len {self.seq_len} is not a multiple of encoder_frames_per_step "
                f"{self.encoder_frames_per_step}"
            )
        for flag in ("encoder_chord_frame", "decoder_chord_frame"):
            if getattr(self, flag) and self.channels != 3:
                raise ValueError(f"{flag} needs channels == 3 (x, y, fz)")

    @property
    def decoder_depth(self) -> int:
        """The decoder's LSTM layers."""
        return self.layers if self.decoder_layers is None else self.decoder_layers

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> TouchCVAEConfig:
        return cls(**{**cls.LEGACY_DEFAULTS, **d})


def kl_per_dimension(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """The terms of eq. (3), one per latent dimension, with a loss's sign: (B, J)."""
    return -0.5 * (1 + logvar - mu.pow(2) - logvar.exp())


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """Eq. (3) with the sign that makes it a loss: KL(q(z|x) || N(0, I)) per sample, (B,).

    The paper writes L_KL = 1/2 sum_j (1 + ln sigma^2 - mu^2 - sigma^2) and subtracts it;
    this returns -L_KL, so that losses add it.
    """
    return kl_per_dimension(mu, logvar).sum(dim=-1)


def reparameterize(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    return mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)


def _fnn(inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, hidden), nn.Tanh(), nn.Linear(hidden, out))


class StrokeOrderVAE(nn.Module):
    """VAE_point: a letter's stroke order as a sequence of M (start, end) points."""

    def __init__(self, config: StrokeOrderVAEConfig):
        super().__init__()
        self.config = c = config
        self.encoder = nn.LSTM(c.point_dim, c.hidden, c.layers, batch_first=True)
        self.to_latent = _fnn(c.hidden, c.fnn_hidden, 2 * c.latent_dim)
        self.from_latent = _fnn(c.latent_dim, c.fnn_hidden, 2 * c.layers * c.hidden)
        self.decoder = nn.LSTM(c.latent_dim + 1, c.hidden, c.layers, batch_first=True)
        self.head = nn.Linear(c.hidden, c.point_dim)

    def encode(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x: (B, M, 6) -> mu, logvar: (B, J)."""
        _, (h, _) = self.encoder(x)
        mu, logvar = self.to_latent(h[-1]).chunk(2, dim=-1)
        return mu, logvar

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """z: (B, J) -> (B, M, 6)."""
        c = self.config
        b = z.shape[0]
        h0, c0 = self.from_latent(z).view(b, 2, c.layers, c.hidden).permute(1, 2, 0, 3)
        step = torch.linspace(0, 1, c.num_strokes, device=z.device)
        inp = torch.cat(
            [z[:, None].expand(b, c.num_strokes, -1), step.expand(b, -1)[..., None]], -1
        )
        out, _ = self.decoder(inp, (h0.contiguous(), c0.contiguous()))  # (B, M, H)
        return self.head(out)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mu, logvar = self.encode(x)
        return self.decode(reparameterize(mu, logvar) if self.training else mu), mu, logvar


class TouchCVAE(nn.Module):
    """CVAE_traj: a stroke's touch, conditioned on its offset end point (the label)."""

    def __init__(self, config: TouchCVAEConfig):
        super().__init__()
        self.config = c = config
        n_label = 2 if c.encoder_chord_frame else c.channels  # label as the encoder sees it
        frames = c.encoder_frames_per_step
        self.encoder = nn.LSTM(frames * c.channels + n_label, c.hidden, c.layers, batch_first=True)
        self.to_latent = _fnn(c.hidden + n_label, c.fnn_hidden, 2 * c.latent_dim)
        self.latent_norm = (
            nn.BatchNorm1d(c.latent_dim, affine=False) if c.latent_batchnorm else nn.Identity()
        )
        depth = c.decoder_depth
        n_cond = c.latent_dim + (2 if c.decoder_chord_frame else c.channels)  # z and label
        self.from_latent = _fnn(n_cond, c.fnn_hidden, 2 * depth * c.hidden)
        n_time = 1 + 2 * c.time_features
        self.decoder = nn.LSTM(n_cond + n_time, c.hidden, depth, batch_first=True)
        self.head = nn.Linear(c.hidden, c.channels)
        tau = torch.linspace(0, 1, c.seq_len)
        k = torch.arange(1, c.time_features + 1, dtype=torch.float32)
        angle = 2 * torch.pi * tau[:, None] * k  # (N, K)
        time = torch.cat([tau[:, None], torch.sin(angle), torch.cos(angle)], dim=-1)  # (N, 1+2K)
        self.register_buffer("tau", tau, persistent=False)
        self.register_buffer("time", time, persistent=False)

    @staticmethod
    def chord_direction(label: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The label's chord length (B, 1) and unit direction (B, 2)."""
        length = label[:, :2].norm(dim=-1, keepdim=True)
        # a zero-length label has no direction; any frame will do
        unit_x = torch.zeros_like(label[:, :2])
        unit_x[:, 0] = 1.0
        return length, torch.where(length > 1e-6, label[:, :2] / length.clamp_min(1e-6), unit_x)

    def chord_frame(
        self, x: torch.Tensor, label: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, N, 3) in the stroke's own frame, and the label's invariants (B, 2).

        Returns ((along, across) deviation from the chord label * tau, fz) per sample, and
        (chord length, end force): nothing that changes when the stroke is rotated.
        """
        length, d = self.chord_direction(label)
        dev = x[..., :2] - self.tau[None, :, None] * label[:, None, :2]
        along = (dev * d[:, None]).sum(-1)
        across = dev[..., 1] * d[:, None, 0] - dev[..., 0] * d[:, None, 1]
        invariants = torch.cat([length, label[:, 2:3]], dim=-1)
        return torch.stack([along, across, x[..., 2]], dim=-1), invariants

    def encode(self, x: torch.Tensor, label: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x: (B, N, C), label: (B, C) -> mu, logvar: (B, J)."""
        b, n, _ = x.shape
        if self.config.encoder_chord_frame:
            x, label = self.chord_frame(x, label)
        steps = n // self.config.encoder_frames_per_step
        x = x.reshape(b, steps, -1)  # each step's samples side by side, in time order
        inp = torch.cat([x, label[:, None].expand(b, steps, -1)], dim=-1)
        _, (h, _) = self.encoder(inp)
        mu, logvar = self.to_latent(torch.cat([h[-1], label], -1)).float().chunk(2, dim=-1)
        return self.latent_norm(mu), logvar

    def decode(self, z: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
        """z: (B, J), label: (B, C) -> (B, N, C)."""
        c = self.config
        b = z.shape[0]
        if c.decoder_chord_frame:  # the label's invariants: chord length and end force
            length, d = self.chord_direction(label)
            zl = torch.cat([z, length, label[:, 2:3]], dim=-1)
        else:
            zl = torch.cat([z, label], dim=-1)
        h0, c0 = self.from_latent(zl).view(b, 2, c.decoder_depth, c.hidden).permute(1, 2, 0, 3)
        time = self.time.expand(b, -1, -1)  # (B, N, 1 + 2K)
        inp = torch.cat([zl[:, None].expand(b, c.seq_len, -1), time], dim=-1)
        out, _ = self.decoder(inp, (h0.contiguous(), c0.contiguous()))  # (B, N, H)
        y = self.head(out).float()
        if c.decoder_chord_frame:  # (along, across) onto the label's direction
            dx, dy = d[:, None, 0:1].float(), d[:, None, 1:2].float()
            along, across = y[..., 0:1], y[..., 1:2]
            y = torch.cat([along * dx - across * dy, along * dy + across * dx, y[..., 2:]], -1)
        if c.chord_residual:
            y = y + self.tau[None, :, None] * label[:, None].float()
        return y

    def forward(
        self, x: torch.Tensor, label: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mu, logvar = self.encode(x, label)
        z = reparameterize(mu, logvar) if self.training else mu
        return self.decode(z, label), mu, logvar
