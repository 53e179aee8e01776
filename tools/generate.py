"""Generate a letter with the hierarchical CVAE and plot it, without simulating.

The same as the installed `hcvae-generate` entry point (`hcvae_app/commands/generate.py`); run with
`--help` for its options.
"""

from hcvae_app.commands.generate import entry

if __name__ == "__main__":
    entry()
