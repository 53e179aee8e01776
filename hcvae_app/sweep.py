"""Sweeps: a grid of scenarios run on Ray, one table of results, its pictures; the library
function under ``hcvae-sweep`` (tools/sweep.py).

- Every run is a `drake_systems.scenario.Scenario`, executed as a Ray task. By default a
  local Ray starts inside the process (one worker per core); ``address`` joins a
  cluster, so a study scales past one machine.
- A run's result is written to ``DIR/runs/<run id>.json`` as soon as it finishes
  (atomically). A sweep started again skips the runs already there, so a killed sweep
  loses nothing that had finished.
- ``DIR/results.csv``: one row per run, the scenario's columns and the metrics of its
  summary (``force_rmse_n``, ``mark_completeness``, ``completed``, ``failure``, ...).
- ``DIR/<metric>.png``: the metrics across the grid, as small multiples (`panels`).

The grid is checked (letters, touches, tools, faults) before anything runs; a run that
crashes is recorded with its reason and the sweep goes on.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import itertools
import json
import math
import os
import re
import time
import typing
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from drake_systems.scenario import Faults, Scenario
from hcvae_common.atomic import atomic_write_text
from hcvae_common.typed import dump_yaml, flag_fields, flag_names, from_data
from hcvae_common.typed import value_of as typed_value

# The grid's axes, in the order of the results' columns: every Scenario field a flag can
# set, and "fault" (a label of `Faults`: "none", or NAME:VALUE joined by "+")
AXES = (*(f.name for f in flag_fields(Scenario)), "fault")
_FLAGS = flag_names(Scenario)  # an axis's flag, what a refusal names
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
PLOT_METRICS = ("force_rmse_n", "mark_completeness")
TABLE_PERIOD_S = 2.0  # results.csv is rewritten as runs finish, at most this often
MAX_RUNS = 10_000  # a grid over this many runs is refused unless asked for
# The fields a plan resolves from files and the cell: `Grid.check` plans one row for each
# combination of them (a row whose own latents or offset take the arm out of reach fails
# when it runs, and is recorded so)
_PLANNED = ("char", "text", "size_mm", "touch", "touch_method", "model_dir", "tool", "arm")
_PLANNED += ("flange", "base_pose", "surface", "work_piece")


@dataclass(frozen=True, eq=False)
class Grid:
    """The values of each axis over a base scenario; the sweep runs every combination.

    Args:
        values: axis (`AXES`) -> its values, in order; an axis not named keeps the base
            scenario's value.
        base: the scenario every row starts from (a scenario file's, or the defaults).
    """

    values: dict = field(default_factory=dict)
    base: Scenario = field(default_factory=Scenario)

    @classmethod
    def from_mapping(cls, data: dict, base: Scenario | None = None) -> Grid:
        """A grid from a mapping of axis -> value or list of values (a YAML/JSON file, or
        the command line's text), each checked against its field's type."""
        unknown = sorted(set(data) - set(AXES))
        if unknown:
            raise ValueError(f"unknown grid axis {unknown[0]!r}; axes: {', '.join(AXES)}")
        hints = typing.get_type_hints(Scenario)
        values = {}
        for axis in AXES:  # in the columns' order
            if axis not in data:
                continue
            raw = data[axis]
            items = raw if isinstance(raw, list | tuple) else [raw]
            if not items:
                raise ValueError(f"grid axis {axis!r} has no values")
            if axis == "fault":
                values[axis] = tuple(str(v) for v in items)
            else:
                where = f"{_FLAGS[axis]} (grid axis {axis})"
                values[axis] = tuple(typed_value(hints[axis], v, where) for v in items)
        return cls(values=values, base=base if base is not None else Scenario())

    @classmethod
    def from_file(cls, path: str | os.PathLike, base: Scenario | None = None) -> Grid:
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
        return cls.from_mapping(data, base)

    def axis(self, name: str) -> tuple:
        """The values of axis `name`: the grid's, or the base scenario's one."""
        if name in self.values:
            return self.values[name]
        return (self.base.faults.label(),) if name == "fault" else (getattr(self.base, name),)

    def size(self) -> int:
        return math.prod(len(self.axis(a)) for a in AXES)

    def rows(self) -> list[dict]:
        """Every combination, as a dict of axis -> value, in a fixed order."""
        return [
            dict(zip(AXES, combo, strict=True))
            for combo in itertools.product(*(self.axis(a) for a in AXES))
        ]

    def varying(self) -> list[str]:
        return [a for a in AXES if len(self.axis(a)) > 1]

    def check(self, max_runs: int | None = None) -> None:
        """Raises ValueError, before anything runs: for a grid of more than `max_runs`
        rows, for any axis value the scenario refuses (an offset out of range, a bad
        fault or tool; each value checked once, not each row), and for any combination
        of the models and the cell that cannot be planned (`make_plan`: a letter, touch
        or touch method with no model, a touch with no known tool, an arm or surface
        that cannot be used, a work piece out of reach)."""
        from drake_systems.plan import make_plan

        if max_runs is not None and self.size() > max_runs:
            raise ValueError(
                f"the grid has {self.size():,} runs, over --max-runs {max_runs:,} "
                "(give a larger --max-runs to run it)"
            )
        for axis in AXES:
            for value in self.axis(axis):
                scenario_of({axis: value}, self.base)
        planned = [a for a in _PLANNED if a in AXES]
        for combo in itertools.product(*(self.axis(a) for a in planned)):
            make_plan(scenario_of(dict(zip(planned, combo, strict=True)), self.base))


def scenario_of(row: dict, base: Scenario | None = None) -> Scenario:
    """The Scenario of one grid row over `base` (None: the defaults)."""
    fields = {k: v for k, v in row.items() if k in AXES and k != "fault"}
    scenario = from_data(
        Scenario, fields, defaults=base if base is not None else Scenario(), names=_FLAGS
    )
    if "fault" in row:
        scenario = replace(scenario, faults=Faults.parse(str(row["fault"]).split("+")))
    return scenario


def run_id(row: dict, base: Scenario | None = None) -> str:
    """A readable, file-safe name that identifies a grid row over `base`: the letter or
    text and the touch, each axis whose value is not the default, and a hash of the whole
    row and base (so that rows differing only in what the name shortens stay apart).
    Made from the row's values alone, without building its scenario: a grid's names are
    listed before anything runs."""
    base = base if base is not None else Scenario()
    parts = [_label(row.get("text") or row["char"]), str(row["touch"])]
    for axis in AXES:
        if axis in ("char", "text", "touch") or row[axis] == _DEFAULT_ROW[axis]:
            continue
        value = row[axis]
        if isinstance(value, bool):
            parts.append(f"{axis}={'on' if value else 'off'}")
        elif isinstance(value, str) and value.startswith("mesh:"):
            parts.append(f"{axis}=mesh={Path(value[5:]).stem}")
        elif isinstance(value, str) and os.sep in value:
            parts.append(f"{axis}={Path(value).stem}")
        elif isinstance(value, tuple):
            parts.append(f"{axis}={','.join(map(str, value))}")
        elif axis == "fault":
            parts.append(str(value))
        else:
            parts.append(f"{axis}={value}")
    digest = hashlib.sha1(
        (json.dumps(row, sort_keys=True, default=str) + _base_text(base)).encode()
    ).hexdigest()[:8]
    name = re.sub(r"[^A-Za-z0-9.,+=_-]", "_", "_".join(parts).replace(":", "="))
    return f"{name[:150]}_{digest}"


def _label(text: str) -> str:
    return "_".join(str(text).split())[:40]


@functools.lru_cache(maxsize=8)
def _base_text(base: Scenario) -> str:
    """The base scenario's YAML but its faults (a row's own), made once per base: it
    names every run of its grid."""
    return dump_yaml(replace(base, faults=Faults()))


_DEFAULT_ROW = {
    **{f.name: getattr(Scenario(), f.name) for f in flag_fields(Scenario)},
    "fault": "none",
}


def run_one(row: dict, base: Scenario | None = None) -> dict:
    """Runs one grid row; returns its row of results. Never raises: a crash is a result."""
    from drake_systems.plan import make_plan
    from hcvae_app.run import SimulationFailure, simulate

    t0 = time.perf_counter()
    try:
        plan = make_plan(scenario_of(row, base))
        summary = simulate(plan, progress=False, record_html=False).summary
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


def check_ray_address(address: str, timeout_s: float = 5.0) -> None:
    """Raises ValueError within `timeout_s` where nothing listens at `address`
    (``host:port`` or ``ray://host:port``): Ray's own connect retries for minutes."""
    import socket

    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"--address {address}: expected HOST:PORT or ray://HOST:PORT")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        raise ValueError(
            f"--address {address}: no Ray cluster answers there ({e.strerror or e})"
        ) from None


def _run_item(item: tuple[dict, Scenario]) -> dict:
    return run_one(*item)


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
    max_runs: int | None = None,
) -> SweepResult:
    """Runs every row of `grid` not already in ``out_dir/runs/``; writes results.csv (as
    runs finish, a whole table each time) and the heat maps (module docstring).

    Raises:
        ValueError: a grid over `max_runs`, a bad grid (`Grid.check`), or an `address`
            where no Ray cluster answers (found within seconds, before anything runs).
    """
    grid.check(max_runs)
    if address:
        check_ray_address(address)
    out = Path(out_dir)
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rows = grid.rows()
    ids = [run_id(r, grid.base) for r in rows]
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
        out / "grid.json", json.dumps({a: list(grid.axis(a)) for a in AXES}, indent=2) + "\n"
    )
    atomic_write_text(out / "base_scenario.yaml", dump_yaml(grid.base))

    table = {rid: done[rid] for rid in ids if rid in done}
    last_write = [0.0]

    def keep(k: int, result: dict) -> None:
        rid = ids[todo[k]]
        atomic_write_text(runs / f"{rid}.json", json.dumps(result, indent=2) + "\n")
        table[rid] = result
        if time.perf_counter() - last_write[0] > TABLE_PERIOD_S:  # a whole table each time
            write_table((table[r] for r in ids if r in table), out / "results.csv")
            last_write[0] = time.perf_counter()

    t0 = time.perf_counter()
    if todo:
        map_on_ray(
            _run_item,
            [(rows[i], grid.base) for i in todo],
            address=address,
            num_cpus=num_cpus,
            on_result=keep,
            progress=progress,
            desc=f"sweep ({len(todo)} of {len(rows)} runs to go)",
        )
    wall = time.perf_counter() - t0
    results = [json.loads((runs / f"{rid}.json").read_text()) for rid in ids]
    write_table(results, out / "results.csv")
    plot_sweep(results, grid, out)
    return SweepResult(
        out_dir=out, rows=results, ran=len(todo), skipped=len(done), wall_time_s=wall
    )


