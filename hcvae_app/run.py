"""Simulates a scenario and writes its results: the library function under
``hcvae-run`` (tools/run_diagram.py)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from tqdm import tqdm

from drake_systems.diagram import DiagramHandles, build_diagram
from drake_systems.force_logger import LogTable
from drake_systems.plan import Plan
from drake_systems.reach import check_reach
from drake_systems.scenario import Scenario
from drake_systems.signals import Command, Contact, index, span
from drake_systems.surfaces import MeshSurface, surface_contacts
from hcvae_app.fit import check_fit
from hcvae_app.legibility import read_glyphs
from hcvae_app.marks import make_marks
from hcvae_app.metrics import (
    drawing_measures,
    force_tracking,
    glyph_warnings,
    run_metrics,
    run_warnings,
)
from hcvae_common.atomic import check_writable_dir, staged_folder

_POSITION = span(Command, "x", "z")
_NORMAL = span(Command, "nx", "nz")
_UV = span(Command, "u", "v")
_FZ = index(Contact, "fz")
CHECK_PERIOD_S = 0.1  # the blow-up and safety checks run on the log this often


class SimulationFailure(RuntimeError):
    """The simulation blew up (NaN) or pressed harder than the safety limit.

    `result` holds what was simulated up to the stop (its log, marks and summary)."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    summary: dict
    log: LogTable
    marks: np.ndarray  # (K, signals.Mark), in the surface's coordinates (u, v)
    mark_image: np.ndarray
    mark_extent_m: tuple
    mark_mode: str
    out_dir: Path | None


def simulate(
    plan: Plan,
    *,
    out_dir: str | os.PathLike | None = None,
    progress: bool = True,
    record_html: bool = True,
    reach_check: bool = True,
    fit_check: bool = True,
    duration_s: float | None = None,
    fixed_command: bool = False,
    live: Meshcat | None = None,
    on_time: Callable[[float], None] | None = None,
) -> RunResult:
    """Builds and runs the station of `plan` (`drake_systems.plan.make_plan`); writes the
    run's files to `out_dir` (see `hcvae_app.outputs.write_outputs`) as one unit: into a
    new folder that replaces the earlier `out_dir` whole when every file is written, so
    that an interrupted or failed write leaves the earlier folder as it was, and a run
    refused before simulating creates nothing. `fixed_command` plays `plan.command` as it
    stands (`build_diagram`). With a served Meshcat `live`, the run goes in real time and
    is drawn there as it goes, the mark and the force included (`replay.LiveView`); the
    replay is recorded from it. `on_time` is told the simulated time as the run goes.

    Raises:
        PermissionError: `out_dir` cannot be written (found before simulating).
        SurfaceError: a mesh work piece that is not convex under the drawing.
        OutOfReachError: a command outside the arm's reach (found before simulating).
        FitError: the touch does not fit the letter's strokes, the work piece or the tool
            (`hcvae_app.fit.check_fit`, before simulating; `fit_check=False` skips it).
        SimulationFailure: NaN or a force over the safety limit; the log so far is written.
    """
    out = check_writable_dir(out_dir) if out_dir is not None else None
    fit = check_plan(plan, fit_check=fit_check, reach_check=reach_check)
    meshcat = live
    if meshcat is None and record_html and out is not None:
        from pydrake.geometry import StartMeshcat

        meshcat = StartMeshcat()
    # the station; its default context, the simulator's, starts at the plan's start pose
    diagram, h = build_diagram(plan, meshcat=meshcat, fixed_command=fixed_command)
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    end_time = plan.command.end_time if duration_s is None else float(duration_s)
    view = None
    if live is not None:
        from hcvae_app.replay import LiveView

        view = LiveView(live, plan)
        simulator.set_target_realtime_rate(1.0)

    def on_batch(t, contacts):
        if view is not None:
            view.update(t, contacts)
        if on_time is not None:
            on_time(root.get_time())

    simulator.Initialize()
    recording = meshcat is not None and record_html and out is not None
    if recording:
        h.meshcat_visualizer.StartRecording()
    wall0 = time.perf_counter()
    failure = _advance(simulator, h, end_time, plan.scenario, progress, on_batch)
    wall = time.perf_counter() - wall0
    result = _result(plan, h, root, wall=wall, failure=failure, fit=fit, out=out)
    if out is not None:
        from hcvae_app.outputs import write_outputs

        # every file into a new folder, which then replaces the earlier one whole
        with staged_folder(out) as stage:
            write_outputs(
                result,
                folder=stage,
                scenario=plan.scenario,
                diagram=diagram,
                meshcat=meshcat if recording else None,
                visualizer=h.meshcat_visualizer,
                plan=plan,
            )
    if failure:
        where = f"; the log so far is in {out / 'log.csv'}" if out else ""
        raise SimulationFailure(failure + where, result=result)
    return result


def check_plan(plan: Plan, *, fit_check: bool = True, reach_check: bool = True):
    """The checks of a plan's command before anything is built: a mesh work piece convex
    under the drawing, the touch's fit to the letter, work piece and tool, and the whole
    path within the arm's reach. Returns the fit (`hcvae_app.fit.check_fit`; None where
    `fit_check` is off).

    Raises:
        SurfaceError, FitError, OutOfReachError: as `simulate` says.
    """
    command, surface = plan.command, plan.cell.surface
    samples = command.at_times(np.arange(0.0, command.end_time, 2e-3)).T
    if isinstance(surface, MeshSurface):
        drawing = samples[index(Command, "stroke")] >= 0
        surface.check_convex_under(samples[_UV][:, drawing].T)  # SurfaceError
    fit = None
    if fit_check:
        fit = check_fit(
            samples,
            plan.stroke_points,
            half_extent_m=surface.half_extent_uv,
            tool=plan.tool.name,
            safety_force_n=plan.scenario.safety_force_n,
            touch_name=plan.touch.name,
            touch_length_range_m=plan.touch.length_range_m,
        )
    if reach_check:
        path = command.at_times(np.arange(0.0, command.end_time, 0.05)).T
        check_reach(
            plan.control_plant,
            plan.control_models.tip_frame,
            path[_POSITION].T,
            q_seed=plan.q_start,
            normals_W=path[_NORMAL].T,
        )
    return fit


