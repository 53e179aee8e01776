"""Training of the shipped (or the user's) models, from a folder of recordings.

A data folder has the layout that `hcvae.demonstrator.write_dataset` writes:

    DIR/letters/<letter>/*.csv     -> one VAE_point model per letter:  point_<letter>.pt
    DIR/touch/<touch>/*.csv        -> one CVAE_traj model per touch:   touch_<touch>.pt

Without a data folder, the seeded synthetic demonstrator writes one first.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import multiprocessing
import os
import platform
import shutil
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from hcvae.baselines import METHODS, baseline_filename, fit_baseline
from hcvae.checkpoint import save_checkpoint
from hcvae.data_report import ModelReport, inspect_folder, inspect_model
from hcvae.demonstrator import write_dataset
from hcvae.importers import read_import_record
from hcvae.models import TouchCVAEConfig
from hcvae.plots import plot_data_report, plot_loss_curves
from hcvae.preprocess import letter_lines, touch_demos
from hcvae.recording import RecordingError, load_folder
from hcvae.tool import TOOLS, check_tool, tool_from_name
from hcvae.training import (
    POINT_SCHEDULES,
    TOUCH_SCHEDULES,
    Schedule,
    missed_targets,
    precision,
    schedule_dict,
    train_stroke_order,
    train_touch,
)
from hcvae_common.atomic import atomic_write_text, check_writable_dir, staged_folder
from hcvae_common.figures import save_figure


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


def model_folders(data_dir: str | os.PathLike) -> dict[str, dict[str, Path]]:
    """`discover`, or, for a single model's folder (``.../letters/<name>`` or
    ``.../touch/<name>``, holding the CSV files), that one model."""
    data_dir = Path(data_dir)
    if data_dir.is_dir() and any(data_dir.glob("*.csv")):
        group = data_dir.parent.name
        if group not in ("letters", "touch"):
            raise RecordingError(
                f"{data_dir}: a folder of recordings must sit in letters/ or touch/ "
                "(letters/<letter>/*.csv, touch/<touch>/*.csv), so that its kind is known"
            )
        return {"letters": {}, "touch": {}, group: {data_dir.name: data_dir}}
    return discover(data_dir)


def inspect_data(
    data_dir: str | os.PathLike,
    *,
    out_dir: str | os.PathLike | None = None,
    tool: str | None = None,
) -> list[ModelReport]:
    """The data report (`hcvae.data_report`) of every model folder in `data_dir` (or of
    the one model folder it is). With `out_dir`, writes ``data_report.json`` and a
    figure per model there (``letters_<name>.png``, ``touch_<name>.png``)."""
    if tool is not None:
        check_tool(tool)
    found = model_folders(data_dir)
    reports, figures = [], {}
    for group in ("letters", "touch"):
        for name, folder in found[group].items():
            known = known_tool(name, folder, tool) if group == "touch" else None
            report, recordings = inspect_folder(group, name, folder, known)
            if group == "touch" and known is None:
                report.warnings.append(
                    f"no tool known for touch '{name}': training needs --tool {'|'.join(TOOLS)}"
                )
            reports.append(report)
            if out_dir is not None:
                figures[f"{group}_{name}.png"] = plot_data_report(report, recordings)
    if out_dir is not None:
        out = Path(out_dir)
        for fname, fig in figures.items():
            save_figure(fig, out / fname)
        text = json.dumps(
            {"data": str(data_dir), "models": [r.to_dict() for r in reports]}, indent=2
        )
        atomic_write_text(out / "data_report.json", text + "\n")
    return reports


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


# The shipped recipe (the built-in demonstrator, the fast schedule) trains the pen touches
# with a higher learning rate for fewer steps than the schedule's: measured to meet their
# targets for every seed there (bench/bench_robustness.py), and the shipped set stays
# within its training-time target (docs/DESIGN.md, "Training"). Each checkpoint's
# provenance records the schedule it was trained with.
SHIPPED_RECIPE: dict[str, dict] = {
    "pen-short": {"steps": 2000, "lr": 2e-3},
    "pen-long": {"steps": 2000, "lr": 2e-3},
}

# The shipped recipe's CVAE_traj network: Table I's two layers each way and 3 latent
# dimensions, with
# - the encoder's LSTM reading ten samples a step (`encoder_frames_per_step`);
# - the decoder writing the stroke in its own frame (`decoder_chord_frame`: equivariant to
#   the stroke's direction by construction, which the paper's rotation augmentation teaches
#   from data), with 24 time features;
# - 128 LSTM units instead of Table I's 256, what brings the shipped set under its
#   training-time target (bench/bench_train_step.py).
# It meets every quality target in the worst case over seeds, threads and CPUs
# (bench/bench_robustness.py; docs/DESIGN.md, "Models"). On a user's own recordings the
# network stays Table I's unless `touch_config` asks otherwise: the change was measured on
# this demonstrator only.
SHIPPED_TOUCH_CONFIG: dict = {
    "encoder_frames_per_step": 10,
    "decoder_chord_frame": True,
    "time_features": 24,
    "hidden": 128,
}

# Networks a `--touch-config` may name: the shipped one (for a user's own recordings, which
# otherwise train with Table I's), and Table I's fields back (for the demonstrator, which
# otherwise trains with the shipped one).
TOUCH_NETWORKS: dict[str, dict] = {
    "shipped": SHIPPED_TOUCH_CONFIG,
    "table-1": {k: getattr(TouchCVAEConfig(), k) for k in SHIPPED_TOUCH_CONFIG},
}


def cpu_model() -> str:
    """The CPU's model name, with its x86 family and model numbers where /proc/cpuinfo has
    them, else the platform's processor. Bit-identical training is promised only for the
    same CPU, seed and threads, and a bare name such as "AMD EPYC" is shared by CPU
    generations, so a result can be traced to the machine it came from."""
    fields: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if not line.strip():
                    break  # the first processor's block is enough
                key, _, value = line.partition(":")
                fields.setdefault(key.strip().lower(), value.strip())
    except OSError:
        pass
    name = fields.get("model name")
    if not name:
        return platform.processor() or platform.machine()
    if "cpu family" in fields and "model" in fields:
        return f"{name} (family {fields['cpu family']}, model {fields['model']})"
    return name


def machine_description() -> str:
    """What a bench's results say of the machine they were measured on: the architecture,
    the cores and `cpu_model` (a result that names the CPU's generation can be compared
    with another machine's)."""
    return f"{platform.machine()}, {os.cpu_count()} cores, {cpu_model()}"


def train_one(
    group: str,
    name: str,
    recordings: list,
    *,
    out_dir: Path,
    schedule: str,
    seed: int,
    data_label: str,
    half: bool,
    progress: bool,
    steps: int | None = None,
    tool: str | None = None,
    data_summary: dict | None = None,
    method: str = "cvae",
    recipe: dict | None = None,
    touch_config: dict | None = None,
) -> dict:
    """Trains on `recordings` (from `load_folder`), saves the checkpoint and its
    loss-curve figure; returns the metrics.

    `recipe` (the shipped recipe's, `SHIPPED_RECIPE`) changes the schedule's fields, and
    `steps`, if given, then replaces its number of steps; `touch_config` changes
    CVAE_traj's `TouchCVAEConfig` fields (saved in its checkpoint; letters and the
    movement-primitive baselines have no such network and ignore it); `tool` is the tool a
    touch was demonstrated with, recorded in its checkpoint."""
    recs = recordings
    if group == "touch" and method != "cvae":  # a movement-primitive baseline: seconds
        model = fit_baseline(method, touch_demos(recs), name=name, tool=tool)
        model.save(out_dir / baseline_filename(name, method))
        return {
            "name": name,
            "kind": f"touch ({method})",
            "wall_time_s": model.fit_time_s,
            "tool": tool,
            "method": method,
            "files": [baseline_filename(name, method)],
        }
    if group == "letters":
        sched = model_schedule(group, schedule, steps)
        lines = letter_lines(recs)
        result = train_stroke_order(
            lines.points,
            lines_per_stroke=lines.lines_per_stroke,
            schedule=sched,
            seed=seed,
            progress=progress,
            desc=f"VAE_point {name}",
        )
        kind, fname, title = "stroke_order", f"point_{name}", f"VAE_point '{name}'"
    else:
        sched = model_schedule(group, schedule, steps, recipe)
        demos = touch_demos(recs)
        result = train_touch(
            demos,
            schedule=sched,
            seed=seed,
            config=touch_model_config(demos.trajectories.shape[1], touch_config),
            progress=progress,
            desc=f"CVAE_traj {name}",
        )
        kind, fname, title = "touch", f"touch_{name}", f"CVAE_traj '{name}'"
    provenance = {
        "data": data_label,
        "recordings": len(recs),
        "data_report": data_summary or {},
        "seed": seed,
        "schedule": schedule_dict(sched),
        "metrics": result.metrics,
        "final_losses": {k: result.history[k][-1] for k in ("loss", "recon", "kl")},
        "wall_time_s": result.wall_time_s,
        "torch": str(torch.__version__),
        "threads": torch.get_num_threads(),
        "machine": platform.machine(),
        "cpu": cpu_model(),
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
        tool=tool,
        half=half,
    )
    save_figure(plot_loss_curves(result.history, title), out_dir / "curves" / f"loss_{fname}.png")
    out = {"name": name, "kind": kind, "wall_time_s": result.wall_time_s, **result.metrics}
    out["files"] = [f"{fname}.pt", f"curves/loss_{fname}.png"]
    return out if tool is None else {**out, "tool": tool}


def known_tool(name: str, folder: Path, tool: str | None) -> str | None:
    """The tool of the touch recorded in `folder`: `tool` if given, else the import
    record's, else the one the name implies, else None."""
    return tool or read_import_record(folder).get("tool") or tool_from_name(name)


def touch_tool(name: str, folder: Path, tool: str | None) -> str:
    """`known_tool`; raises ValueError where none is known."""
    found = known_tool(name, folder, tool)
    if found is None:
        raise ValueError(
            f"touch {name!r} ({folder}): no tool known; pass --tool {'|'.join(TOOLS)} "
            "(at import or training), or name the folder pen-... or grinding-..."
        )
    return check_tool(found)


def model_schedule(
    group: str, schedule: str = "fast", steps: int | None = None, recipe: dict | None = None
) -> Schedule:
    """The schedule a model of `group` ("letters" or "touch") trains with: the named
    schedule, with `recipe`'s changes (a touch's: `job_recipe`), then `steps`."""
    base = POINT_SCHEDULES[schedule] if group == "letters" else TOUCH_SCHEDULES[schedule]
    if recipe and group != "letters":
        base = dataclasses.replace(base, **recipe, epochs=0)
    return base if steps is None else dataclasses.replace(base, steps=steps, epochs=0)


def touch_model_config(seq_len: int, changes: dict | None = None) -> TouchCVAEConfig:
    """CVAE_traj's configuration for demonstrations of `seq_len` samples: the defaults
    (Table I), with `changes` (`TouchCVAEConfig` fields). Raises ValueError on an unknown
    field or a value the configuration refuses."""
    changes = dict(changes or {})
    fields = {f.name for f in dataclasses.fields(TouchCVAEConfig)}
    unknown = sorted(set(changes) - fields)
    if unknown or "seq_len" in changes:
        bad = ", ".join(unknown) or "seq_len (set by the demonstrations)"
        raise ValueError(f"unknown touch model field(s): {bad}")
    try:
        return TouchCVAEConfig(seq_len=seq_len, **changes)
    except TypeError as e:  # a value of the wrong type, e.g. a string for a width
        raise ValueError(f"touch model config {changes}: {e}") from None


def parse_touch_config(text: str | None) -> dict | None:
    """A `--touch-config` argument: a JSON object of `TouchCVAEConfig` changes, checked by
    `touch_model_config`, or a name of `TOUCH_NETWORKS` ("shipped", "table-1"). None stays
    None; anything else raises ValueError."""
    if text is None:
        return None
    if text in TOUCH_NETWORKS:
        return dict(TOUCH_NETWORKS[text])
    try:
        changes = json.loads(text)
    except json.JSONDecodeError as e:
        names = ", ".join(TOUCH_NETWORKS)
        raise ValueError(f"--touch-config is not JSON ({e}), nor a network name: {names}") from None
    if not isinstance(changes, dict):
        raise ValueError(
            '--touch-config must be a JSON object, e.g. {"encoder_frames_per_step": 10}, '
            f"or one of {', '.join(TOUCH_NETWORKS)}"
        )
    touch_model_config(TouchCVAEConfig().seq_len, changes)
    return changes


def job_recipe(name: str, shipped_recipe: bool, touch_schedule: dict | None = None) -> dict:
    """A touch's changes to its schedule: the shipped recipe's (`SHIPPED_RECIPE`, on the
    built-in demonstrator with the fast schedule), then the caller's `touch_schedule`."""
    return {**(SHIPPED_RECIPE.get(name, {}) if shipped_recipe else {}), **(touch_schedule or {})}


def job_touch_config(shipped_recipe: bool, touch_config: dict | None = None) -> dict:
    """CVAE_traj's changes to Table I's network: the shipped recipe's
    (`SHIPPED_TOUCH_CONFIG`, on the built-in demonstrator with the fast schedule), then
    the caller's `touch_config` (`TOUCH_NETWORKS["table-1"]` gives Table I back)."""
    return {**(SHIPPED_TOUCH_CONFIG if shipped_recipe else {}), **(touch_config or {})}


def _train_seeded(job: dict) -> dict:
    """One model, the global RNGs seeded first (each model on its own, so the result does
    not depend on which models were trained before it, or in which process)."""
    torch.manual_seed(job["seed"])
    np.random.seed(job["seed"])
    return train_one(**job)


def _exit_with_parent(parent_pid: int, poll_s: float = 1.0) -> None:
    """A worker's initializer: the worker exits once its parent has gone.

    A spawned worker outlives a parent killed by a signal it cannot handle (SIGTERM,
    SIGKILL): it keeps training for its model's tens of minutes on cores nobody is
    waiting for. (Ctrl-C reaches the whole process group and needs none of this.)
    The standard library has no parent-death hook; Linux's prctl(PR_SET_PDEATHSIG) is
    not portable, so a daemon thread polls the parent's pid."""

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def _train_job(job: dict) -> dict:
    """One model in a worker process (see `train_models`)."""
    torch.set_num_threads(job.pop("threads"))
    return _train_seeded(job)


def default_workers(num_jobs: int) -> int:
    """Worker processes for `num_jobs` models: one per core, at most one per model.

    One process per core, each with one thread, trains more models per hour than one
    process with every thread: the LSTMs scale poorly across threads (docs/DESIGN.md)."""
    return max(1, min(num_jobs, os.cpu_count() or 1))


def train_models(
    *,
    out_dir: str | os.PathLike,
    data_dir: str | os.PathLike | None = None,
    models: str | list[str] = "all",
    schedule: str = "fast",
    seed: int = 0,
    half: bool = True,
    progress: bool = True,
    workers: int | None = None,
    threads: int | None = None,
    steps: int | None = None,
    tool: str | None = None,
    on_warning: Callable[[str], None] | None = None,
    method: str = "cvae",
    touch_schedule: dict | None = None,
    touch_config: dict | None = None,
    force: bool = False,
) -> dict:
    """Trains the selected models and writes them, their loss curves and a summary to out_dir.

    Nothing in out_dir changes until the whole training has ended: the models are trained
    into a staging folder and moved in together at the end, with the summary, so that an
    interrupted training leaves out_dir as it was. A model that misses its quality target
    (`hcvae.training.missed_targets`) does not replace one already in out_dir unless
    `force` is given; the summary's ``kept`` says which were kept and why.

    Without `data_dir` the seeded demonstrator writes the recordings, and with the fast
    schedule the models are trained by the shipped recipe (`SHIPPED_RECIPE`, and
    CVAE_traj's network `SHIPPED_TOUCH_CONFIG`).

    Args:
        workers: processes that train models side by side; None takes
            `default_workers`. With 1, the models train one after another in this
            process, with a progress bar per model.
        threads: torch threads per process; None takes cores / workers (with 1 worker,
            this process's current setting).
        steps: optimiser steps for every model, instead of the schedule's (a quick try).
        tool: the tool the touches were demonstrated with; None takes each touch
            folder's import record (`hcvae.importers.IMPORT_RECORD`), then its name's
            prefix ("pen-...", "grinding-..."). A touch with no known tool is an error.
        method: the touch models' kind: "cvae" (CVAE_traj), or a movement-primitive
            baseline, "promp" or "dmp" (`hcvae.baselines`; letters are always VAE_point).
        on_warning: called with each warning of the data report (`inspect_model`), which
            runs on every model's recordings before any model trains. A report's error
            stops training (RecordingError); a model trains on the recordings the report
            calls usable.
        touch_schedule: changes to the touch models' schedule (`Schedule` fields, e.g.
            {"lr": 1e-3, "steps": 2500}), on top of the shipped recipe: for trying a
            recipe (`bench/bench_robustness.py --touch-schedule`).
        touch_config: changes to CVAE_traj's configuration (`TouchCVAEConfig` fields,
            e.g. {"encoder_frames_per_step": 10}), on top of the shipped recipe's network
            (`job_touch_config`): for trying a network
            (`bench/bench_robustness.py --touch-config`); each checkpoint saves its own.

    Returns the summary (also written as ``training_summary.json``).
    """
    _check_training_args(
        schedule, workers, threads, method, steps, tool, touch_schedule, touch_config
    )
    out_dir = check_writable_dir(out_dir)  # nothing is made before the data is read
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hcvae-demos-") as tmp, contextlib.ExitStack() as stack:
        shipped_recipe = data_dir is None and schedule == "fast"
        if data_dir is None:
            data_dir = write_dataset(tmp, seed=seed)
            label = f"synthetic demonstrator, seed {seed}"
        else:
            label = str(Path(data_dir).resolve())
        common = dict(
            schedule=schedule,
            seed=seed,
            data_label=label,
            half=half,
            steps=steps,
            method=method,
        )
        jobs, data_warnings = _training_jobs(
            data_dir, models, tool, on_warning, common, shipped_recipe, touch_schedule, touch_config
        )
        stage = stack.enter_context(_staging(out_dir, jobs))
        if on_warning is not None and method == "cvae" and any(j["group"] == "touch" for j in jobs):
            _warn_without_bf16(schedule, touch_schedule, on_warning)
        workers = default_workers(len(jobs)) if workers is None else min(workers, len(jobs))
        results, threads = _run_jobs(jobs, workers, threads, progress)
        return _install(
            out_dir,
            stage,
            results,
            force,
            data=label,
            schedule=schedule,
            seed=seed,
            workers=workers,
            threads=threads,
            wall_time_s=time.perf_counter() - t0,
            data_warnings=data_warnings,
        )


def _install(out_dir: Path, stage: Path, results: list, force: bool, **summary) -> dict:
    """out_dir as it will be: its files linked into a new folder with the new models of
    `stage` (those that meet their targets, or all with `force`) and the summary, which
    then replaces it whole (`staged_folder`). Returns the summary."""
    with staged_folder(out_dir) as new:
        _link_tree(out_dir, new, skip=stage.name)
        kept = _install_models(stage, new, results, force)
        installed = [r for r in results if r["name"] not in {k["name"] for k in kept}]
        return _write_training_summary(out_dir, new, installed, kept=kept, **summary)


@contextlib.contextmanager
def _staging(out_dir: Path, jobs: list[dict]):
    """A staging folder in out_dir that the `jobs` train into (their models moved in at
    the end), removed on leaving."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".training-", suffix=".partial", dir=out_dir))
    with _removed_after(stage):
        for job in jobs:
            job["out_dir"] = stage
        yield stage


@contextlib.contextmanager
def _removed_after(folder: Path):
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _link_tree(source: Path, target: Path, *, skip: str) -> None:
    """`source`'s files in `target` (an empty folder), hard-linked where the file system
    lets them be (else copied), `skip` left out."""
    for path in source.rglob("*"):
        relative = path.relative_to(source)
        if relative.parts[0] == skip or not path.is_file():
            continue
        (target / relative).parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(path, target / relative)
        except OSError:
            shutil.copy2(path, target / relative)


def _install_models(stage: Path, out_dir: Path, results: list[dict], force: bool) -> list:
    """The trained models' files moved from `stage` into `out_dir` (the staged copy of
    the models' folder); a model that missed a quality target is not moved over one
    already there unless `force`. Returns the models kept out, with their missed
    figures."""
    kept = []
    for r in results:
        missed = missed_targets(r)
        there = [f for f in r["files"] if (out_dir / f).exists()]
        if missed and there and not force:
            kept.append({"name": r["name"], "kind": r["kind"], "missed": missed, "files": there})
            continue
        for f in r["files"]:
            (out_dir / f).parent.mkdir(parents=True, exist_ok=True)
            os.replace(stage / f, out_dir / f)
    return kept


def _warn_without_bf16(schedule: str, touch_schedule: dict | None, on_warning) -> None:
    """Warns where the touches' schedule asks for bf16 and this CPU's torch has none."""
    touch_sched = dataclasses.replace(TOUCH_SCHEDULES[schedule], **(touch_schedule or {}))
    if touch_sched.bf16 and precision(touch_sched) == "fp32":  # the one rule, hcvae.training's
        on_warning(
            "this CPU's torch has no bf16 LSTM (oneDNN needs AVX-512): the touches train "
            "in fp32, several times slower; each checkpoint records its precision"
        )


def _check_training_args(
    schedule, workers, threads, method, steps, tool, touch_schedule, touch_config
) -> None:
    """`train_models`' arguments checked, before any work."""
    unknown = set(touch_schedule or {}) - {f.name for f in dataclasses.fields(Schedule)}
    if unknown:
        raise ValueError(f"unknown schedule field(s): {', '.join(sorted(unknown))}")
    if touch_config:
        if method != "cvae":
            raise ValueError(f"a touch network change is for CVAE_traj, not method {method!r}")
        touch_model_config(TouchCVAEConfig().seq_len, touch_config)  # refused before any work
    if schedule not in POINT_SCHEDULES:
        raise ValueError(f"unknown schedule {schedule!r}; available: {', '.join(POINT_SCHEDULES)}")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be at least 1, got {threads}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; available: {', '.join(METHODS)}")
    if steps is not None and steps < 1:
        raise ValueError(f"steps must be at least 1, got {steps}")
    if tool is not None:
        check_tool(tool)


def _training_jobs(
    data_dir, models, tool, on_warning, common, shipped_recipe, touch_schedule, touch_config
):
    """One job per selected model, its recordings read and reported on (the report's
    errors stop everything, before any model trains); and each model's data warnings."""
    found = discover(data_dir)
    jobs, data_warnings = [], {}
    for group, name in select(found, models):
        folder = found[group][name]
        recordings = load_folder(folder)  # read (and so checked) before any model trains
        job_tool = touch_tool(name, folder, tool) if group == "touch" else None
        report = inspect_model(group, name, recordings, job_tool)
        if report.errors:
            raise RecordingError(f"{folder}: {report.errors[0]}")
        for w in report.warnings:
            if on_warning is not None:
                on_warning(f"{group}/{name}: {w}")
        data_warnings[name] = report.warnings
        usable = set(report.usable)
        jobs.append(
            dict(
                group=group,
                name=name,
                recordings=[r for r in recordings if r.source in usable],
                recipe=job_recipe(name, shipped_recipe, touch_schedule),
                touch_config=job_touch_config(shipped_recipe, touch_config),
                tool=job_tool,
                data_summary=report.summary(),
                **common,
            )
        )
    return jobs, data_warnings


def _run_jobs(jobs: list[dict], workers: int, threads: int | None, progress: bool):
    """The jobs trained, one after another in this process (one worker) or in worker
    processes; returns their results and the threads each process used."""
    if workers > 1:
        threads = threads or max(1, (os.cpu_count() or 1) // workers)
        return _train_in_workers(jobs, workers, threads, progress), threads
    previous_threads = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(threads)
    threads = torch.get_num_threads()
    try:
        results = []
        for i, job in enumerate(jobs):
            if progress:
                kind = "letter" if job["group"] == "letters" else "touch"
                print(f"[{i + 1}/{len(jobs)}] {kind} {job['name']}", flush=True)
            results.append(_train_seeded({**job, "progress": progress}))
    finally:
        torch.set_num_threads(previous_threads)
    return results, threads


def _write_training_summary(
    out_dir: Path, folder: Path, results: list, *, wall_time_s, **fields
) -> dict:
    """``training_summary.json`` in `folder` (out_dir as it will be): it describes every
    model in out_dir, so the entries of models not retrained now stay."""
    path = out_dir / "training_summary.json"
    previous = json.loads(path.read_text()).get("models", []) if path.exists() else []
    trained = {(m["name"], m["kind"]) for m in results}
    models_all = [m for m in previous if (m["name"], m["kind"]) not in trained] + results
    data_warnings = fields.pop("data_warnings")
    kept = fields.pop("kept")
    summary = {
        **fields,
        "this_run_wall_time_s": wall_time_s,
        "this_run_models": sorted(name for name, _ in trained),
        # the sum of the models' own times: with several workers, more than the wall time
        "total_wall_time_s": float(sum(m["wall_time_s"] for m in models_all)),
        "models": models_all,
        "data_warnings": data_warnings,
        # trained now but not installed: each missed a target, and an earlier model of
        # that name stayed (`train_models`' force replaces it)
        "kept": kept,
    }
    atomic_write_text(folder / "training_summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _train_in_workers(jobs: list[dict], workers: int, threads: int, progress: bool) -> list:
    """Trains `jobs` in `workers` spawned processes (torch's OpenMP is not fork-safe), the
    longest first (CVAE_traj's, by their steps), so that no long model starts last.
    Returns the results in job order."""

    def cost(job: dict) -> tuple:
        sched = model_schedule(job["group"], job["schedule"], job["steps"], job["recipe"])
        return job["group"] != "touch", -sched.total_steps(len(job["recordings"]))

    order = sorted(range(len(jobs)), key=lambda i: cost(jobs[i]))
    results: list = [None] * len(jobs)
    context = multiprocessing.get_context("spawn")
    with (
        ProcessPoolExecutor(
            max_workers=workers,
            mp_context=context,
            initializer=_exit_with_parent,
            initargs=(os.getpid(),),
        ) as pool,
        tqdm(total=len(jobs), desc=f"models ({workers} workers)", disable=not progress) as bar,
    ):
        futures = {
            pool.submit(_train_job, {**jobs[i], "threads": threads, "progress": False}): i
            for i in order
        }
        for future in as_completed(futures):
            i = futures[future]
            results[i] = future.result()
            bar.set_postfix_str(f"{jobs[i]['name']} {results[i]['wall_time_s']:.0f} s")
            bar.update()
    return results
