"""Write a letter on the simulated arm (the main job).

The same as the installed `hcvae-run` entry point (`hcvae_app/commands/run_diagram.py`); run with
`--help` for its options.
"""

from hcvae_app.commands.run_diagram import entry

if __name__ == "__main__":
    entry()
