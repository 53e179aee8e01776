"""Checkpoints: exact round trip, half precision, and refusal of unsafe or broken files."""

import numpy as np
import pytest
import torch

from hcvae.adapters import TouchModel
from hcvae.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from hcvae.models import StrokeOrderVAE, StrokeOrderVAEConfig, TouchCVAE, TouchCVAEConfig
from hcvae.registry import PRETRAINED_DIR

TOUCH_NORM = {
    "scale": [0.01, 0.01, 0.5],
    "duration_fit": [0.1, 5.0],
    "length_range_m": [0.01, 0.03],
}
META = dict(
    normalization={"mean": [0.0] * 6, "scale": [1.0] * 6},
    latent={"mean": [0.0] * 6, "cov": np.eye(6).tolist()},
    provenance={"seed": 0},
)


def _model():
    torch.manual_seed(3)
    return StrokeOrderVAE(StrokeOrderVAEConfig(num_strokes=3))


def test_round_trip_is_bit_exact(tmp_path):
    dut = _model()
    save_checkpoint(tmp_path / "m.pt", model=dut, kind="stroke_order", name="A", **META)
    ck = load_checkpoint(tmp_path / "m.pt")
    assert ck.model.config == dut.config and ck.name == "A"
    for (k, a), (_, b) in zip(dut.state_dict().items(), ck.model.state_dict().items(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0, msg=k)


class Payload:
    def __reduce__(self):
        return (print, ("this would run",))


def test_a_pickled_object_is_refused(tmp_path):
    path = tmp_path / "evil.pt"
    torch.save(
        {"format_version": 1, "kind": "stroke_order", "state_dict": {}, "x": Payload()}, path
    )
    with pytest.raises(CheckpointError, match="refused"):
        load_checkpoint(path)


def test_corrupt_truncated_and_mismatched(tmp_path):
    dut = _model()
    good = tmp_path / "good.pt"
    save_checkpoint(good, model=dut, kind="stroke_order", name="A", **META)
    data = good.read_bytes()
    (tmp_path / "trunc.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(tmp_path / "trunc.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError):
        load_checkpoint(tmp_path / "junk.pt")
    payload = torch.load(good, weights_only=True)
    payload["config"]["hidden"] = 32  # weights of 64 units, config of 32
    torch.save(payload, tmp_path / "mismatch.pt")
    with pytest.raises(CheckpointError, match="do not match"):
        load_checkpoint(tmp_path / "mismatch.pt")
    payload["format_version"] = 99
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(CheckpointError, match="format version 99"):
        load_checkpoint(tmp_path / "future.pt")
    with pytest.raises(CheckpointError, match="no such"):
        load_checkpoint(tmp_path / "missing.pt")


def test_an_interrupted_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "m.pt"
    save_checkpoint(path, model=_model(), kind="stroke_order", name="A", **META)
    before = path.read_bytes()

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("hcvae_common.atomic.os.replace", boom)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, model=_model(), kind="stroke_order", name="B", **META)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.pt"]


def test_half_precision_storage_keeps_the_outputs(tmp_path):
    """fp32 weights stored in fp16 decode the same touch within 0.05 mm and 0.01 N."""
    shipped = TouchModel(load_checkpoint(PRETRAINED_DIR / "touch_pen-short.pt"))
    net = TouchCVAE(TouchCVAEConfig(**shipped.net.config.to_dict()))
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():  # full fp32 weights: the shipped ones plus sub-fp16 detail
        for (_, p), (_, q) in zip(
            net.named_parameters(), shipped.net.named_parameters(), strict=True
        ):
            p.copy_(q * (1 + 1e-3 * torch.randn(q.shape, generator=gen)))
    net.eval()
    ck = shipped.checkpoint
    save_checkpoint(
        tmp_path / "h.pt",
        model=net,
        kind="touch",
        name="x",
        normalization=ck.normalization,
        latent=ck.latent,
        provenance={},
        half=True,
    )
    half = TouchModel(load_checkpoint(tmp_path / "h.pt"))
    full = TouchModel(ck)
    full.net = net
    labels = np.array([[0.02, 0.0, 0.0], [0.0, -0.015, 0.05], [0.01, 0.012, -0.02]])
    err = half.decode(labels) - full.decode(labels)
    assert np.abs(err[..., :2]).max() < 5e-5
    assert np.abs(err[..., 2]).max() < 0.01


