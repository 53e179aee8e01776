"""Simulates a scenario and writes its results: the library function under run_diagram.py."""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from tqdm import tqdm

from drake_systems.diagram import build_diagram
from drake_systems.reach import check_reach
from drake_systems.scenario import Scenario
from hcvae.atomic import atomic_write_bytes, atomic_write_text
from hcvae.generate import stroke_order_model, touch_model

CONTACT_THRESHOLD_N = 0.25  # the paper's contact threshold, also for the simulated force


class SimulationFailure(RuntimeError):
    """The simulation blew up (NaN) or pressed harder than the safety limit.

    `result` holds what was simulated up to the stop (its log, marks and summary)."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    summary: dict
    log: np.ndarray  # (T, 1 + columns), t first
    columns: list[str]
    mark_image: np.ndarray
    mark_extent_m: tuple
    mark_mode: str
    out_dir: Path | None


def check_out_dir(out_dir: str | os.PathLike) -> Path:
    """Creates `out_dir` and proves it writable, before any simulation time is spent."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".write-test-"):
            pass
    except OSError as e:
        raise PermissionError(f"--out {out}: cannot write there ({e.strerror or e})") from None
    return out


def validate(scenario: Scenario) -> None:
    """Raises the one-line user errors (unknown letter, touch or tool) before any work."""
    stroke_order_model(scenario.char, scenario.model_dir)
    touch_model(scenario.touch, scenario.model_dir)
    _ = scenario.resolved_tool


def metrics(
    log: np.ndarray, columns: list[str], scenario: Scenario, mark_map, marks: np.ndarray
) -> dict:
    """Tracking metrics over the commanded-contact phase (stroke index >= 0), and how
    much of the commanded path the plate's `marks` cover."""
    col = {c: i + 1 for i, c in enumerate(columns)}
    drawing = log[:, col["stroke"]] >= 0
    path = log[:, [col["x_cmd"], col["y_cmd"]]].copy()
    path[~drawing] = np.nan  # pen-up travel is not part of the mark
    fz, fz_cmd = log[:, col["fz"]], log[:, col["fz_cmd"]]
    out = {"samples": int(len(log)), "drawing_samples": int(drawing.sum())}
    if drawing.any():
        ex = log[drawing, col["x"]] - log[drawing, col["x_cmd"]]
        ey = log[drawing, col["y"]] - log[drawing, col["y_cmd"]]
        ef = fz[drawing] - fz_cmd[drawing]
        touching = fz[drawing] > CONTACT_THRESHOLD_N
        out.update(
            {
                "position_rmse_x_m": float(np.sqrt(np.mean(ex**2))),
                "position_rmse_y_m": float(np.sqrt(np.mean(ey**2))),
                "position_rmse_xy_m": float(np.sqrt(np.mean(ex**2 + ey**2))),
                "force_rmse_n": float(np.sqrt(np.mean(ef**2))),
                "contact_fraction": float(touching.mean()),
                "mean_force_n": float(np.mean(fz[drawing])),
                "mean_force_cmd_n": float(np.mean(fz_cmd[drawing])),
            }
        )
    out["mark_completeness"] = mark_map.completeness(marks, path)
    out["max_force_n"] = float(np.max(fz)) if len(fz) else 0.0
    out["safety_force_n"] = scenario.safety_force_n
    return out


