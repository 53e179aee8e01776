"""A run as a user waits for it: `hcvae-run --char A --touch short` as a whole process
against its own simulation, and `hcvae-run --help`.

Each command is a fresh process (as a user starts it), run `--repeats` times after one
warm-up (the first run of a fresh checkout also compiles numba's caches). Recorded, as
medians:

- the whole process's wall time, and the simulation's own wall time inside it (the
  run's `summary.json`, `wall_time_s`): their ratio is the figure (target < 1.6);
- what the run spends outside the simulation, split into the imports (a process that
  only imports what the run imports and ends as a command ends,
  `hcvae_common.cli.exit_process`), planning and checking (`make_plan`, `check_plan`),
  and the rest (building the diagram, reading the marks, writing the files), each as a
  share of the whole;
- the interpreter's teardown that a command's exit leaves out: the same imports ended
  by the interpreter's usual exit, less the process above;
- the third-party libraries alone: a process that imports only the library modules the
  run's imports bring in (numpy, Drake, torch, scipy, numba, matplotlib, ...), ended as a
  command ends; the same less torch's and scipy's modules (`other_libraries_s`: the
  libraries a run without torch and scipy would still import, and which of torch's and
  scipy's modules they import themselves); and each package's share
  of the run's imports (`python -X importtime`, one pass; this project's packages
  together).
  `floor_over_simulation`, (simulation + libraries) / simulation, is the ratio a run
  would have if nothing but its libraries' imports came before the simulation and
  nothing after it: where it is over the target, the target cannot be met while the run
  uses those libraries (`other_floor_over_simulation`: nor without torch and scipy);
- `hcvae-run --help` (target < 1 s), against a process that only starts Python and
  imports numpy (its reference in the same run);
- reading the marks' legibility (`hcvae_app.legibility.read_glyphs`) of the run's 'A',
  `--repeats` times in one process after the run (target well under a second: < 0.5 s),
  against the simulation's wall time in that process.

Usage: .venv/bin/python bench/bench_startup.py [--repeats 5] [--out bench/results/startup.json]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from hcvae.pipeline import machine_description
from hcvae_common.atomic import atomic_write_text
from hcvae_common.cli import ArgumentParser

ROOT = Path(__file__).resolve().parents[1]
ENTRY = Path(sys.executable).parent / "hcvae-run"
TARGETS = {"whole_over_simulation": 1.6, "help_s": 1.0, "legibility_read_s": 0.5}
# what a run imports before it plans (hcvae_app.commands.run_diagram.run and simulate)
IMPORTS = "import drake_systems.plan, hcvae_app.run, hcvae_app.outputs"
ENDED = "; from hcvae_common.cli import exit_process; exit_process(0)"  # as a command ends
PLAN = """
import time
t0 = time.perf_counter()
from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae_app.run import check_plan
t1 = time.perf_counter()
check_plan(make_plan(Scenario(char="A", touch="pen-short")))
print(time.perf_counter() - t1)
"""

LEGIBILITY = """
import json, sys, time
from drake_systems.plan import make_plan
from drake_systems.scenario import Scenario
from hcvae_app.legibility import read_glyphs
from hcvae_app.marks import MarkImage
from hcvae_app.run import simulate
plan = make_plan(Scenario(char="A", touch="pen-short"))
result = simulate(plan, progress=False, record_html=False)
image = MarkImage.covering(result.marks)
reads = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    read_glyphs(plan, plan.glyph_of_line, result.mark_image, image)
    reads.append(time.perf_counter() - t0)
print(json.dumps({"reads_s": reads, "simulation_s": result.summary["wall_time_s"]}))
"""


# the third-party modules the run's imports bring in, in the order they came
LIBRARY_MODULES = (
    "import json, sys, sysconfig\nbefore = set(sys.modules)\n"
    + IMPORTS
    + """
