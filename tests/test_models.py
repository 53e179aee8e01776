"""Model level: shapes, eq. (3) against a hand computation, conditioning."""

import math

import numpy as np
import pytest
import torch

from hcvae.models import (
    StrokeOrderVAE,
    StrokeOrderVAEConfig,
    TouchCVAE,
    TouchCVAEConfig,
    kl_divergence,
)


def test_table_one_defaults():
    p, t = StrokeOrderVAEConfig(num_strokes=3), TouchCVAEConfig()
    assert (p.layers, p.hidden, p.latent_dim) == (1, 64, 6)
    assert (t.layers, t.hidden, t.latent_dim, t.seq_len) == (2, 256, 3, 100)
    assert isinstance(StrokeOrderVAE(p).to_latent[1], torch.nn.Tanh)


def test_shapes():
    dut = StrokeOrderVAE(StrokeOrderVAEConfig(num_strokes=4))
    x = torch.randn(5, 4, 6)
    x_hat, mu, logvar = dut(x)
    assert x_hat.shape == (5, 4, 6) and mu.shape == (5, 6) and logvar.shape == (5, 6)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=32, seq_len=100))
    x = torch.randn(7, 100, 3)
    y, mu, logvar = cvae(x, x[:, -1])
    assert y.shape == (7, 100, 3) and mu.shape == (7, 3)
    assert cvae.decode(torch.zeros(2, 3), torch.randn(2, 3)).shape == (2, 100, 3)


def test_kl_matches_a_hand_computation():
    mu = torch.tensor([[0.5, -1.0, 0.0]])
    logvar = torch.tensor([[0.0, math.log(0.25), math.log(2.0)]])
    # eq. (3): L_KL = 1/2 sum(1 + ln s^2 - mu^2 - s^2); the loss is -L_KL
    by_hand = -0.5 * (
        (1 + 0 - 0.25 - 1) + (1 + math.log(0.25) - 1 - 0.25) + (1 + math.log(2) - 0 - 2)
    )
    assert kl_divergence(mu, logvar).item() == pytest.approx(by_hand, rel=1e-6)
    assert kl_divergence(torch.zeros(1, 3), torch.zeros(1, 3)).item() == 0.0
    # the term training minimises (eq. 3 with free bits) is the same computation
    from hcvae.training import _kl_term

    assert _kl_term(mu, logvar, free_bits=0.0).item() == pytest.approx(by_hand, rel=1e-6)
    per_dim = [
        -0.5 * (1 + 0 - 0.25 - 1),
        -0.5 * (1 + math.log(0.25) - 1 - 0.25),
        -0.5 * (1 + math.log(2) - 2),
    ]
    floored = _kl_term(mu, logvar, free_bits=1.0).item()
    assert floored == pytest.approx(sum(max(v, 1.0) for v in per_dim), rel=1e-6)


def test_decoder_is_conditioned_on_the_label():
    torch.manual_seed(0)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=16)).eval()
    z = torch.zeros(1, 3)
    a = cvae.decode(z, torch.tensor([[1.0, 0.0, 0.0]]))
    b = cvae.decode(z, torch.tensor([[0.0, 2.0, 0.0]]))
    assert not torch.allclose(a, b)
    # with the chord residual, the label enters linearly along tau
    no_res = TouchCVAE(TouchCVAEConfig(hidden=16, chord_residual=False))
    no_res.load_state_dict(cvae.state_dict())
    label = torch.tensor([[1.0, 0.5, 0.2]])
    diff = cvae.decode(z, label) - no_res.decode(z, label)
    np.testing.assert_allclose(
        diff[0].detach().numpy(), (torch.linspace(0, 1, 100)[:, None] * label).numpy(), atol=1e-6
    )


def test_config_validation():
    with pytest.raises(ValueError):
        StrokeOrderVAEConfig(num_strokes=0)
    with pytest.raises(ValueError):
        TouchCVAEConfig(latent_dim=0)


def _rotate(a: torch.Tensor, angle: float) -> torch.Tensor:
    c, s = math.cos(angle), math.sin(angle)
    xy = a[..., :2] @ torch.tensor([[c, s], [-s, c]])
    return torch.cat([xy, a[..., 2:]], dim=-1)


