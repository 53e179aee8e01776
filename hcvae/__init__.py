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
    "UnknownModelError": "hcvae.registry",
    "available_letters": "hcvae.registry",
    "available_touches": "hcvae.registry",
    "stroke_order_model": "hcvae.registry",
    "touch_model": "hcvae.registry",
    "generate_letter": "hcvae.generate",
    "hierarchical_decode": "hcvae.decode",
    "latents_for_seed": "hcvae.decode",
    "stroke_pieces": "hcvae.decode",
    "to_robot_command": "hcvae.robot_command",
}
__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports("hcvae", _EXPORTS)
