"""Drawings and seams: any vector drawing or seam written with a learned touch.

- Speed: the 20-path logo (docs/examples/logo.svg) read, fitted at 60 mm and decoded
  with pen-short, in one process (target < 1 s), against planning 'A' in the same
  process (the ratio is the speed; the absolute time is the target).
- Fit: the logo at 60 mm with pen-short on the tilted plate (tilted:20): the mean
  chamfer distance of the marks to its paths, the touch's own swing included (target
  <= 1.5 mm), the worst over the seeds.
- Seam: docs/examples/seam_cylinder.csv (3D points on cylinder:0.05, projected onto it)
  ground with grinding-short and `--surface-following` (as a grinder on a part is run:
  the force error integrated in contact, the surface's slope followed): the force RMSE
  along the surface normal (target <= 0.1 N), the worst over the seeds. The same seam
  with the paper's law alone (`seam_paper_law`) is recorded beside it.

Writes bench/results/drawing.json and docs/figures/drawing_example.png (both marks).

Usage: .venv/bin/python bench/bench_drawing.py [--seeds none,1,2]
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text
from hcvae_common.cli import ArgumentParser

ROOT = Path(__file__).resolve().parents[1]
LOGO = ROOT / "docs" / "examples" / "logo.svg"
SEAM = ROOT / "docs" / "examples" / "seam_cylinder.csv"
TARGETS = {"logo_read_fit_decode_s": 1.0, "logo_chamfer_mm": 1.5, "seam_force_rmse_n": 0.1}


def speed() -> dict:
    """The logo read, fitted and decoded, and 'A' planned, each timed in this process
    after one warm-up (the imports and the models' first load are not the drawing's)."""
    from drake_systems.plan import make_plan
    from drake_systems.scenario import Scenario
    from drake_systems.station import text_half_extent_m
    from hcvae.drawing import svg_drawing
    from hcvae.generate import generate_drawing

    def logo():
        d = svg_drawing(LOGO, half_extent_m=text_half_extent_m(), size_m=0.06)
        generate_drawing(d, "pen-short")
        return d

    def plan_a():
        make_plan(Scenario(char="A"))

    logo(), plan_a()
    best = {}
    for name, f in (("logo", logo), ("plan_A", plan_a)):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        best[name] = float(np.median(times))
    d = logo()
    return {
        "logo_paths": len(d.names),
        "logo_strokes": len(d.strokes),
        "logo_lines": int(sum(d.lines_per_stroke)),
        "logo_read_fit_decode_s": best["logo"],
        "plan_A_s": best["plan_A"],
        "logo_over_plan_A": best["logo"] / best["plan_A"],
        "pen_up_mm": d.pen_up_m * 1e3,
        "pen_up_source_order_mm": d.pen_up_source_m * 1e3,
    }


def runs(seeds: list[int | None]) -> tuple[dict, dict]:
    """The logo on the tilted plate and the seam on the cylinder, for each seed; returns
    the figures and the last results of each (for the picture)."""
    from drake_systems.plan import make_plan
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    seam = dict(path_on_surface=str(SEAM), surface="cylinder:0.05", touch="grinding-short")
    scenarios = {
        "logo": dict(svg=str(LOGO), size_mm=60.0, surface="tilted:20", touch="pen-short"),
        "seam": dict(**seam, surface_following=True),
        "seam_paper_law": seam,
    }
    rows, last = [], {}
    for name, fields in scenarios.items():
        for seed in seeds:
            r = simulate(
                make_plan(Scenario(seed=seed, **fields)), progress=False, record_html=False
            )
            s, m = r.summary, r.summary["drawing"]["measures"]
            rows.append(
                {
                    "run": name,
                    "seed": seed,
                    "completed": s["completed"],
                    "chamfer_mm": m["chamfer_m"] * 1e3,
                    "chamfer_ratio": m["chamfer_ratio"],
                    "completeness": m["completeness"],
                    "precision": m["precision"],
                    "force_rmse_n": s["force_rmse_n"],
                    "mean_force_n": s["mean_force_n"],
                    "mean_force_cmd_n": s["mean_force_cmd_n"],
                    "real_time_factor": s["real_time_factor"],
                    "force_tracking": s["force_tracking"],
                }
            )
            print(json.dumps(rows[-1]), flush=True)
            last[name] = r
    logo = [r for r in rows if r["run"] == "logo"]
    seam = [r for r in rows if r["run"] == "seam"]
    paper_law = [r for r in rows if r["run"] == "seam_paper_law"]
    worst = {
        "logo_chamfer_mm": max(r["chamfer_mm"] for r in logo),
        "logo_completeness_min": min(r["completeness"] for r in logo),
        "logo_precision_min": min(r["precision"] for r in logo),
        "seam_force_rmse_n": max(r["force_rmse_n"] for r in seam),
        "seam_chamfer_mm": max(r["chamfer_mm"] for r in seam),
        "seam_paper_law_force_rmse_n": max(r["force_rmse_n"] for r in paper_law),
    }
    return {"runs": rows, "worst": worst}, last


def figure(last: dict, path: Path) -> None:
    from hcvae_app.pictures import plot_plate
    from hcvae_common.figures import new_figure, save_figure

    fig, ax = new_figure(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.5, 1]})
    plot_plate(last["logo"], ax=ax[0])
    plot_plate(last["seam"], ax=ax[1])
    fig.tight_layout()
    save_figure(fig, path)


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__)
    p.add_argument("--seeds", default="none,1,2", help="comma-separated; none: z = 0")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "drawing.json")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "drawing_example.png")
    args = p.parse_args(argv)
    seeds = [None if s.strip() == "none" else int(s) for s in args.seeds.split(",")]
    result = {
        "command": "bench/bench_drawing.py --seeds " + args.seeds,
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": machine_description(),
        "targets": TARGETS,
        "speed": speed(),
    }
    quality, last = runs(seeds)
    result.update(quality)
    w, sp = result["worst"], result["speed"]
    result["met"] = {
        "logo_read_fit_decode_s": sp["logo_read_fit_decode_s"] < TARGETS["logo_read_fit_decode_s"],
        "logo_chamfer_mm": w["logo_chamfer_mm"] <= TARGETS["logo_chamfer_mm"],
        "seam_force_rmse_n": w["seam_force_rmse_n"] <= TARGETS["seam_force_rmse_n"],
    }
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    figure(last, args.figure)
    print(json.dumps({"speed": sp, "worst": w, "met": result["met"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
