"""Helpers shared by the learning package (`hcvae`), the Drake systems (`drake_systems`)
and the app (`hcvae_app`): atomic file writes, the command-line error convention and
figure saving. Nothing here imports torch or Drake."""
