"""Real arms and real work pieces: 'A' with pen-short at 0 mm offset on each
arm and each surface.

For each (arm, surface): the force RMSE along the normal (target <= 0.1 N), the tip's
RMSE in the surface's coordinates u, v (target <= 0.5 mm), the real-time factor and that
arm's plant-alone reference on the same surface measured in the same run (target: RTF
>= 2), and whether the marks read back as 'A' (`hcvae_app.legibility`). Writes the
results and a figure: the letter's marks on each arm and surface, its numbers beneath.

The mesh work piece is a 0.25 m sphere (an icosphere of 2562 vertices) written to a
temporary .obj: a convex dome, as a car body's panel.

Usage: .venv/bin/python bench/bench_arms.py [--out bench/results/arms.json]
    [--figure docs/figures/arms_surfaces.png] [--arms arm6,xarm6,panda,iiwa]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
from datetime import UTC, datetime
from pathlib import Path

from drake_systems.plan import make_plan
from hcvae.pipeline import cpu_model
from hcvae_common.atomic import atomic_write_text

ARMS = ("arm6", "xarm6", "panda", "iiwa")
TARGETS = {"force_rmse_n": 0.1, "uv_rmse_mm": 0.5, "real_time_factor": 2.0}


def surfaces(folder: Path) -> list[str]:
    import trimesh

    dome = folder / "dome.obj"
    trimesh.creation.icosphere(subdivisions=4, radius=0.25).export(dome)
    return ["plate", "tilted:20", "cylinder:0.1", f"mesh:{dome}"]


def one(arm: str, surface: str) -> dict:
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate
    from hcvae_app.speed import plant_alone_rtf

    scenario = Scenario(char="A", touch="pen-short", arm=arm, surface=surface)
    plan = make_plan(scenario)
    cell = plan.cell
    r = simulate(plan, progress=False, record_html=False)
    s = r.summary
    # the reference: this arm on this surface, with the contact solver the run used
    reference = plant_alone_rtf(solver=s["contact_solver"], seconds=2.0, cell=cell)
    g = s["glyphs"][0]
    return {
        "arm": arm,
        "surface": cell.surface.spec.label if cell.surface.spec.kind != "mesh" else "mesh:dome",
        "contact_solver": s["contact_solver"],
        "work_piece_centre_m": cell.surface.X_WS.translation().tolist(),
        "nominal_inertia": s["controller"]["nominal_inertia"],
        "completed": s["completed"],
        "force_rmse_n": s["force_rmse_n"],
        "uv_rmse_mm": s["position_rmse_xy_m"] * 1e3,
        "real_time_factor": s["real_time_factor"],
        "plant_alone_rtf": reference,
        "rtf_ratio_to_plant": s["real_time_factor"] / reference,
        "read_as": g["read_as"],
        "legible": g["legible"],
        "mark_precision": s["mark_precision"],
        "mark_completeness": s["mark_completeness"],
        "_image": r.mark_image,
        "_extent": r.mark_extent_m,
    }


def figure(rows: list[dict], arms, surface_labels, path: Path) -> None:
    from hcvae_app.pictures import draw_mark
    from hcvae_common.figures import new_figure, save_figure

    fig, axes = new_figure(
        len(arms),
        len(surface_labels),
        figsize=(3.2 * len(surface_labels), 3.4 * len(arms)),
        squeeze=False,
    )
    for row in rows:
        ax = axes[arms.index(row["arm"]), surface_labels.index(row["surface"])]
        draw_mark(ax, row["_image"], row["_extent"], "ink")
        ax.set_xlim(-30, 30)
        ax.set_ylim(-30, 30)
        ax.set_title(f"{row['arm']} on {row['surface']}", fontsize=9)
        ax.set_xlabel(
            f"F {row['force_rmse_n']:.3f} N  uv {row['uv_rmse_mm']:.2f} mm\n"
            f"RTF {row['real_time_factor']:.2f} (plant {row['plant_alone_rtf']:.2f})  "
            f"read '{row['read_as']}'",
            fontsize=8,
        )
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        "'A' with pen-short on each arm and work piece (each panel 60 x 60 mm of its u, v)",
        fontsize=11,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.98))  # (tight_layout alone lays the title over a row)
    save_figure(fig, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("bench/results/arms.json"))
    parser.add_argument("--figure", type=Path, default=Path("docs/figures/arms_surfaces.png"))
    parser.add_argument("--arms", default=",".join(ARMS))
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    arms = args.arms.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        specs = surfaces(Path(tmp))
        for arm in arms:
            for spec in specs:
                row = one(arm, spec)
                rows.append(row)
                print(
                    f"{arm:6s} {row['surface']:13s} force {row['force_rmse_n']:.3f} N  "
                    f"uv {row['uv_rmse_mm']:.3f} mm  RTF {row['real_time_factor']:.2f} "
                    f"(plant {row['plant_alone_rtf']:.2f})  read {row['read_as']}  "
                    f"[{row['contact_solver']}]",
                    flush=True,
                )
    labels = [r["surface"] for r in rows[: len(specs)]]
    figure(rows, arms, labels, args.figure)
    met = {
        "force_rmse_n": all(r["force_rmse_n"] <= TARGETS["force_rmse_n"] for r in rows),
        "uv_rmse_mm": all(r["uv_rmse_mm"] <= TARGETS["uv_rmse_mm"] for r in rows),
        "real_time_factor": all(r["real_time_factor"] >= 2.0 for r in rows),
        "legible": all(r["legible"] for r in rows),
    }
    result = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {
            "cpu": cpu_model(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
        },
        "command": "python bench/bench_arms.py",
        "targets": TARGETS,
        "met": met,
        "runs": [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows],
    }
    atomic_write_text(args.out, json.dumps(result, indent=1))
    print(json.dumps(met))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
