"""Draw the station diagram without simulating.

The same as the installed `hcvae-show-diagram` entry point (`hcvae_app/commands/show_diagram.py`); run with
`--help` for its options.
"""

from hcvae_app.commands.show_diagram import entry

if __name__ == "__main__":
    entry()
