"""Draw the station diagram without simulating.

The same as the installed `hcvae-show-diagram` entry point (`hcvae_app/commands/show_diagram.py`); run with
`--help` for its options.
"""

import sys

from hcvae_app.commands.show_diagram import main

if __name__ == "__main__":
    sys.exit(main())
