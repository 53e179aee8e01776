"""Write a letter on the simulated arm (the main job).

The same as the installed `hcvae-run` entry point (`hcvae_app/commands/run_diagram.py`); run with
`--help` for its options.
"""

import sys

from hcvae_app.commands.run_diagram import main

if __name__ == "__main__":
    sys.exit(main())
