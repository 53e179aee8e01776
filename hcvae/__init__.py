"""Hierarchical CVAE for drawing and grinding trajectories (Aita et al.), in PyTorch.

No Drake here: `drake_systems` wraps these models as LeafSystems.

The names below are imported on first use, so that a light module of the package
(`hcvae.tool` for a scenario's checks) does not load torch.
"""

from hcvae_common.lazy import lazy_exports

_EXPORTS = {
    "CheckpointError": "hcvae.checkpoint",
    "load_checkpoint": "hcvae.checkpoint",
    "save_checkpoint": "hcvae.checkpoint",
    "RecordingError": "hcvae.recording",
    "load_recording": "hcvae.recording",
    "save_recording": "hcvae.recording",
    **{
        name: "hcvae.generate"
        for name in (
            "UnknownModelError",
            "available_letters",
            "available_touches",
            "generate_letter",
            "hierarchical_decode",
            "latents_for_seed",
            "stroke_order_model",
            "stroke_pieces",
            "to_robot_command",
            "touch_model",
        )
    },
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports("hcvae", _EXPORTS)
