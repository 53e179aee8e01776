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
