"""Hierarchical CVAE for drawing and grinding trajectories (Aita et al.), in PyTorch.

No Drake here: `drake_systems` wraps these models as LeafSystems.
"""

from hcvae.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from hcvae.generate import (
    UnknownModelError,
    available_letters,
    available_touches,
    generate_letter,
    hierarchical_decode,
    latents_for_seed,
    stroke_order_model,
    stroke_pieces,
    to_robot_command,
    touch_model,
)
from hcvae.recording import RecordingError, load_recording, save_recording

__all__ = [
    "CheckpointError",
    "RecordingError",
    "UnknownModelError",
    "available_letters",
    "available_touches",
    "generate_letter",
    "hierarchical_decode",
    "latents_for_seed",
    "load_checkpoint",
    "load_recording",
    "save_checkpoint",
    "save_recording",
    "stroke_order_model",
    "stroke_pieces",
    "to_robot_command",
    "touch_model",
]
