"""The studio (`hcvae-studio`, `hcvae_app/commands/studio.py`); run with `--help` for its
options."""

from hcvae_app.commands.studio import entry

if __name__ == "__main__":
    entry()