def _result(plan: Plan, h: DiagramHandles, root, *, wall, failure, fit, out) -> RunResult:
    """The run's log, marks and summary, from the simulated context `root`."""
    logs = h.logger.logs(root)
    contacts = h.logger.contacts(logs["state"], logs.pop("contact_forces"), logs["contact"])
    return run_result(plan, h, root, logs, contacts, wall=wall, failure=failure, fit=fit, out=out)


def run_result(
    plan: Plan, h, root, logs: dict, contacts: np.ndarray, *, wall, failure, fit, out
) -> RunResult:
    """A run's log, marks, metrics and summary from its logged signals `logs` (the
    handles `h`' logger's, at `root`) and contact samples (the plant's ground truth in
    simulation, the wrist sensor's on a real arm)."""
    log = h.logger.assemble(logs.pop("t"), **{**logs, "contact": contacts})
    simulated_time_s, glyph_of_line = root.get_time(), plan.glyph_of_line
    mode = plan.tool.mark_mode
    marks, image, mark_image = make_marks(surface_contacts(contacts, plan.cell.surface), mode)
    metrics = run_metrics(log, marks, plan.stroke_points, mark_image, image)
    summary = {
        "simulated_time_s": simulated_time_s,
        "wall_time_s": wall,
        "real_time_factor": simulated_time_s / wall if wall > 0 else float("inf"),
        **metrics,
        # the touch's force oscillation as the work piece receives it
        "force_tracking": force_tracking(log),
        "safety_force_n": plan.scenario.safety_force_n,
        "completed": failure is None,
        "failure": failure,
        "warnings": run_warnings(metrics) if failure is None else [],
        "command_duration_s": plan.command.end_time,
        **plan.summary(),
        "fit": None if fit is None else asdict(fit),
        "notes": fit.notes
        if fit is not None
        else ["the touch's fit to the letter, work piece and tool was not checked"],
        "glyphs": [] if plan.drawing else read_glyphs(plan, glyph_of_line, mark_image, image),
        "glyph_of_line": glyph_of_line.tolist(),
    }
    if plan.drawing is not None:
        summary["drawing"]["measures"] = drawing_measures(marks, plan.drawing)
        summary["notes"] = [*summary["notes"], *plan.drawing.notes]
    if failure is None:
        summary["warnings"] += glyph_warnings(summary["glyphs"])
    return RunResult(
        summary=summary,
        log=log,
        marks=marks,
        mark_image=mark_image,
        mark_extent_m=image.extent_m,
        mark_mode=mode,
        out_dir=out,
    )


def _advance(
    simulator: Simulator,
    h: DiagramHandles,
    end_time: float,
    scenario: Scenario,
    progress: bool,
    on_batch=None,
) -> str | None:
    """Advances to `end_time` in steps of CHECK_PERIOD_S, checking the samples logged
    since the last check for NaN and for a contact force over the safety limit (a Python
    monitor on every 1 ms step would cost more than the rest of the loop; see
    docs/DESIGN.md), and handing their times and contact samples (`ForceLogger.contacts`)
    to `on_batch` (the live view). Returns why it stopped early, or None."""
    root = simulator.get_mutable_context()
    plant_context = h.plant.GetMyContextFromRoot(root)
    checked, t = 0, 0.0
    with tqdm(
        total=end_time,  # (rounded, it could end below the simulated time: tqdm warned)
        unit="sim s",
        desc=f"{scenario.label} {h.plan.touch.name}",
        disable=not progress,
        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]",
    ) as bar:
        while t < end_time - 1e-9:
            t = min(end_time, t + CHECK_PERIOD_S)
            try:
                simulator.AdvanceTo(t)
            except (
                RuntimeError,
                np.linalg.LinAlgError,
            ) as e:  # the solver's own failure, e.g. on a NaN
                first_line = str(e).splitlines()[0]
                return f"the simulation failed at t = {root.get_time():.3f} s: {first_line}"
            new = h.logger.logs(root, first=checked)
            times = new["t"]
            checked += len(times)
            bar.update(min(root.get_time(), end_time) - bar.n)
            finite = all(np.all(np.isfinite(new[k])) for k in ("state", "contact_forces"))
            if not finite or not np.all(np.isfinite(h.plant.GetPositions(plant_context))):
                return f"the simulation blew up (NaN) by t = {root.get_time():.3f} s"
            contacts = h.logger.contacts(new["state"], new["contact_forces"], new["contact"])
            if on_batch is not None:
                on_batch(times, contacts)
            fz = contacts[:, _FZ]
            if fz.size and fz.max() > scenario.safety_force_n:
                k = int(np.argmax(fz > scenario.safety_force_n))
                return (
                    f"contact force {fz[k]:.2f} N over the safety limit "
                    f"{scenario.safety_force_n:g} N at t = {times[k]:.3f} s"
                )
    return None
