"""The README's pictures: the replay of 'A' with the short pen touch and of "HELLO WORLD",
each run by `hcvae-run` and its replay.html shot in headless Chromium at its end, and the
studio (`hcvae-studio`) after writing "HI" with its form.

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
    names = [*SHOTS, "studio.png"]
    ap.add_argument("--only", default=",".join(names), help="which: " + ", ".join(names))
    args = ap.parse_args(argv)
    only = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(only) - set(names))
    if unknown:
        ap.error(f"--only: unknown picture {unknown[0]!r}; available: {', '.join(names)}")
    entry = Path(sys.executable).parent / "hcvae-run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        for name, (run_args, virtual_ms) in SHOTS.items():
            if name not in only:
                continue
            run = Path(tmp) / name.removesuffix(".png")
            subprocess.run([str(entry), *run_args, "--out", str(run)], check=True, env=env,
                           stdout=subprocess.DEVNULL)  # fmt: skip
            # in software WebGL a second of the replay takes seconds to render
            png = screenshot((run / "replay.html").as_uri(), run / name, virtual_ms=virtual_ms,
                             timeout_s=virtual_ms / 1000 * 6 + 60)  # fmt: skip
            args.out.mkdir(parents=True, exist_ok=True)
            atomic_write_bytes(args.out / name, png.read_bytes())
            print(f"-> {args.out / name}")
        if "studio.png" in only:
            studio_picture(Path(tmp), args.out / "studio.png", env)
            print(f"-> {args.out / 'studio.png'}")
    return 0


def studio_picture(tmp: Path, png: Path, env: dict) -> None:
    import time

    from hcvae_app.browser import DevToolsPage, free_port, studio_run

    ports = [free_port(), free_port()]
    entry = Path(sys.executable).parent / "hcvae-studio"
    studio = subprocess.Popen([str(entry), "--port", str(ports[0]), "--out", str(tmp / "studio")],
                              env=env, stdout=subprocess.DEVNULL)  # fmt: skip
    try:
        time.sleep(5.0)  # the studio starts
        page = DevToolsPage(f"http://127.0.0.1:{ports[0]}/", tmp / "profile", port=ports[1])
        try:
            line = studio_run(page, {"text": "HI", "touch": "pen-short"})
            if "simulated" not in line:
                raise RuntimeError(f"the studio's run failed: {line}")
            time.sleep(2.0)  # the images load
            shot = page.screenshot(tmp / "studio.png")
        finally:
            page.close()
    finally:
        studio.terminate()
        studio.wait(timeout=30)
    atomic_write_bytes(png, shot.read_bytes())


if __name__ == "__main__":
    sys.exit(main())