def plot_sweep(results: list[dict], grid: Grid, out: Path) -> list[Path]:
    """Writes ``DIR/<metric>.png`` for each of `PLOT_METRICS` (`panels`)."""
    from hcvae_common.figures import save_figure

    written = []
    for metric in PLOT_METRICS:
        fig = panels(results, grid, metric)
        if fig is not None:
            save_figure(fig, out / f"{metric}.png")
            written.append(out / f"{metric}.png")
    return written


def read_table(path: Path, grid: Grid | None = None) -> list[dict]:
    """The rows of a sweep's results.csv, with its booleans, numbers and empty cells
    (None) read back, and each of `grid`'s axes as the grid's own value (the letter "1"
    stays a letter)."""
    axes = {} if grid is None else {a: {str(v): v for v in grid.axis(a)} for a in AXES}

    def value(column: str, text: str):
        if text in axes.get(column, {}):
            return axes[column][text]
        if text == "":
            return None
        if text in ("True", "False"):
            return text == "True"
        try:
            return float(text)
        except ValueError:
            return text

    with open(path, newline="") as f:
        return [{k: value(k, v) for k, v in row.items()} for row in csv.DictReader(f)]


def write_table(results: Iterable[dict], path: Path) -> None:
    results = list(results)
    columns = [*AXES, *METRICS, "warnings", "run_wall_s"]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    for r in results:
        writer.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in columns})
    atomic_write_text(path, buf.getvalue())