def test_encoder_reads_the_stroke_in_its_own_frame():
    """Rotating a stroke and its label leaves z unchanged: z holds the touch, not the
    direction (which the label gives the decoder)."""
    torch.manual_seed(0)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=16)).eval()
    tau = torch.linspace(0, 1, 100)
    x = torch.stack([2 * tau, 0.1 * torch.sin(12 * tau), 1 + 0.1 * tau], -1)[None]
    x = torch.cat([x, x * torch.tensor([0.7, 1.3, 0.9])])  # two different strokes
    mu, logvar = cvae.encode(x, x[:, -1])
    xr = _rotate(x, 1.1)
    mu_r, logvar_r = cvae.encode(xr, xr[:, -1])
    torch.testing.assert_close(mu_r, mu, atol=1e-5, rtol=0)
    torch.testing.assert_close(logvar_r, logvar, atol=1e-5, rtol=0)
    assert not torch.allclose(mu[0], mu[1])  # yet it does see the stroke
    legacy = TouchCVAE(TouchCVAEConfig(hidden=16, encoder_chord_frame=False)).eval()
    mu_l, _ = legacy.encode(x, x[:, -1])
    assert not torch.allclose(legacy.encode(xr, xr[:, -1])[0], mu_l, atol=1e-3)


def test_latent_batchnorm_keeps_the_posterior_mean_spread():
    """BN-VAE: in training the posterior mean has unit spread over a batch, whatever the
    scale of the encoder's output, so the KL of eq. (3) is bounded away from 0."""
    torch.manual_seed(0)
    x = torch.randn(32, 100, 3)
    for gain in (0.3, 3.0):
        cvae = TouchCVAE(TouchCVAEConfig(hidden=16)).train()
        with torch.no_grad():
            cvae.to_latent[-1].weight.mul_(gain)
        mu, logvar = cvae.encode(x, x[:, -1])
        np.testing.assert_allclose(mu.std(0, unbiased=False).detach().numpy(), 1.0, atol=0.05)
        # E[mu^2] = 1 per dimension: at least 0.5 nats each, whatever the variance
        assert kl_divergence(mu, torch.zeros_like(logvar)).mean() >= 1.5 - 0.1
    plain = TouchCVAE(TouchCVAEConfig(hidden=16, latent_batchnorm=False)).train()
    assert isinstance(plain.latent_norm, torch.nn.Identity)


def test_config_of_an_older_checkpoint_keeps_its_architecture():
    d = TouchCVAEConfig().to_dict()
    for key in TouchCVAEConfig.LEGACY_DEFAULTS:
        del d[key]
    old = TouchCVAEConfig.from_dict(d)
    assert not old.encoder_chord_frame and not old.latent_batchnorm
    assert TouchCVAEConfig.from_dict(TouchCVAEConfig().to_dict()) == TouchCVAEConfig()
    with pytest.raises(ValueError, match="channels == 3"):
        TouchCVAEConfig(channels=2)


def test_the_encoder_can_read_several_samples_a_step():
    """encoder_frames_per_step = r: the encoder's LSTM runs N / r steps, each reading r
    consecutive samples; the decoder still writes one sample a step. The posterior is the
    same function of the stroke whatever the batch, and a stroke that differs only in its
    last samples gets another posterior (every sample is read)."""
    assert TouchCVAEConfig().encoder_frames_per_step == 1  # Table I
    torch.manual_seed(0)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=16, encoder_frames_per_step=10)).eval()
    assert cvae.encoder.input_size == 10 * 3 + 2 and cvae.decoder.hidden_size == 16
    x = torch.randn(4, 100, 3)
    mu, logvar = cvae.encode(x, x[:, -1])
    assert mu.shape == (4, 3) and logvar.shape == (4, 3)
    one, _ = cvae.encode(x[2:3], x[2:3, -1])
    assert torch.allclose(one, mu[2:3], atol=1e-6)
    late = x.clone()
    late[:, 95:99] += 0.5  # the last step's samples, the end point (the label) unchanged
    assert not torch.allclose(cvae.encode(late, late[:, -1])[0], mu, atol=1e-4)
    assert cvae(x, x[:, -1])[0].shape == (4, 100, 3)
    for bad, match in [(3, "not a multiple"), (0, ">= 1"), (2.5, "an integer"), (True, "integer")]:
        with pytest.raises(ValueError, match=match):
            TouchCVAEConfig(encoder_frames_per_step=bad)
    # a checkpoint written before the field existed was trained at one sample a step
    legacy = TouchCVAEConfig().to_dict()
    del legacy["encoder_frames_per_step"]
    assert TouchCVAEConfig.from_dict(legacy).encoder_frames_per_step == 1


