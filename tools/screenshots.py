"""The README's pictures of the replay: 'A' with the short pen touch, and "HELLO WORLD",
each run by `hcvae-run` and its replay.html shot in headless Chromium at its end.

Usage: .venv/bin/python tools/screenshots.py [--out docs/figures]
(needs Chromium: Debian's `chromium`)
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from hcvae_app.browser import screenshot
from hcvae_common.atomic import atomic_write_bytes
from hcvae_common.cli import ArgumentParser

SHOTS = {  # picture: (hcvae-run's arguments, the replay's virtual time to shoot at [ms])
    "replay_A.png": (["--char", "A", "--touch", "short"], 20000),
    "replay_hello_world.png": (["--text", "HELLO WORLD", "--touch", "short"], 150000),
}


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args(argv)
    entry = Path(sys.executable).parent / "hcvae-run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (run_args, virtual_ms) in SHOTS.items():
            run = Path(tmp) / name.removesuffix(".png")
            subprocess.run([str(entry), *run_args, "--out", str(run)], check=True, env=env,
                           stdout=subprocess.DEVNULL)  # fmt: skip
            png = screenshot((run / "replay.html").as_uri(), run / name, virtual_ms=virtual_ms)
            args.out.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(args.out / name, png.read_bytes())
            print(f"-> {args.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
