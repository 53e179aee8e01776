"""Train VAE_point (stroke order) and CVAE_traj (touch) models.

The same as the installed `hcvae-train` entry point (`hcvae_app/commands/train.py`); run with
`--help` for its options.
"""

from hcvae_app.commands.train import entry

if __name__ == "__main__":
    entry()