def test_the_decoder_may_have_fewer_layers_than_the_encoder():
    """decoder_layers: the decoder's LSTM depth, its initial state sized to it; the
    encoder keeps `layers`. None (the default, and every checkpoint written before the
    field existed) is Table I's: the decoder as deep as the encoder."""
    assert TouchCVAEConfig().decoder_layers is None and TouchCVAEConfig().decoder_depth == 2
    torch.manual_seed(0)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=16, decoder_layers=1)).eval()
    assert (cvae.encoder.num_layers, cvae.decoder.num_layers) == (2, 1)
    assert cvae.from_latent[-1].out_features == 2 * 1 * 16  # (h0, c0) of one layer
    x = torch.randn(4, 100, 3)
    y, mu, _ = cvae(x, x[:, -1])
    assert y.shape == (4, 100, 3) and mu.shape == (4, 3)
    # the decoder's output depends on z through its initial state and its input
    z = torch.zeros(4, 3)
    assert not torch.allclose(cvae.decode(z, x[:, -1]), cvae.decode(z + 1, x[:, -1]))
    deep = TouchCVAE(TouchCVAEConfig(hidden=16, decoder_layers=3))
    assert (deep.encoder.num_layers, deep.decoder.num_layers) == (2, 3)
    for bad, match in [(0, ">= 1"), (1.0, "integer"), (True, "integer"), ("1", "integer")]:
        with pytest.raises(ValueError, match=match):
            TouchCVAEConfig(decoder_layers=bad)
    legacy = TouchCVAEConfig().to_dict()
    del legacy["decoder_layers"]
    assert TouchCVAEConfig.from_dict(legacy).decoder_depth == 2


def test_the_decoder_may_write_the_stroke_in_its_own_frame():
    """decoder_chord_frame: the decoder sees the label's invariants only and writes the
    stroke along and across its chord, so that a rotated label gives the rotated stroke,
    with the same force, and the end point still follows the label (chord residual)."""
    assert not TouchCVAEConfig().decoder_chord_frame  # Table I's decoder by default
    torch.manual_seed(0)
    cvae = TouchCVAE(TouchCVAEConfig(hidden=16, decoder_chord_frame=True)).eval()
    assert cvae.decoder.input_size == 3 + 2 + 17 and cvae.from_latent[0].in_features == 5
    label = torch.tensor([[1.5, 0.4, 0.2], [0.0, 0.0, -0.1], [-0.3, 2.0, 0.0]])
    z = torch.randn(3, 3)
    with torch.no_grad():
        y = cvae.decode(z, label)
        for angle in (0.7, -2.4):
            y_r = cvae.decode(z, _rotate(label[:, None], angle)[:, 0])
            torch.testing.assert_close(y_r[::2], _rotate(y, angle)[::2], atol=1e-5, rtol=0)
        legacy = TouchCVAE(TouchCVAEConfig(hidden=16)).eval()
        y_l = legacy.decode(z, label)
        assert not torch.allclose(
            legacy.decode(z, _rotate(label[:, None], 0.7)[:, 0]), _rotate(y_l, 0.7), atol=1e-3
        )
    # the zero-length label has no direction to rotate with; it is still decoded
    assert torch.isfinite(y[1]).all()
    # the stroke is seen: another z or another chord length gives another stroke
    assert not torch.allclose(cvae.decode(z + 1, label), y, atol=1e-4)
    assert not torch.allclose(cvae.decode(z, 1.5 * label), 1.5 * y, atol=1e-3)
    with pytest.raises(ValueError, match="decoder_chord_frame needs channels == 3"):
        TouchCVAEConfig(channels=2, encoder_chord_frame=False, decoder_chord_frame=True)
    legacy_dict = TouchCVAEConfig().to_dict()
    del legacy_dict["decoder_chord_frame"]
    assert not TouchCVAEConfig.from_dict(legacy_dict).decoder_chord_frame
