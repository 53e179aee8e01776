"""Regenerates the paper's figures from our code, with measured numbers: the library
function under ``hcvae-reproduce`` (tools/reproduce_paper.py).

Writes ``<out>/reproduction/*.png``, ``<out>/reproduction/metrics.json`` and
``<out>/REPRODUCTION.md``. Every number on the page is read from the metrics this run wrote.
Simulations run in parallel worker processes; a failed run is reported and the others go on.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_systems.scenario import Scenario
from hcvae.demonstrator import TOUCHES
from hcvae.letters import LETTERS
from hcvae_common.atomic import atomic_write_text

FIG17_OFFSETS = (-1.0, 0.0, 1.0, 2.0)


@dataclass(frozen=True)
class FigurePlan:
    """What to draw: `quick` is a subset that finishes in minutes."""

    fig11_letters: tuple[str, ...]
    fig11_touch: str
    fig12_letters: tuple[str, ...]
    fig12_touches: tuple[str, ...]
    fig17_touch: str
    fig17_offsets: tuple[float, ...]
    pair_letter: str  # the letter of Figs. 13-14 and 17 (the paper's "W")
    generalisation_grid: tuple[int, int]  # (lengths, angles)
    word: str = "HELLO WORLD"  # a text written in one run (beyond the paper)

    @staticmethod
    def full() -> FigurePlan:
        return FigurePlan(
            LETTERS,
            "pen-short",
            ("A", "E", "K", "W", "Z"),
            TOUCHES,
            "grinding-long",
            FIG17_OFFSETS,
            "W",
            (12, 36),
        )

    @staticmethod
    def quick() -> FigurePlan:
        return FigurePlan(
            ("I", "L", "T"),
            "pen-short",
            ("I", "L"),
            ("pen-short", "grinding-short"),
            "grinding-short",
            (0.0, 2.0),
            "L",
            (5, 12),
            "LIT",
        )


@dataclass(frozen=True)
class Job:
    key: str
    scenario: Scenario


@dataclass
class JobResult:
    key: str
    ok: bool
    summary: dict = field(default_factory=dict)
    mark: np.ndarray | None = None
    mark_extent_m: tuple = ()
    mark_mode: str = ""
    t: np.ndarray | None = None
    series: dict = field(default_factory=dict)
    error: str = ""


def _run_job(job: Job) -> JobResult:
    """Runs in a worker process: one simulation, returning what the figures need."""
    import torch

    torch.set_num_threads(1)
    from drake_systems.plan import make_plan
    from hcvae_app.run import SimulationFailure, simulate

    stopped = ""
    try:
        r = simulate(make_plan(job.scenario), progress=False, record_html=False)
    except SimulationFailure as e:  # stopped at the safety limit: what ran is still a result
        if e.result is None:
            return JobResult(job.key, False, error=str(e))
        r, stopped = e.result, str(e)
    except Exception as e:  # reported, and the other runs go on
        return JobResult(
            job.key,
            False,
            error=f"{type(e).__name__}: {e} | {traceback.format_exc(limit=2)[-300:]}",
        )
    keep = ("x", "y", "x_cmd", "y_cmd", "fz", "fz_cmd", "stroke", "glyph")
    every = 5  # 5 ms is plenty for the figures
    return JobResult(
        job.key,
        True,
        summary=r.summary,
        error=stopped,
        mark=r.mark_image.astype(np.float32),
        mark_extent_m=r.mark_extent_m,
        mark_mode=r.mark_mode,
        t=r.log["t"][::every],
        series={k: r.log[k][::every].astype(np.float32) for k in keep},
    )


def plan_jobs(figures: FigurePlan) -> list[Job]:
    """The runs the figures need, each once (a letter's run serves every figure it is in)."""
    jobs: dict[str, Job] = {}

    def add(key: str, **fields) -> None:
        # the paper's configuration: Table II's force gain
        jobs.setdefault(key, Job(key, Scenario(**{"force_gain": "table2", **fields})))

    for c in figures.fig11_letters:
        add(f"{c}|{figures.fig11_touch}", char=c, touch=figures.fig11_touch)
    for t in figures.fig12_touches:
        for c in figures.fig12_letters:
            add(f"{c}|{t}", char=c, touch=t)
    w = figures.pair_letter
    for t in ("pen-short", "grinding-short"):  # Figs. 13-14
        add(f"{w}|{t}", char=w, touch=t)
    add("word", char=figures.word[0], touch="pen-short", text=figures.word)
    for fc in (True, False):
        for h in figures.fig17_offsets:
            key = f"fig17|{h:+.0f}|{'force' if fc else 'position'}"
            add(key, char=w, touch=figures.fig17_touch, height_offset_mm=h, force_control=fc)
    return list(jobs.values())


def run_jobs(jobs: list[Job], n_jobs: int, progress: bool = True) -> dict[str, JobResult]:
    """The simulations on Ray, through the sweep runner's `map_on_ray` (one worker per
    job slot); a run that fails is a result with its reason, and the others go on."""
    from hcvae_app.sweep import map_on_ray

    def report(_, result: JobResult) -> None:
        if not result.ok and progress:
            tqdm.write(f"run {result.key} failed: {result.error.splitlines()[0][:200]}")

    done = map_on_ray(
        _run_job, jobs, num_cpus=n_jobs, on_result=report, progress=progress, desc="simulations"
    )
    return {job.key: result for job, result in zip(jobs, done, strict=True)}


def reproduce(
    *,
    out_dir: str | os.PathLike = "docs",
    quick: bool = False,
    n_jobs: int | None = None,
    progress: bool = True,
) -> dict:
    """Writes the figures, metrics.json and REPRODUCTION.md; returns the metrics."""
    from hcvae_app import report_learning, report_page, report_simulation

    t0 = time.perf_counter()
    out = Path(out_dir)
    fig_dir = out / "reproduction"
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures = FigurePlan.quick() if quick else FigurePlan.full()
    n_jobs = n_jobs or os.cpu_count() or 1
    metrics: dict = {
        "quick": quick,
        "jobs": n_jobs,
        "plan": {k: list(v) if isinstance(v, tuple) else v for k, v in figures.__dict__.items()},
    }
    metrics["learning"] = report_learning.learning_figures(fig_dir, figures)
    jobs = plan_jobs(figures)
    results = run_jobs(jobs, n_jobs, progress)
    metrics["simulation"] = report_simulation.simulation_figures(fig_dir, figures, results)
    metrics["failed_runs"] = {k: r.error for k, r in results.items() if not r.ok}
    metrics["stopped_runs"] = {k: r.error for k, r in results.items() if r.ok and r.error}
    metrics["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(fig_dir / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    atomic_write_text(out / "REPRODUCTION.md", report_page.render_markdown(metrics))
    return metrics