def test_checkpoint_stores_plain_data_only(tmp_path):
    save_checkpoint(
        tmp_path / "m.pt",
        model=_model(),
        kind="stroke_order",
        name="A",
        normalization={"mean": np.zeros(6), "scale": np.ones(6)},
        latent={"mean": np.zeros(6), "cov": np.eye(6)},
        provenance={"n": np.int64(3)},
    )
    with open(tmp_path / "m.pt", "rb") as f:
        assert f.read(2) == b"PK"  # torch's zip format
    ck = load_checkpoint(tmp_path / "m.pt")
    assert ck.provenance == {"n": 3} and isinstance(ck.normalization["mean"], list)


def test_touch_round_trip_keeps_the_latent_norm_statistics(tmp_path):
    torch.manual_seed(4)
    dut = TouchCVAE(TouchCVAEConfig(hidden=16)).train()
    x = torch.randn(8, 100, 3)
    dut(x, x[:, -1])  # moves the latent BatchNorm's running statistics off their defaults
    dut.eval()
    meta = dict(
        META, latent={"mean": [0.0] * 3, "cov": np.eye(3).tolist()}, normalization=TOUCH_NORM
    )
    save_checkpoint(tmp_path / "t.pt", model=dut, kind="touch", name="pen-short", **meta)
    ck = load_checkpoint(tmp_path / "t.pt")
    for (k, a), (_, b) in zip(dut.state_dict().items(), ck.model.state_dict().items(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0, msg=k)
    assert ck.model.latent_norm.num_batches_tracked.dtype == torch.int64
    with torch.no_grad():
        torch.testing.assert_close(ck.model(x, x[:, -1])[0], dut(x, x[:, -1])[0])


@pytest.mark.parametrize(
    "kind, edit, words",
    [
        (
            "touch",
            lambda p: p["normalization"].update(scale=[0.01]),
            "normalization.scale has shape [1], its config needs [3]",
        ),
        ("touch", lambda p: p["latent"].update(mean=[float("nan")] * 3), "latent.mean holds NaN"),
        (
            "touch",
            lambda p: p["latent"].update(cov=[[1.0, 0.0], [0.0, 1.0]]),
            "latent.cov has shape [2, 2]",
        ),
        (
            "touch",
            lambda p: p["normalization"].update(length_range_m=[0.03, 0.01]),
            "length_range_m",
        ),
        (
            "touch",
            lambda p: p["normalization"].pop("duration_fit"),
            "normalization.duration_fit is missing",
        ),
        (
            "point",
            lambda p: p["normalization"].update(scale=[0.0] * 6),
            "normalization.scale must be positive",
        ),
        (
            "point",
            lambda p: p["normalization"].update(lines_per_stroke=[1]),
            "lines_per_stroke [1] does not make",
        ),
        (
            "point",
            lambda p: p["state_dict"][next(iter(p["state_dict"]))].fill_(float("inf")),
            "holds NaN or infinite weights",
        ),
    ],
)
def test_a_checkpoint_is_checked_against_its_config(tmp_path, kind, edit, words):
    """A checkpoint whose normalisation, latent statistics or weights do not fit its
    config is refused in one line naming the file and the field (not drawn with the wrong
    force)."""
    from hcvae.registry import PRETRAINED_DIR

    name = "touch_pen-short.pt" if kind == "touch" else "point_A.pt"
    payload = torch.load(PRETRAINED_DIR / name, weights_only=True)
    edit(payload)
    path = tmp_path / name
    torch.save(payload, path)
    with pytest.raises(CheckpointError) as e:
        load_checkpoint(path)
    message = str(e.value)
    assert message.startswith(f"{path}: ") and words in message and "\n" not in message


def test_a_broken_touch_checkpoint_stops_a_run_in_one_line(tmp_path, capsys):
    from hcvae.registry import PRETRAINED_DIR
    from hcvae_app.commands.run_diagram import main

    payload = torch.load(PRETRAINED_DIR / "touch_pen-short.pt", weights_only=True)
    payload["normalization"]["scale"] = payload["normalization"]["scale"][:1]
    torch.save(payload, tmp_path / "touch_pen-short.pt")
    out = tmp_path / "run"
    assert main(["--char", "I", "--models", str(tmp_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "normalization.scale has shape [1]" in err[0], err
    assert not out.exists()
