"""Training of the shipped (or the user's) models, from a folder of recordings.

A data folder has the layout that `hcvae.demonstrator.write_dataset` writes:

    DIR/letters/<letter>/*.csv     -> one VAE_point model per letter:  point_<letter>.pt
    DIR/touch/<touch>/*.csv        -> one CVAE_traj model per touch:   touch_<touch>.pt

Without a data folder, the seeded synthetic demonstrator writes one first.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from hcvae.atomic import atomic_write_text
from hcvae.checkpoint import save_checkpoint
from hcvae.demonstrator import write_dataset
from hcvae.plots import plot_loss_curves, save_figure
from hcvae.preprocess import letter_points, touch_demos
from hcvae.recording import RecordingError, load_folder
from hcvae.training import (
    POINT_SCHEDULES,
    TOUCH_SCHEDULES,
    schedule_dict,
    train_stroke_order,
    train_touch,
)


def discover(data_dir: str | os.PathLike) -> dict[str, dict[str, Path]]:
    """{"letters": {name: folder}, "touch": {name: folder}} of a data folder."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise RecordingError(f"{data_dir}: no such data folder")
    found = {}
    for group in ("letters", "touch"):
        base = data_dir / group
        found[group] = (
            {p.name: p for p in sorted(base.iterdir()) if p.is_dir() and any(p.glob("*.csv"))}
            if base.is_dir()
            else {}
        )
    if not found["letters"] and not found["touch"]:
        raise RecordingError(
            f"{data_dir}: no recordings found; expected {data_dir}/letters/<letter>/*.csv "
            f"and/or {data_dir}/touch/<touch>/*.csv"
        )
    return found


def select(found: dict, models: str | list[str]) -> list[tuple[str, str]]:
    """[(group, name)] for "all", "letters", "touches", or a list of names."""
    names = [models] if isinstance(models, str) else list(models)
    out = []
    for n in names:
        if n == "all":
            out += [("letters", k) for k in found["letters"]] + [
                ("touch", k) for k in found["touch"]
            ]
        elif n == "letters":
            out += [("letters", k) for k in found["letters"]]
        elif n == "touches":
            out += [("touch", k) for k in found["touch"]]
        elif n in found["letters"]:
            out.append(("letters", n))
        elif n in found["touch"]:
            out.append(("touch", n))
        else:
            raise ValueError(
                f"unknown model {n!r}; available: all, letters, touches, "
                + ", ".join(list(found["letters"]) + list(found["touch"]))
            )
    return list(dict.fromkeys(out))


def train_one(
    group: str,
    name: str,
    folder: Path,
    *,
    out_dir: Path,
    schedule: str,
    seed: int,
    data_label: str,
    half: bool,
    progress: bool,
) -> dict:
    """Trains, saves the checkpoint and its loss-curve figure; returns the metrics."""
    recs = load_folder(folder)
    if group == "letters":
        sched = POINT_SCHEDULES[schedule]
        result = train_stroke_order(
            letter_points(recs),
            schedule=sched,
            seed=seed,
            progress=progress,
            desc=f"VAE_point {name}",
        )
        kind, fname, title = "stroke_order", f"point_{name}", f"VAE_point '{name}'"
    else:
        sched = TOUCH_SCHEDULES[schedule]
        result = train_touch(
            touch_demos(recs),
            schedule=sched,
            seed=seed,
            progress=progress,
            desc=f"CVAE_traj {name}",
        )
        kind, fname, title = "touch", f"touch_{name}", f"CVAE_traj '{name}'"
    provenance = {
        "data": data_label,
        "recordings": len(recs),
        "seed": seed,
        "schedule": schedule_dict(sched),
        "metrics": result.metrics,
        "final_losses": {k: result.history[k][-1] for k in ("loss", "recon", "kl")},
        "wall_time_s": result.wall_time_s,
        "torch": str(torch.__version__),
        "threads": torch.get_num_threads(),
        "machine": platform.machine(),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    save_checkpoint(
        out_dir / f"{fname}.pt",
        model=result.model,
        kind=kind,
        name=name,
        normalization=result.normalization,
        latent=result.latent,
        provenance=provenance,
        history=result.history,
        half=half,
    )
    save_figure(plot_loss_curves(result.history, title), out_dir / "curves" / f"loss_{fname}.png")
    return {"name": name, "kind": kind, "wall_time_s": result.wall_time_s, **result.metrics}


def train_models(
    *,
    out_dir: str | os.PathLike,
    data_dir: str | os.PathLike | None = None,
    models: str | list[str] = "all",
    schedule: str = "fast",
    seed: int = 0,
    half: bool = True,
    progress: bool = True,
) -> dict:
    """Trains the selected models and writes them, their loss curves and a summary to out_dir.

    Returns the summary (also written as ``training_summary.json``).
    """
    if schedule not in POINT_SCHEDULES:
        raise ValueError(f"unknown schedule {schedule!r}; available: {', '.join(POINT_SCHEDULES)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not os.access(out_dir, os.W_OK):
        raise PermissionError(f"{out_dir}: not writable")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hcvae-demos-") as tmp:
        if data_dir is None:
            data_dir = write_dataset(tmp, seed=seed)
            label = f"synthetic demonstrator, seed {seed}"
        else:
            label = str(Path(data_dir).resolve())
        found = discover(data_dir)
        jobs = select(found, models)
        results = []
        for i, (group, name) in enumerate(jobs):
            torch.manual_seed(seed)
            np.random.seed(seed)
            if progress:
                print(
                    f"[{i + 1}/{len(jobs)}] {group[:-1] if group == 'letters' else group} {name}",
                    flush=True,
                )
            results.append(
                train_one(
                    group,
                    name,
                    found[group][name],
                    out_dir=out_dir,
                    schedule=schedule,
                    seed=seed,
                    data_label=label,
                    half=half,
                    progress=progress,
                )
            )
    # the summary describes every model in out_dir: entries of models not retrained now stay
    path = out_dir / "training_summary.json"
    previous = json.loads(path.read_text()).get("models", []) if path.exists() else []
    trained = {m["name"] for m in results}
    models_all = [m for m in previous if m["name"] not in trained] + results
    summary = {
        "data": label,
        "schedule": schedule,
        "seed": seed,
        "threads": torch.get_num_threads(),
        "this_run_wall_time_s": time.perf_counter() - t0,
        "this_run_models": sorted(trained),
        "total_wall_time_s": float(sum(m["wall_time_s"] for m in models_all)),
        "models": models_all,
    }
    atomic_write_text(out_dir / "training_summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