site = tuple({sysconfig.get_paths()[k] + "/" for k in ("purelib", "platlib")})
modules = {
    name: (getattr(module, "__file__", None) or "") for name, module in list(sys.modules.items())
    if name not in before and not name.startswith("__editable__")
}
print(json.dumps([  # each with the folder of site-packages it is in
    (name, path.removeprefix(next(s for s in site if path.startswith(s))).split("/")[0])
    for name, path in modules.items() if path.startswith(site)
]))
"""
)
IMPORT_THESE = "import importlib, sys\n[importlib.import_module(name) for name in sys.argv[1:]]"
# the folders of torch and scipy in site-packages, left out of `other_libraries_s`
TORCH_AND_SCIPY = ("torch", "torchgen", "functorch", "scipy", "scipy.libs")
OURS = ("drake_systems", "hcvae", "hcvae_app", "hcvae_common")  # "this project"
STILL_LOADED = (  # the modules of torch and scipy that the modules given import
    IMPORT_THESE
    + "\nimport json\n"
    + f"print(json.dumps(sorted(n for n in sys.modules if n.split('.')[0] in {TORCH_AND_SCIPY!r})))"
)


def _python(*args: str) -> subprocess.CompletedProcess:
    """A fresh `python *args` in the checkout, its output captured."""
    return subprocess.run(
        [sys.executable, *args], check=True, cwd=ROOT, capture_output=True, text=True
    )


def _printed(*args: str):
    """The JSON value a fresh `python *args` prints last."""
    return json.loads(_python(*args).stdout.strip().splitlines()[-1])


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
    return time.perf_counter() - t0


def whole_run(repeats: int) -> dict:
    """The run as a process, its simulation, and its parts outside the simulation."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [str(ENTRY), "--char", "A", "--touch", "short", "--out", str(out)]
        _wall(cmd)  # warm-up
        listed = _printed("-c", LIBRARY_MODULES)
        modules = [name for name, _ in listed]
        others = [name for name, folder in listed if folder not in TORCH_AND_SCIPY]
        still_loaded = _printed("-c", STILL_LOADED, *others)
        libraries = [sys.executable, "-c", IMPORT_THESE + ENDED, *modules]
        other_libraries = [sys.executable, "-c", IMPORT_THESE + ENDED, *others]
        for _ in range(repeats):
            whole = _wall(cmd)
            summary = json.loads((out / "summary.json").read_text())
            imports = _wall([sys.executable, "-c", IMPORTS + ENDED])
            usual_exit = _wall([sys.executable, "-c", IMPORTS])
            libraries_s, other_libraries_s = _wall(libraries), _wall(other_libraries)
            plan_s = float(_printed("-c", PLAN))
            sim = summary["wall_time_s"]
            rows.append(
                {
                    "whole_s": whole,
                    "simulation_s": sim,
                    "imports_s": imports,
                    "plan_and_check_s": plan_s,
                    "rest_s": whole - sim - imports - plan_s,
                    "teardown_left_out_s": usual_exit - imports,
                    "libraries_s": libraries_s,
                    "other_libraries_s": other_libraries_s,
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    median = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    ratio = float(np.median([r["whole_s"] / r["simulation_s"] for r in rows]))
    floor = {
        k: float(np.median([1 + r[f"{k}libraries_s"] / r["simulation_s"] for r in rows]))
        for k in ("", "other_")
    }
    return {
        "runs": rows,
        "median": median,
        "whole_over_simulation": ratio,
        "floor_over_simulation": floor[""],
        "other_floor_over_simulation": floor["other_"],
        "other_libraries_still_load": still_loaded,
        "import_shares": import_shares(),
        "shares_of_whole": {
            k: median[k] / median["whole_s"]
            for k in ("simulation_s", "imports_s", "plan_and_check_s", "rest_s")
        },
    }


def import_shares() -> dict[str, float]:
    """Each top-level package's share of the run's imports (`-X importtime`'s own time of
    every module, summed by its top-level package; this project's packages together),
    largest first."""
    own: dict[str, int] = {}
    for line in _python("-X", "importtime", "-c", IMPORTS + ENDED).stderr.splitlines():
        fields = line.removeprefix("import time:").split("|")
        if len(fields) == 3 and fields[0].strip().isdigit():
            top = fields[2].strip().split(".")[0]
            top = "this project" if top in OURS else top
            own[top] = own.get(top, 0) + int(fields[0])
    total = sum(own.values())
    return {k: v / total for k, v in sorted(own.items(), key=lambda kv: -kv[1])}


def help_time(repeats: int) -> dict:
    _wall([str(ENTRY), "--help"])
    help_s = float(np.median([_wall([str(ENTRY), "--help"]) for _ in range(repeats)]))
    ref = float(np.median([_wall([sys.executable, "-c", "import numpy"]) for _ in range(repeats)]))
    return {"help_s": help_s, "python_and_numpy_s": ref, "help_over_reference": help_s / ref}


def legibility_read(repeats: int) -> dict:
    """The run's legibility reading, `repeats` times after the run in one process."""
    measured = _printed("-c", LEGIBILITY, str(repeats))
    read_s = float(np.median(measured["reads_s"]))
    return {
        **measured,
        "read_s": read_s,
        "read_over_simulation": read_s / measured["simulation_s"],
    }


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "startup.json")
    args = p.parse_args(argv)
    result = {
        "command": f"bench/bench_startup.py --repeats {args.repeats}",
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": machine_description(),
        "targets": TARGETS,
        "run": whole_run(args.repeats),
        "help": help_time(args.repeats),
        "legibility": legibility_read(args.repeats),
    }
    result["met"] = {
        "whole_over_simulation": result["run"]["whole_over_simulation"]
        < TARGETS["whole_over_simulation"],
        "help_s": result["help"]["help_s"] < TARGETS["help_s"],
        "legibility_read_s": result["legibility"]["read_s"] < TARGETS["legibility_read_s"],
    }
    atomic_write_text(args.out, json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: result[k] for k in ("help", "legibility", "met")}, indent=1))
    print(json.dumps(result["run"]["median"]), result["run"]["whole_over_simulation"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
