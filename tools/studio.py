"""The studio (`hcvae-studio`, `hcvae_app/commands/studio.py`); run with `--help` for its
options."""

import sys

from hcvae_app.commands.studio import main

if __name__ == "__main__":
    sys.exit(main())
