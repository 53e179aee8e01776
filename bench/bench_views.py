"""What a person sees: the replay, the live view and the studio.

- The replay of 'A' with pen-short (`hcvae-run`), shot in headless Chromium at 1280 x
  800 at its end: the share of the frame the mark's bounding box covers (target >= 15 %),
  and the mark's pixels early in the replay against its end (the mark grows).
- The replay of "HELLO WORLD": its file size (target < 20 MB).
- The studio: from its first run's request to its first live frame (the first batch of
  the run drawn in Meshcat), for 'A' on the shipped arm (target <= 5 s), against the time
  to plan the same scenario again in the same process afterwards (the ratio is the speed;
  the absolute time is the target).

Chromium is optional: without it the screenshots' figures are None.

Usage: .venv/bin/python bench/bench_views.py [--out bench/results/views.json]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text
from hcvae_common.cli import ArgumentParser

TARGETS = {"replay_mark_share": 0.15, "hello_world_replay_mb": 20.0, "studio_first_frame_s": 5.0}


def _run(args: list[str], out: Path) -> None:
    entry = Path(sys.executable).parent / "hcvae-run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run([str(entry), *args, "--out", str(out)], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip


def replays(tmp: Path) -> dict:
    from hcvae_app.browser import find_chromium, ink, screenshot

    row = {}
    _run(["--char", "A", "--touch", "short"], tmp / "A")
    if find_chromium():
        url = (tmp / "A" / "replay.html").as_uri()
        early, _ = ink(screenshot(url, tmp / "early.png", virtual_ms=5000))
        end, share = ink(screenshot(url, tmp / "end.png", virtual_ms=20000))
        row.update(replay_mark_share=share, early_to_end_ink=early / max(end, 1))
    else:
        row.update(replay_mark_share=None, early_to_end_ink=None)
    _run(["--text", "HELLO WORLD", "--touch", "short"], tmp / "hello")
    row["hello_world_replay_mb"] = (tmp / "hello" / "replay.html").stat().st_size / 1e6
    return row


def studio_first_frame(tmp: Path) -> dict:
    from drake_systems.plan import make_plan
    from drake_systems.scenario import Scenario
    from hcvae_app.studio import Studio

    studio = Studio(port=0, out_dir=tmp / "studio")
    try:  # the studio's first run, as a user's: nothing of it planned yet in the process
        studio.submit({"text": "A", "touch": "pen-short"})
        studio.run_next(timeout=1.0)
        first = studio.state.first_frame_s
    finally:
        studio.close()
    t0 = time.perf_counter()
    make_plan(Scenario(char="A", touch="pen-short"))
    plan_s = time.perf_counter() - t0
    return {
        "studio_first_frame_s": first,
        "plan_s": plan_s,
        "first_frame_over_plan": first / plan_s if first else None,
        "studio_state": studio.state.state,
    }


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results/views.json"))
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        row = {**replays(Path(tmp)), **studio_first_frame(Path(tmp))}
    met = {
        "replay_mark_share": row["replay_mark_share"] is not None
        and row["replay_mark_share"] >= TARGETS["replay_mark_share"],
        "hello_world_replay_mb": row["hello_world_replay_mb"] < TARGETS["hello_world_replay_mb"],
        "studio_first_frame_s": row["studio_first_frame_s"] is not None
        and row["studio_first_frame_s"] <= TARGETS["studio_first_frame_s"],
    }
    for key, value in row.items():
        print(f"{key}: {value}")
    print("targets met:", met)
    result = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": machine_description(),
        "command": "bench/bench_views.py",
        "targets": TARGETS,
        "met": met,
        **row,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
