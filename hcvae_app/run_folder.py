"""Where a run's files go when no folder is named: ``runs/<name>``, the name made of
what the scenario asks for beyond the defaults, and never over another scenario's run.

A run replaces its folder whole (`hcvae_app.run.simulate`). That is what a rerun of the
same scenario wants, and what a named ``--out`` asks for; but two scenarios that differ
only in, say, the arm would otherwise share ``runs/A-pen-short`` and the second would
replace the first. So the default name carries the arm, the work piece, the tool, the
seed and the faults where they are not the defaults, and a folder that holds another
scenario's run (its ``scenario.yaml`` differs) is left alone for ``<name>-2``, ``-3``,
and so on.
"""

from __future__ import annotations

import re
from pathlib import Path, PurePath

from drake_systems.scenario import Scenario

_DEFAULT = Scenario()


def _slug(text: str) -> str:
    """`text` as part of a folder name: letters, digits, '.', '+' and '_' kept, ':' and
    other characters dropped or made '_'."""
    return re.sub(r"[^A-Za-z0-9._+]+", "_", text.replace(":", "")).strip("_") or "_"


def _model_name(spec: str) -> str:
    """An arm's or mesh's name: a file's stem, or the name as given."""
    return PurePath(spec).stem if ("/" in spec or "." in PurePath(spec).name) else spec


def run_name(scenario: Scenario, touch_name: str, *, hardware: bool = False) -> str:
    """``<text>-<touch>``, then the method, arm, work piece, tool, seed and faults where
    they are not the defaults, then ``hardware`` for a run on a robot."""
    s = scenario
    parts = [s.label, touch_name]
    if s.touch_method != _DEFAULT.touch_method:
        parts.append(s.touch_method)
    if s.arm != _DEFAULT.arm:
        parts.append(_slug(_model_name(s.arm)))
    if s.surface != _DEFAULT.surface:
        kind, _, rest = s.surface.partition(":")
        parts.append(_slug(f"{kind}_{_model_name(rest)}" if kind == "mesh" else s.surface))
    if s.tool is not None:
        parts.append(s.tool)
    if s.seed is not None:
        parts.append(f"seed{s.seed}")
    if s.faults.label() != "none":
        parts.append(_slug(s.faults.label()))
    if hardware:
        parts.append("hardware")
    return "-".join(parts)


def run_folder(name: str, scenario_yaml: str, root: str | Path = "runs") -> Path:
    """``root/name``; where that folder exists and does not hold this scenario's run
    (``scenario.yaml`` with the text `scenario_yaml`), the first ``root/name-2``,
    ``-3``, ... that is free or holds it."""
    k = 1
    while True:
        folder = Path(root) / (name if k == 1 else f"{name}-{k}")
        held = folder / "scenario.yaml"
        if not folder.exists() or (held.is_file() and held.read_text() == scenario_yaml):
            return folder
        k += 1
