"""The data report of a folder of recordings.

The same as the installed `hcvae-inspect` entry point (`hcvae_app/commands/inspect_data.py`);
run with `--help` for its options.
"""

import sys

from hcvae_app.commands.inspect_data import main

if __name__ == "__main__":
    sys.exit(main())
