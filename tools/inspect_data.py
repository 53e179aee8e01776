"""The data report of a folder of recordings.

The same as the installed `hcvae-inspect` entry point (`hcvae_app/commands/inspect_data.py`);
run with `--help` for its options.
"""

from hcvae_app.commands.inspect_data import entry

if __name__ == "__main__":
    entry()
