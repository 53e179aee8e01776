"""Regenerate the paper's figures with measured numbers.

The same as the installed `hcvae-reproduce` entry point (`hcvae_app/commands/reproduce_paper.py`); run with
`--help` for its options.
"""

import sys

from hcvae_app.commands.reproduce_paper import main

if __name__ == "__main__":
    sys.exit(main())
