"""Import a pen tablet's or a robot's logs into the recording format.

The same as the installed `hcvae-import` entry point (`hcvae_app/commands/import_recordings.py`);
run with `--help` for its options.
"""

from hcvae_app.commands.import_recordings import entry

if __name__ == "__main__":
    entry()
