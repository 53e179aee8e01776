"""The files of a run, each written atomically: scenario.yaml, log.csv, summary.json,
the diagram's picture, plate.png, forces.png and replay.html."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from hcvae_app.graphviz import write_diagram
from hcvae_app.pictures import plot_forces, plot_plate
from hcvae_common.atomic import atomic_write_text
from hcvae_common.figures import save_figure
from hcvae_common.typed import dump_yaml


def write_outputs(
    result, *, folder, scenario, diagram, meshcat=None, visualizer=None, plan=None
) -> list[str]:
    """Writes the run's files into `folder` (`hcvae_app.run.simulate` gives a staged one
    that then becomes ``result.out_dir``); returns notes for the user (e.g. that the
    diagram could only be written as Graphviz source). ``scenario.yaml`` is the scenario
    as run: ``hcvae-run --scenario`` of it runs it again."""
    out = Path(folder)
    notes = []
    scenario_text = dump_yaml(scenario)
    picture = write_diagram(diagram, out / "diagram.svg", max_depth=1)
    if picture.note:
        notes.append(picture.note)
    result.summary["diagram"] = picture.path.name
    result.summary["notes"] = result.summary.get("notes", []) + notes
    buf = io.StringIO()
    header = ",".join(result.log.header())
    np.savetxt(buf, result.log.data, delimiter=",", header=header, comments="", fmt="%.6g")
    atomic_write_text(out / "scenario.yaml", scenario_text)
    atomic_write_text(out / "log.csv", buf.getvalue())
    atomic_write_text(out / "summary.json", json.dumps(result.summary, indent=2) + "\n")
    plate, forces = plot_plate(result), plot_forces(result)
    save_figure(plate, out / "plate.png")
    save_figure(forces, out / "forces.png")
    if meshcat is not None and visualizer is not None:
        from hcvae_app.replay import add_replay_scene

        visualizer.StopRecording()
        if plan is not None:
            add_replay_scene(meshcat, visualizer.get_mutable_recording(), plan, result)
        visualizer.PublishRecording()
        atomic_write_text(out / "replay.html", meshcat.StaticHtml())
    return notes
