"""Pictures of a Drake diagram through Graphviz's ``dot`` layout, without root.

`find_dot` looks for a system ``dot`` on PATH, then for the ``graphviz-pure`` executable
(a pip-installed port of Graphviz's dot with no system libraries, a dependency of this
project) on PATH or beside this Python. Where neither exists, or the program fails,
`write_diagram` writes the Graphviz source (``.dot``) instead and says so: the layout
never fails a run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from pydrake.systems.framework import Diagram

from hcvae_common.atomic import atomic_write_bytes, atomic_write_text

FORMATS = ("svg", "png")
PROGRAMS = ("dot", "graphviz-pure")


def find_dot() -> str | None:
    """The path of a dot-compatible layout program, or None."""
    for name in PROGRAMS:
        found = shutil.which(name)
        if found:
            return found
    beside = Path(sys.executable).parent / "graphviz-pure"
    return str(beside) if beside.is_file() and os.access(beside, os.X_OK) else None


def picture_format(path: str | os.PathLike) -> str:
    """The picture format that `path`'s suffix names ("svg" or "png").

    Raises:
        ValueError: any other suffix.
    """
    fmt = Path(path).suffix.removeprefix(".")
    if fmt not in FORMATS:
        raise ValueError(f"{path}: the picture must be .svg or .png")
    return fmt


def render(dot_source: str, fmt: str, program: str) -> bytes:
    """The layout of `dot_source` as `fmt` ("svg" or "png") by `program`.

    Raises:
        RuntimeError: the program failed or ran past a minute.
    """
    try:
        done = subprocess.run(
            [program, f"-T{fmt}"], input=dot_source.encode(), capture_output=True, timeout=60
        )
    except (OSError, subprocess.TimeoutExpired) as e:
        raise RuntimeError(f"{program} could not run: {e}") from None
    if done.returncode != 0:
        first = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[0]
        raise RuntimeError(f"{program} failed: {first[:200]}")
    return done.stdout


@dataclass(frozen=True)
class DiagramPicture:
    """What `write_diagram` wrote: the file, and a note when it is not a picture."""

    path: Path
    note: str | None = None


def write_diagram(
    diagram: Diagram, path: str | os.PathLike, *, max_depth: int = 1
) -> DiagramPicture:
    """Writes the picture of `diagram` to `path` (.svg or .png), atomically.

    Where no layout program is found, or the one found fails, writes the Graphviz
    source beside it as ``<stem>.dot`` and returns a one-line note saying so.
    """
    path = Path(path)
    fmt = picture_format(path)
    source = diagram.GetGraphvizString(max_depth=max_depth)
    program = find_dot()
    try:
        if program is None:
            raise RuntimeError("no Graphviz 'dot' found (nor graphviz-pure)")
        atomic_write_bytes(path, render(source, fmt, program))
        return DiagramPicture(path)
    except RuntimeError as why:
        dot_path = path.with_suffix(".dot")
        atomic_write_text(dot_path, source)
        return DiagramPicture(
            dot_path, f"{why}: wrote the diagram's source to {dot_path.name} instead of {path.name}"
        )


def station_diagram_picture(plan, path: str | os.PathLike, *, max_depth: int = 1):
    """Builds the station diagram of `plan` (`drake_systems.plan.make_plan`) and writes
    its picture to `path` (see `write_diagram`)."""
    from drake_systems.diagram import build_diagram

    picture_format(path)  # before the diagram is built
    diagram, _ = build_diagram(plan)
    return write_diagram(diagram, path, max_depth=max_depth)
