"""Any text (every capital and digit, words): legibility, speed and decoding time.

- legibility: every shipped glyph written alone with pen-short on the simulated arm, and
  read back from its marks among all the glyphs without being told which it is
  (`hcvae_app.legibility`); target 36 of 36;
- a 10-character text ("HELLO WORLD") simulated in one run: its real-time factor against
  the plant alone measured in the same run (target >= 2), and its characters read back;
- decoding a 10-character text (both levels, no simulation): median of 20, target < 100 ms;
- real handwriting: LASA's handwritten letters (7 repetitions of each shape) imported
  from a tablet and trained: how far the decoded letter is from the writer's mean.

Usage: .venv/bin/python bench/bench_text.py [--out bench/results/text.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from drake_systems.plan import make_plan
from hcvae.generate import generate_text
from hcvae.pipeline import machine_description
from hcvae.registry import available_letters
from hcvae_app.speed import plant_alone_rtf
from hcvae_common.atomic import atomic_write_text

TEXT = "HELLO WORLD"
SIZE_MM = 30.0


def _glyph_run(char: str) -> dict:
    import torch

    torch.set_num_threads(1)
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    s = simulate(
        make_plan(Scenario(char=char, touch="pen-short")), progress=False, record_html=False
    ).summary
    g = s["glyphs"][0]
    return {
        "char": char,
        "read_as": g["read_as"],
        "legible": g["legible"],
        "chamfer_mm": g["chamfer_mm"],
        "runner_up": g["runner_up"],
        "runner_up_mm": g["runner_up_mm"],
        "force_rmse_n": s["force_rmse_n"],
        "mark_precision": s["mark_precision"],
    }


def decode_time(repeats: int = 20) -> float:
    from drake_systems.station import text_half_extent_m

    half = text_half_extent_m()
    kwargs = dict(size_m=SIZE_MM * 1e-3, half_extent_m=half)
    generate_text(TEXT, "pen-short", **kwargs)  # models loaded once, as a station does
    times = []
    for seed in range(repeats):
        t0 = time.perf_counter()
        generate_text(TEXT, "pen-short", seed=seed, **kwargs)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def text_run() -> dict:
    from drake_systems.scenario import Scenario
    from hcvae_app.run import simulate

    reference = plant_alone_rtf()
    s = simulate(
        make_plan(Scenario(text=TEXT, size_mm=SIZE_MM, touch="pen-short")),
        progress=False,
        record_html=False,
    ).summary
    glyphs = s["glyphs"]
    return {
        "text": TEXT,
        "size_mm": SIZE_MM,
        "characters": len(glyphs),
        "read": "".join(g["read_as"] or "?" for g in glyphs),
        "legible": sum(g["legible"] for g in glyphs),
        "simulated_time_s": s["simulated_time_s"],
        "wall_time_s": s["wall_time_s"],
        "real_time_factor": s["real_time_factor"],
        "plant_alone_real_time_factor": reference,
        "ratio_to_plant_alone": s["real_time_factor"] / reference,
        "force_rmse_n": s["force_rmse_n"],
        "position_rmse_xy_m": s["position_rmse_xy_m"],
    }


def _chamfer(a: np.ndarray, b: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    return float(cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean()) / 2


def real_handwriting() -> dict:
    """Each LASA letter imported with the tablet importer, trained as a letter, decoded at
    z = 0: its lines against the mean of the writer's repetitions (symmetric chamfer
    distance), beside a straight stroke from its start to its end."""
    import tempfile

    from hcvae.device_logs import LASA_LETTERS, import_lasa_letters
    from hcvae.pipeline import train_models
    from hcvae.recording import CHANNEL, load_folder
    from hcvae.registry import stroke_order_model
    from hcvae.strokes import at_fractions

    dense = lambda p: at_fractions(p, np.linspace(0, 1, 400))  # noqa: E731
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        import_lasa_letters(tmp / "data", LASA_LETTERS)
        train_models(
            out_dir=tmp / "models", data_dir=tmp / "data", models="letters", progress=False
        )
        for char in LASA_LETTERS:
            model = stroke_order_model(char, tmp / "models")
            p = model.decode()
            via = np.r_[p[:1, :2], p[:, 3:5]]
            recs = load_folder(tmp / "data" / "letters" / char)
            mean = np.mean([dense(r.data[:, [CHANNEL["x"], CHANNEL["y"]]]) for r in recs], axis=0)
            out[char] = {
                "shape": LASA_LETTERS[char],
                "repetitions": len(recs),
                "lines": int(sum(model.lines_per_stroke)),
                "chamfer_to_mean_m": _chamfer(dense(via), mean),
                "straight_chamfer_to_mean_m": _chamfer(dense(np.array([mean[0], mean[-1]])), mean),
                "height_m": float(np.ptp(mean[:, 1])),
            }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("bench/results/text.json"))
    args = parser.parse_args()
    from hcvae_app.sweep import map_on_ray

    glyphs = available_letters()
    out = {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": machine_description(),
        "command": "bench/bench_text.py",
        "decode_10_characters_s": decode_time(),
        "text_run": text_run(),
        "real_handwriting": real_handwriting(),
    }
    runs = map_on_ray(_glyph_run, glyphs, desc="glyphs")
    out["glyphs"] = runs
    out["legible_glyphs"] = sum(r["legible"] for r in runs)
    out["total_glyphs"] = len(runs)
    atomic_write_text(args.out, json.dumps(out, indent=2) + "\n")
    t = out["text_run"]
    print(
        f"legible {out['legible_glyphs']}/{out['total_glyphs']}"
        + "".join(f" [{r['char']} read {r['read_as']}]" for r in runs if not r["legible"])
        + f"; '{TEXT}' read '{t['read']}', RTF {t['real_time_factor']:.2f} "
        f"(plant alone {t['plant_alone_real_time_factor']:.2f}); "
        f"decode {out['decode_10_characters_s'] * 1e3:.1f} ms -> {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
