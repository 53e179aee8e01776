"""The stand-in robot for the hardware path (`hcvae-hardware-sim`,
`hcvae_app/commands/hardware_sim.py`); run with `--help` for its options."""

from hcvae_app.commands.hardware_sim import entry

if __name__ == "__main__":
    entry()
