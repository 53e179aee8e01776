"""Sweep throughput on Ray against the single-run speed, measured in the same run.

- single: N scenarios run one after another in this process (one worker, warm);
- pool: the same N on a plain process pool of one fresh (spawned) process per core, no
  Ray: what any scheduler gets from these cores, the processes' start and imports
  included;
- sweep: the same N through `hcvae_app.sweep.run_sweep` on a local Ray with one worker
  per core, Ray's start included.

Target: sweep throughput >= 0.9 x cores x single-run throughput, "i.e. Ray's overhead
<= 10 %". Two simulations on two cores also slow each other through the shared memory
and caches, which no scheduler removes; the pool separates that from Ray's own share
(the sweep against the pool).

Usage: .venv/bin/python bench/bench_sweep.py [--latents 2] [--out bench/results/sweep.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from drake_systems.plan import make_plan
from hcvae.letters import PAPER_LETTERS as LETTERS  # the figures in docs are for these
from hcvae.pipeline import machine_description
from hcvae_app.run import simulate
from hcvae_app.sweep import Grid, run_one, run_sweep, scenario_of
from hcvae_common.atomic import atomic_write_text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--latents", type=int, default=2, help="the 15 letters with z = 0 and N - 1 seeds"
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/sweep.json"))
    args = parser.parse_args()
    grid = Grid.from_mapping({"char": list(LETTERS), "seed": [None, *range(args.latents - 1)]})
    rows = grid.rows()
    cores = os.cpu_count() or 1
    simulate(
        make_plan(scenario_of(rows[0])), progress=False, record_html=False
    )  # warm up this process
    t0 = time.perf_counter()
    simulated = 0.0
    for row in rows:
        simulated += simulate(
            make_plan(scenario_of(row)), progress=False, record_html=False
        ).summary["simulated_time_s"]
    single = time.perf_counter() - t0
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(cores) as pool:
        pooled = pool.map(run_one, rows, chunksize=1)
    pool_wall = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = run_sweep(grid, Path(tmp) / "sweep", num_cpus=cores, progress=False)
        sweep = time.perf_counter() - t0
    ratio = (len(rows) / sweep) / (cores * len(rows) / single)
    in_tasks = sum(r["run_wall_s"] for r in result.rows)
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "runs": len(rows),
        "simulated_s": simulated,
        "single_process_wall_s": single,
        "pool_wall_s": pool_wall,
        "pool_completed": sum(bool(r["completed"]) for r in pooled),
        "sweep_wall_s": sweep,
        "sweep_completed": sum(bool(r["completed"]) for r in result.rows),
        "throughput_ratio_to_cores_x_single": ratio,
        "sum_of_task_walls_s": in_tasks,
        # what Ray itself adds: the sweep's wall time against its tasks' own times spread
        # over the workers (startup included); the rest of the gap to cores x single is
        # the runs slowing each other on shared cores, memory and caches
        "ray_overhead": sweep / (in_tasks / cores) - 1,
        # the sweep against the same runs on a plain process pool of as many processes
        "ray_against_pool": sweep / pool_wall - 1,
        "pool_throughput_ratio_to_cores_x_single": single / (cores * pool_wall),
        "parallel_slowdown_per_run": (in_tasks / len(rows)) / (single / len(rows)),
    }
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    print(
        f"{len(rows)} runs: one process {single:.1f} s, a plain pool of {cores} {pool_wall:.1f} s, "
        f"sweep on {cores} workers {sweep:.1f} s; throughput {ratio:.2f} x (cores x single), "
        f"the pool's {out['pool_throughput_ratio_to_cores_x_single']:.2f}; Ray against the pool "
        f"{out['ray_against_pool']:+.1%}, Ray's own overhead {out['ray_overhead']:.1%}, "
        f"each run {out['parallel_slowdown_per_run']:.2f}x slower beside another -> {args.out}"
    )


if __name__ == "__main__":
    main()
