"""Small text: do the 36 glyphs read back at small sizes, by their centre-line and as drawn?

The glyphs are written as texts (`simulate`, the shipped models unless `--models` names a
folder of checkpoints searched first) at each size and touch asked for, `--chunk`
characters a text, and every character's marks are read among the 36 glyphs twice
(`hcvae_app.legibility.read_glyph`): by their centre-line, as a run reads them, and as
drawn (`centreline_radius=0`), as the reader did before the centre-line. For each size
and touch the result gives, per reader, the glyphs read wrongly or without the margin
(illegible) and the worst ratio of a glyph's distance to its runner-up's among the glyphs
read as themselves (legible: at most `LEGIBLE_RATIO`). docs/BENCHMARKS.md has
the current figures.

Usage: .venv/bin/python bench/bench_legibility.py [--cases 25:pen-short,20:pen-long,...]
       [--chunk 18] [--models DIR] [--out bench/results/legibility.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from drake_systems.plan import make_plan
from drake_systems.station import text_half_extent_m
from hcvae.generate import generate_text
from hcvae.letters import GLYPHS
from hcvae.pipeline import machine_description
from hcvae.registry import available_touches
from hcvae_app.legibility import LEGIBLE_RATIO, Reading
from hcvae_common.atomic import atomic_write_text

# (letter height [mm], touch): the sizes where the swing matters, largest first
DEFAULT_CASES = (
    "25:pen-short,20:pen-short,15:pen-short,20:pen-long,20:grinding-short,20:grinding-long"
)
READERS = ("centreline", "as_drawn")


def parse_cases(text: str) -> list[tuple[float, str]]:
    out = []
    for item in text.split(","):
        size, sep, touch = item.strip().partition(":")
        try:
            size_mm = float(size)
        except ValueError:
            size_mm = float("nan")
        if not sep or not touch or not np.isfinite(size_mm) or size_mm <= 0:
            raise ValueError(f"a case is SIZE_MM:TOUCH, such as 25:pen-short; got {item!r}")
        out.append((size_mm, touch))
    return out


def _reading(reading: Reading, legible: bool) -> dict:
    return {
        "read_as": reading.char,
        "runner_up": reading.runner_up,
        "ratio": reading.ratio,
        "legible": legible,
    }


def _text_run(job: dict) -> list[dict]:
    """One text written and read both ways: a row per character. The centre-line reading
    is the run's own (`summary["glyphs"]`); the marks are read again only as drawn."""
    import torch

    torch.set_num_threads(1)
    from drake_systems.scenario import Scenario
    from hcvae_app.legibility import glyph_boxes, read_glyph
    from hcvae_app.marks import MarkImage
    from hcvae_app.run import simulate

    scenario = Scenario(
        text=job["text"], size_mm=job["size_mm"], touch=job["touch"], model_dir=job["models"]
    )
    result = simulate(make_plan(scenario), progress=False, record_html=False)
    s = result.summary
    image = MarkImage.covering(result.marks)  # the image `simulate` read
    boxes = glyph_boxes(np.asarray(s["stroke_points"]), np.asarray(s["glyph_of_line"]))
    rows = []
    for g in s["glyphs"]:
        drawn = read_glyph(result.mark_image, image, boxes[g["index"]], centreline_radius=0.0)
        rows.append(
            {
                "char": g["char"],
                "centreline": None
                if g["read_as"] is None
                else _reading(
                    # the run's reading, from its summary (mm: the ratio needs no unit)
                    Reading(g["read_as"], g["chamfer_mm"], g["runner_up"], g["runner_up_mm"]),
                    g["legible"],
                ),
                "as_drawn": None if drawn is None else _reading(drawn, drawn.legible_as(g["char"])),
            }
        )
    return rows


def summarize(rows: list[dict]) -> dict:
    out = {}
    for reader in READERS:
        illegible = [r["char"] for r in rows if not (r[reader] and r[reader]["legible"])]
        ratios = {
            r["char"]: r[reader]["ratio"]
            for r in rows
            if r[reader] and r[reader]["read_as"] == r["char"]
        }
        worst = max(ratios, key=ratios.get) if ratios else None
        out[reader] = {
            "illegible": len(illegible),
            "illegible_glyphs": "".join(illegible),
            "worst_ratio": None if worst is None else ratios[worst],
            "worst_glyph": worst,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=DEFAULT_CASES, help="SIZE_MM:TOUCH, comma-separated")
    parser.add_argument("--chunk", type=int, default=18, help="characters a text")
    parser.add_argument("--models", type=Path, default=None, help="checkpoints searched first")
    parser.add_argument("--out", type=Path, default=Path("bench/results/legibility.json"))
    args = parser.parse_args(argv)
    try:
        cases = parse_cases(args.cases)
        if args.chunk < 1:
            raise ValueError(f"--chunk must be at least 1, got {args.chunk}")
        if args.models is not None and not args.models.is_dir():
            raise ValueError(f"--models {args.models}: not a folder")
        touches = available_touches(args.models)
        for _, touch in cases:
            if touch not in touches:
                raise ValueError(f"unknown touch {touch!r}; available: {', '.join(touches)}")
        texts = ["".join(GLYPHS[i : i + args.chunk]) for i in range(0, len(GLYPHS), args.chunk)]
        models = None if args.models is None else str(args.models.resolve())
        # each text laid out and decoded here, so that one that does not fit the plate
        # at its size is an error line, not a worker's traceback
        half = text_half_extent_m()
        for (size, touch), text in itertools.product(cases, texts):
            generate_text(text, touch, size_m=size * 1e-3, half_extent_m=half, model_dir=models)
    except ValueError as e:  # also TextError, UnknownModelError
        print(f"error: {e}", file=sys.stderr)
        return 2
    from hcvae_app.sweep import map_on_ray

    jobs = [
        {"text": t, "size_mm": size, "touch": touch, "models": models}
        for size, touch in cases
        for t in texts
    ]
    runs = map_on_ray(_text_run, jobs, desc="texts")
    results = []
    for k, (size, touch) in enumerate(cases):
        rows = [
            row
            for runs_of_text in runs[k * len(texts) : (k + 1) * len(texts)]
            for row in runs_of_text
        ]
        results.append({"size_mm": size, "touch": touch, **summarize(rows), "glyphs": rows})
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_legibility.py " + " ".join(sys.argv[1:] if argv is None else argv),
        "models": models or "shipped",
        "chunk": args.chunk,
        "legible_ratio": LEGIBLE_RATIO,
        "cases": results,
    }
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    for c in results:
        line = f"{c['size_mm']:g} mm {c['touch']}:"
        for reader in READERS:
            r = c[reader]
            worst = (
                "-" if r["worst_glyph"] is None else f"{r['worst_ratio']:.3f} ({r['worst_glyph']})"
            )
            line += f"  {reader} {r['illegible']}/{len(c['glyphs'])} illegible"
            line += f" [{r['illegible_glyphs']}], worst {worst}"
        print(line)
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
