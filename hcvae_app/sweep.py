"""Sweeps: a grid of scenarios run on Ray, one table of results, heat maps; the library
function under ``hcvae-sweep`` (tools/sweep.py).

- Every run is a `drake_systems.scenario.Scenario`, executed as a Ray task. By default a
  local Ray starts inside the process (one worker per core); ``address`` joins a
  cluster, so a study scales past one machine.
- A run's result is written to ``DIR/runs/<run id>.json`` as soon as it finishes
  (atomically). A sweep started again skips the runs already there, so a killed sweep
  loses nothing that had finished.
- ``DIR/results.csv``: one row per run, the scenario's columns and the metrics of its
  summary (``force_rmse_n``, ``mark_completeness``, ``completed``, ``failure``, ...).
- ``DIR/heatmap_<metric>.png``: the metrics across the grid.

The grid is checked (letters, touches, tools, faults) before anything runs; a run that
crashes is recorded with its reason and the sweep goes on.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hcvae_common.atomic import atomic_write_text

# The grid's axes, in the order of the results' columns (the fields of `Grid`)
AXES = (
    "char",
    "touch",
    "tool",
    "height_offset_mm",
    "force_control",
    "dob",
    "fault",
    "seed",
    "touch_method",
    "arm",
    "surface",
    "surface_following",
    "friction_compensation",
)
# the axes whose values are on/off
ON_OFF_AXES = ("force_control", "dob", "surface_following", "friction_compensation")
METRICS = (
    "completed",
    "failure",
    "force_rmse_n",
    "position_rmse_xy_m",
    "contact_fraction",
    "mark_completeness",
    "mark_precision",
    "max_force_n",
    "mean_force_n",
    "real_time_factor",
    "simulated_time_s",
    "wall_time_s",
)
HEATMAP_METRICS = ("force_rmse_n", "mark_completeness")


def _on_off(value) -> bool:
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("on", "true", "1", "yes"):
        return True
    if text in ("off", "false", "0", "no"):
        return False
    raise ValueError(f"expected on or off, got {value!r}")


@dataclass(frozen=True)
class Grid:
    """The values of each axis; the sweep runs every combination.

    Args:
        char: letters. touch: touch models. tool: None for the touch's own tool.
        height_offset_mm: commanded height offsets. force_control, dob: on/off.
        fault: faults, one grid value each: "none" or NAME:VALUE (several joined by "+").
        seed: None for z = 0, or latent seeds. touch_method: cvae, promp, dmp.
        arm: arms (a name or a URDF/SDF path). surface: work pieces (plate, tilted:DEG,
            cylinder:RADIUS_M, mesh:PATH.obj), each placed as `hcvae-run` places it.
        surface_following: on/off (`drake_systems.scenario.Scenario.surface_following`).
        friction_compensation: on/off (`Scenario.friction_compensation`; off: the
            paper's law).
    """

    char: tuple[str, ...] = ("A",)
    touch: tuple[str, ...] = ("pen-short",)
    tool: tuple[str | None, ...] = (None,)
    height_offset_mm: tuple[float, ...] = (0.0,)
    force_control: tuple[bool, ...] = (True,)
    dob: tuple[bool, ...] = (True,)
    fault: tuple[str, ...] = ("none",)
    seed: tuple[int | None, ...] = (None,)
    touch_method: tuple[str, ...] = ("cvae",)
    arm: tuple[str, ...] = ("arm6",)
    surface: tuple[str, ...] = ("plate",)
    surface_following: tuple[bool, ...] = (False,)
    friction_compensation: tuple[bool, ...] = (True,)

    @classmethod
    def from_mapping(cls, data: dict) -> Grid:
        """A grid from a mapping of axis -> value or list of values (a YAML/JSON file)."""
        unknown = sorted(set(data) - set(AXES))
        if unknown:
            raise ValueError(f"unknown grid axis {unknown[0]!r}; axes: {', '.join(AXES)}")
        values = {}
        for axis, raw in data.items():
            items = raw if isinstance(raw, list | tuple) else [raw]
            if not items:
                raise ValueError(f"grid axis {axis!r} has no values")
            values[axis] = tuple(_read(axis, v) for v in items)
        return cls(**values)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Grid:
        """A grid from a YAML or JSON file (YAML is a superset of JSON)."""
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text())
        except OSError as e:
            raise ValueError(f"{path}: cannot read the grid ({e.strerror})") from None
        except yaml.YAMLError as e:
            raise ValueError(f"{path}: not YAML or JSON ({str(e).splitlines()[0]})") from None
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a grid file maps axes to values, e.g. char: [A, W]")
        return cls.from_mapping(data)

    def size(self) -> int:
        return math.prod(len(getattr(self, a)) for a in AXES)

    def rows(self) -> list[dict]:
        """Every combination, as a dict of axis -> value, in a fixed order."""
        return [
            dict(zip(AXES, combo, strict=True))
            for combo in itertools.product(*(getattr(self, a) for a in AXES))
        ]

    def varying(self) -> list[str]:
        return [a for a in AXES if len(getattr(self, a)) > 1]

    def check(self) -> None:
        """Raises ValueError, before anything runs, for a letter, touch or touch method
        with no model, or any row whose scenario is invalid (an offset out of range, a
        bad fault or tool, a touch with no known tool)."""
        from hcvae.generate import stroke_order_model, touch_model

        for c in self.char:
            stroke_order_model(c)  # raises, naming the letters available
        for t in self.touch:
            for m in self.touch_method:
                touch_model(t, method=m)  # raises, naming the touches available
        from drake_systems.diagram import cell_of

        tools_checked, cells_checked = set(), set()
        for row in self.rows():
            scenario = scenario_of(row)
            key = (row["touch"], row["tool"], row["touch_method"])
            if key not in tools_checked:
                _ = scenario.resolved_tool
                tools_checked.add(key)
            key = (row["arm"], row["surface"], scenario.resolved_tool)
            if key not in cells_checked:
                cell_of(scenario)  # an arm or surface that cannot be used, out of reach
                cells_checked.add(key)


def _read(axis: str, value):
    """One grid value of `axis` from a file's or the command line's text."""
    if axis in ON_OFF_AXES:
        return _on_off(value)
    if axis == "height_offset_mm":
        return float(value)
    if axis == "seed":
        return None if value in (None, "none", "None") else int(value)
    if axis == "tool":
        return None if value in (None, "auto", "none") else str(value)
    return str(value)


def scenario_of(row: dict):
    """The Scenario of one grid row."""
    from drake_systems.scenario import Faults, Scenario

    return Scenario(
        char=row["char"],
        touch=row["touch"],
        tool=row["tool"],
        height_offset_mm=row["height_offset_mm"],
        force_control=row["force_control"],
        dob=row["dob"],
        faults=Faults.parse(str(row["fault"]).split("+")),
        seed=row["seed"],
        touch_method=row["touch_method"],
        arm=row.get("arm", "arm6"),
        surface=row.get("surface", "plate"),
        surface_following=bool(row.get("surface_following", False)),
        # a row of a sweep from before the axis existed ran the paper's law
        friction_compensation=bool(row.get("friction_compensation", False)),
    )


def run_id(row: dict) -> str:
    """A readable, file-safe name that identifies a grid row."""
    parts = [
        row["char"],
        row["touch"],
        row["tool"] or "own-tool",
        f"h{row['height_offset_mm']:+g}mm",
        "force-on" if row["force_control"] else "force-off",
        "dob-on" if row["dob"] else "dob-off",
        row["fault"],
        f"seed{row['seed']}" if row["seed"] is not None else "z0",
        row["touch_method"],
    ]
    # the cell, where it is not the shipped one (older run names stay as they were)
    if row.get("arm", "arm6") != "arm6":
        parts.append(Path(row["arm"]).stem)
    if row.get("surface", "plate") != "plate":
        parts.append(
            Path(row["surface"]).stem if row["surface"].startswith("mesh:") else row["surface"]
        )
    if row.get("surface_following", False):
        parts.append("following")
    # named where on, so that a run of a sweep from before the axis (the paper's law,
    # no such part) is not taken for one with it
    if row.get("friction_compensation", False):
        parts.append("friction-comp")
    return re.sub(r"[^A-Za-z0-9.+=_-]", "_", "_".join(parts).replace(":", "="))


def run_one(row: dict) -> dict:
    """Runs one grid row; returns its row of results. Never raises: a crash is a result."""
    from hcvae_app.run import SimulationFailure, simulate

    t0 = time.perf_counter()
    try:
        summary = simulate(scenario_of(row), progress=False, record_html=False).summary
    except SimulationFailure as e:
        summary = {**(e.result.summary if e.result is not None else {}), "failure": str(e)}
        summary["completed"] = False
    except Exception as e:  # noqa: BLE001 (a sweep records every crash and goes on)
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        summary = {"completed": False, "failure": f"crashed: {type(e).__name__}: {first}"}
    out = {**row, **{k: summary.get(k) for k in METRICS}}
    out["warnings"] = " | ".join(summary.get("warnings", []) or [])
    out["run_wall_s"] = time.perf_counter() - t0
    return out


def map_on_ray(
    fn: Callable,
    items: list,
    *,
    address: str | None = None,
    num_cpus: int | None = None,
    on_result: Callable[[int, object], None] | None = None,
    progress: bool = True,
    desc: str = "runs",
) -> list:
    """fn(item) for every item as Ray tasks, results in item order; `on_result(i, r)` is
    called as each finishes. Starts a local Ray (one worker per core, or `num_cpus`)
    unless one is running or `address` names a cluster; shuts down what it started."""
    import ray

    started = False
    if not ray.is_initialized():
        kwargs = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        if address:
            ray.init(address=address, **kwargs)
        else:  # "local": a new instance of our own, not one another process started
            ray.init(address="local", num_cpus=num_cpus or os.cpu_count() or 1, **kwargs)
        started = True
    try:
        task = ray.remote(num_cpus=1)(fn)
        pending = {task.remote(item): i for i, item in enumerate(items)}
        results: list = [None] * len(items)
        with tqdm(total=len(items), desc=desc, disable=not progress, unit="run") as bar:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    results[i] = ray.get(ref)
                    if on_result is not None:
                        on_result(i, results[i])
                    bar.update()
        return results
    finally:
        if started:
            ray.shutdown()


@dataclass
class SweepResult:
    out_dir: Path
    rows: list[dict] = field(default_factory=list)
    ran: int = 0
    skipped: int = 0
    wall_time_s: float = 0.0


def run_sweep(
    grid: Grid,
    out_dir: str | os.PathLike,
    *,
    address: str | None = None,
    num_cpus: int | None = None,
    progress: bool = True,
) -> SweepResult:
    """Runs every row of `grid` not already in ``out_dir/runs/``; writes results.csv and
    the heat maps (module docstring)."""
    grid.check()
    out = Path(out_dir)
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rows = grid.rows()
    ids = [run_id(r) for r in rows]
    done = {}
    for rid in ids:
        path = runs / f"{rid}.json"
        if path.is_file():
            try:
                done[rid] = json.loads(path.read_text())
            except ValueError:
                pass  # a file from an older, broken write: run it again
    todo = [i for i, rid in enumerate(ids) if rid not in done]
    atomic_write_text(
        out / "grid.json", json.dumps({a: list(getattr(grid, a)) for a in AXES}, indent=2) + "\n"
    )

    def keep(k: int, result: dict) -> None:
        atomic_write_text(runs / f"{ids[todo[k]]}.json", json.dumps(result, indent=2) + "\n")

    t0 = time.perf_counter()
    if todo:
        map_on_ray(
            run_one,
            [rows[i] for i in todo],
            address=address,
            num_cpus=num_cpus,
            on_result=keep,
            progress=progress,
            desc=f"sweep ({len(todo)} of {len(rows)} runs to go)",
        )
    wall = time.perf_counter() - t0
    results = [json.loads((runs / f"{rid}.json").read_text()) for rid in ids]
    write_table(results, out / "results.csv")
    for metric in HEATMAP_METRICS:
        fig = heatmap(results, grid, metric)
        if fig is not None:
            from hcvae_common.figures import save_figure

            save_figure(fig, out / f"heatmap_{metric}.png")
    return SweepResult(
        out_dir=out, rows=results, ran=len(todo), skipped=len(done), wall_time_s=wall
    )


def write_table(results: Iterable[dict], path: Path) -> None:
    results = list(results)
    columns = [*AXES, *METRICS, "warnings", "run_wall_s"]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        writer.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in columns})
    atomic_write_text(path, buf.getvalue())


def heatmap(results: list[dict], grid: Grid, metric: str):
    """The metric over the grid: rows along the first varying axis, columns along the
    others combined (a mean over any rows that share a cell). None for a grid of one."""
    from hcvae_common.figures import new_figure

    axes = grid.varying()
    if not axes:
        return None
    row_axis, col_axes = axes[0], axes[1:]
    row_values = list(dict.fromkeys(r[row_axis] for r in results))
    col_keys = list(dict.fromkeys(tuple(r[a] for a in col_axes) for r in results))
    table = np.full((len(row_values), len(col_keys)), np.nan)
    for i, rv in enumerate(row_values):
        for j, ck in enumerate(col_keys):
            cell = [
                r[metric]
                for r in results
                if r[row_axis] == rv
                and tuple(r[a] for a in col_axes) == ck
                and r.get(metric) is not None
            ]
            if cell:
                table[i, j] = float(np.mean(cell))
    fig, ax = new_figure(
        figsize=(max(5.0, 0.45 * len(col_keys) + 2.5), max(3.0, 0.35 * len(row_values) + 1.5))
    )
    cmap = "viridis_r" if metric == "force_rmse_n" else "viridis"
    im = ax.imshow(table, aspect="auto", cmap=cmap)
    ax.set_yticks(range(len(row_values)), [str(v) for v in row_values], fontsize=7)
    labels = ["/".join(_short(a, v) for a, v in zip(col_axes, ck, strict=True)) for ck in col_keys]
    ax.set_xticks(range(len(col_keys)), labels or [""], rotation=90, fontsize=6)
    ax.set_ylabel(row_axis)
    ax.set_xlabel(" / ".join(col_axes) or "")
    fig.colorbar(im, ax=ax, label=metric, shrink=0.8)
    missing = int(np.isnan(table).sum())
    ax.set_title(f"{metric}" + (f" ({missing} cells failed: white)" if missing else ""), fontsize=9)
    fig.tight_layout()
    return fig


def _short(axis: str, value) -> str:
    if axis in ON_OFF_AXES:
        name = {
            "force_control": "force",
            "dob": "dob",
            "surface_following": "following",
            "friction_compensation": "friction comp.",
        }[axis]
        return f"{name} {'on' if value else 'off'}"
    if axis == "height_offset_mm":
        return f"{value:+g} mm"
    return str(value)
