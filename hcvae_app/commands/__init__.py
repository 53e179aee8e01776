"""The command-line tools: each module's ``main()`` parses its arguments and calls one
library function. Installed as the ``hcvae-*`` entry points (pyproject.toml); the scripts
in ``tools/`` call the same ``main()``."""