MAX_SIDE_BY_SIDE = 4
FAILED_COLOR = "#d62728"


def _layout(grid: Grid) -> tuple[str | None, str | None, list[str]]:
    """How a sweep is drawn: (the x axis of each panel, the side-by-side axis, the axes
    of the panels). The x axis has the most values; side by side, a switch (the DOB on
    and off) or else the axis of fewest values, up to `MAX_SIDE_BY_SIDE`."""
    axes = sorted(grid.varying(), key=lambda a: -len(grid.axis(a)))
    if not axes:
        return None, None, []
    inner, rest = axes[0], axes[1:]
    switches = [a for a in rest if all(isinstance(v, bool) for v in grid.axis(a))]
    few = sorted(
        (a for a in rest if len(grid.axis(a)) <= MAX_SIDE_BY_SIDE), key=lambda a: len(grid.axis(a))
    )
    hue = (switches or few or [None])[0]
    return inner, hue, [a for a in rest if a != hue]


def panels(results: list[dict], grid: Grid, metric: str):
    """The metric over the grid as small multiples: one panel per combination of the
    outer axes, the inner axis along x, one bar per value of the side-by-side axis, and
    each failed run marked with a red cross and its reason. None for a grid of one."""
    from hcvae_common.figures import new_figure

    inner, hue, outer = _layout(grid)
    if inner is None:
        return None
    keys = list(dict.fromkeys(tuple(r[a] for a in outer) for r in results))
    xs = list(dict.fromkeys(r[inner] for r in results))
    hues = list(dict.fromkeys(r[hue] for r in results)) if hue else [None]
    ncols = min(len(keys), 2 if len(xs) > 8 else 4)
    nrows = math.ceil(len(keys) / ncols)
    width = max(4.0, 0.32 * len(xs) * max(1, len(hues)) / 2 + 2.0)
    fig, axs = new_figure(
        nrows, ncols, figsize=(min(16.0, width * ncols), 2.6 * nrows + 0.6), squeeze=False,
        sharey=True,
    )  # fmt: skip
    bar = 0.8 / len(hues)
    cells: dict[tuple, list[dict]] = {}
    for r in results:
        cells.setdefault(
            (tuple(r[a] for a in outer), r[hue] if hue else None, r[inner]), []
        ).append(r)
    values = [r[metric] for r in results if r.get("completed") and r.get(metric) is not None]
    positive = [v for v in values if v > 0]
    # a metric over decades (force RMSE with force control off) on a log scale
    log = len(positive) == len(values) > 0 and max(positive) > 100 * min(positive)
    for ax, key in zip(axs.flat, keys, strict=False):
        for h, hv in enumerate(hues):
            for i, xv in enumerate(xs):
                cell = cells.get((key, hv, xv), [])
                x = i - 0.4 + (h + 0.5) * bar
                done = [r[metric] for r in cell if r.get("completed") and r.get(metric) is not None]
                if done:  # matplotlib's own colour cycle, C0, C1, ...
                    ax.bar(x, float(np.mean(done)), bar * 0.9, color=f"C{h}",
                           label=_short(hue, hv) if hue and i == 0 else None)  # fmt: skip
                failed = [r for r in cell if not r.get("completed")]
                if failed:  # at the panel's foot, in axes coordinates along y
                    foot = ax.get_xaxis_transform()
                    ax.plot(x, 0.04, "x", color=FAILED_COLOR, ms=7, mew=2, transform=foot)
                    why = _failure_word(failed[0].get("failure"))
                    ax.text(x, 0.09, why, rotation=90, fontsize=6, color=FAILED_COLOR,
                            ha="center", va="bottom", transform=foot)  # fmt: skip
        ax.set_xticks(range(len(xs)), [_short(inner, v) for v in xs], rotation=45, ha="right",
                      fontsize=7)  # fmt: skip
        title = ", ".join(_short(a, v) for a, v in zip(outer, key, strict=True))
        ax.set_title(title, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        if log:
            ax.set_yscale("log")
    for ax in axs.flat[len(keys) :]:
        ax.set_visible(False)
    for ax in axs[:, 0]:
        ax.set_ylabel(metric, fontsize=8)
    if hue:
        axs.flat[0].legend(fontsize=7, title=hue.replace("_", " "), title_fontsize=7)
    fig.suptitle(f"{metric} by {inner.replace('_', ' ')}; failed runs: red x", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    return fig


_FAILURE_WORDS = (  # a failed run's reason, as its mark on the picture names it
    ("over the safety limit", "force limit"),
    ("NaN", "NaN"),
    ("simulation failed", "solver failed"),
    ("reach", "out of reach"),
)


def _failure_word(failure: str | None) -> str:
    """A failed run's reason in a few words, for its mark on the picture."""
    text = failure or "failed"
    for pattern, word in _FAILURE_WORDS:
        if pattern in text:
            return word
    return " ".join(text.split(":")[0].split()[:3])


def _short(axis: str, value) -> str:
    if isinstance(value, bool):
        return f"{axis.replace('_', ' ')} {'on' if value else 'off'}"
    if axis == "height_offset_mm":
        return f"{value:+g} mm"
    return str(value)
