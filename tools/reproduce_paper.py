"""Regenerate the paper's figures with measured numbers.

The same as the installed `hcvae-reproduce` entry point (`hcvae_app/commands/reproduce_paper.py`); run with
`--help` for its options.
"""

from hcvae_app.commands.reproduce_paper import entry

if __name__ == "__main__":
    entry()
