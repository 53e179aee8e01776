"""The studio: a local page to try a text, a touch, a tool, a work piece and an arm, and
watch the station write it live in Meshcat, with the plate, the force plot and the
summary's figures beside the view (hcvae_app/studio.py). It serves on localhost only.

Examples:
    hcvae-studio                  # then open the printed http://127.0.0.1:8765/
    hcvae-studio --port 9000 --out runs/my-studio
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path

from hcvae_common.cli import ArgumentParser, run_and_exit, run_cli


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--port", type=int, default=8765, help="the page's port (default 8765)")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("runs/studio"),
        help="the runs' files (default runs/studio)",
    )
    args = parser.parse_args(argv)
    if not 1024 <= args.port <= 65535:
        parser.error(f"--port: expected 1024 to 65535, got {args.port}")
    return run_cli(lambda: serve(args), extra_errors=(OSError,))


def serve(args: argparse.Namespace) -> None:
    from hcvae_app.studio import Studio

    try:
        studio = Studio(port=args.port, out_dir=args.out)
    except OSError as e:
        raise OSError(f"--port {args.port}: cannot serve there ({e.strerror})") from None
    print(f"the studio is at {studio.url} (Ctrl-C stops it)", flush=True)
    try:
        studio.serve()
    except KeyboardInterrupt:
        pass
    finally:
        studio.close()


entry = partial(run_and_exit, main)  # the console script

if __name__ == "__main__":
    entry()
