"""Train VAE_point (stroke order) and CVAE_traj (touch) models.

The same as the installed `hcvae-train` entry point (`hcvae_app/commands/train.py`); run with
`--help` for its options.
"""

import sys

from hcvae_app.commands.train import main

if __name__ == "__main__":
    sys.exit(main())