def simulate(
    scenario: Scenario,
    *,
    out_dir: str | os.PathLike | None = None,
    progress: bool = True,
    record_html: bool = True,
    reach_check: bool = True,
    duration_s: float | None = None,
) -> RunResult:
    """Builds and runs the station for `scenario`; writes the run's files to `out_dir`.

    Writes log.csv, summary.json, diagram.svg, plate.png, forces.png and replay.html.

    Raises:
        UnknownModelError, ValueError: unknown letter, touch or tool.
        PermissionError: `out_dir` cannot be written (found before simulating).
        OutOfReachError: a command outside the arm's reach (found before simulating).
        SimulationFailure: NaN or a force over the safety limit; the log so far is written.
    """
    validate(scenario)
    out = check_out_dir(out_dir) if out_dir is not None else None
    meshcat = None
    if record_html and out is not None:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    diagram, h = build_diagram(scenario, meshcat=meshcat)
    end_time = h.trajectory.end_time() if duration_s is None else float(duration_s)
    if reach_check:
        times = np.arange(0.0, h.trajectory.end_time(), 0.05)
        check_reach(
            h.control_plant,
            h.control_plant.GetFrameByName("tip"),
            np.array([h.trajectory.value(t)[:3, 0] for t in times]),
            q_seed=h.q0,
        )
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = h.plant.GetMyContextFromRoot(root)
    contact_sink = h.logger.sinks["contact"]
    failure: list[str] = []

    def check(since: int) -> int:
        """Blow-up and safety checks on the samples logged since the last check.

        (A per-step Simulator monitor in Python cost a quarter of the step budget.)"""
        log = contact_sink.FindLog(root)
        data, t = log.data(), log.sample_times()
        new, times = data[:, since:], t[since:]
        if not np.all(np.isfinite(new)) or not np.all(
            np.isfinite(h.plant.GetPositions(plant_context))
        ):
            failure.append(f"the simulation blew up (NaN) by t = {root.get_time():.3f} s")
        elif new.size and new[2].max() > scenario.safety_force_n:
            k = int(np.argmax(new[2] > scenario.safety_force_n))
            failure.append(
                f"contact force {new[2, k]:.2f} N over the safety limit {scenario.safety_force_n:g} N "
                f"at t = {times[k]:.3f} s"
            )
        return data.shape[1]

    simulator.Initialize()
    if meshcat is not None:
        h.meshcat_visualizer.StartRecording()
    wall0 = time.perf_counter()
    chunk, checked = 0.1, 0
    with tqdm(
        total=round(end_time, 3),
        unit="sim s",
        desc=f"{scenario.char} {h.touch.touch.name}",
        disable=not progress,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
    ) as bar:
        t = 0.0
        while t < end_time - 1e-9 and not failure:
            t = min(end_time, t + chunk)
            try:
                simulator.AdvanceTo(t)
            except RuntimeError as e:  # the solver's own failure, e.g. on a NaN
                failure.append(
                    f"the simulation failed at t = {root.get_time():.3f} s: {str(e).splitlines()[0]}"
                )
                break
            checked = check(checked)
            bar.update(round(root.get_time() - bar.n, 6))
    wall = time.perf_counter() - wall0
    sim_time = root.get_time()
    log = h.logger.table(root)
    columns = h.logger.columns
    marks = h.mark_map.marks(root)
    summary = {
        "simulated_time_s": sim_time,
        "wall_time_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else float("inf"),
        **metrics(log, columns, scenario, h.mark_map, marks),
        "completed": not failure,
        "failure": failure[0] if failure else None,
        "command_duration_s": h.trajectory.end_time(),
        "scenario": scenario.to_dict(),
        "q0": h.q0.tolist(),
        "touch_model": h.touch.touch.name,
        "checkpoints": {
            "stroke_order": h.stroke_order.model.checkpoint.path,
            "touch": h.touch.touch.checkpoint.path,
        },
    }
    result = RunResult(
        summary=summary,
        log=log,
        columns=columns,
        mark_image=h.mark_map.rasterize(marks),
        mark_extent_m=h.mark_map.extent_m,
        mark_mode=h.mark_map.mode,
        out_dir=out,
    )
    if out is not None:
        write_outputs(result, diagram=diagram, meshcat=meshcat, visualizer=h.meshcat_visualizer)
    if failure:
        where = f"; the log so far is in {out / 'log.csv'}" if out else ""
        raise SimulationFailure(failure[0] + where, result=result)
    return result


def write_outputs(result: RunResult, *, diagram, meshcat=None, visualizer=None) -> None:
    from drake_systems.pictures import diagram_svg, plot_forces, plot_plate
    from hcvae.plots import save_figure

    out = result.out_dir
    header = "t," + ",".join(result.columns)
    import io

    buf = io.StringIO()
    np.savetxt(buf, result.log, delimiter=",", header=header, comments="", fmt="%.6g")
    atomic_write_text(out / "log.csv", buf.getvalue())
    atomic_write_text(out / "summary.json", json.dumps(result.summary, indent=2) + "\n")
    atomic_write_bytes(out / "diagram.svg", diagram_svg(diagram, max_depth=1))
    save_figure(plot_plate(result), out / "plate.png")
    save_figure(plot_forces(result), out / "forces.png")
    if meshcat is not None and visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()
        atomic_write_text(out / "replay.html", meshcat.StaticHtml())
