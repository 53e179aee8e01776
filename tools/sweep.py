"""Run a grid of scenarios on Ray.

The same as the installed `hcvae-sweep` entry point (`hcvae_app/commands/sweep.py`); run
with `--help` for its options.
"""

from hcvae_app.commands.sweep import entry

if __name__ == "__main__":
    entry()
