"""The tools a touch is learned and drawn with: one `ToolSpec` each.

The one home of these facts: the demonstrator, the importers, the data report, training,
the checkpoints, the station and the marks all read them here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ToolSpec:
    """One tool.

    Args:
        name: its name in scenarios and checkpoints.
        urdf: its model, relative to models_urdf/ (a ``tool_base`` link, the sensor's
            frame, and a ``tip`` frame).
        press_depth_m: how far below the surface the position command presses in
            contact, so that position control alone (no force information) gives about
            the demonstrated force.
        force_range_n: the normal force it is meant to press with [N]: a touch that asks
            for more is refused before a run (hcvae_app.fit), and the data report warns
            about demonstrations above it.
        mark_mode: the mark it leaves: "ink" (a pen's line) or "wear" (a grinder's
            removed depth).
        drawing_force_n: the normal force a drawing or a seam is pressed with where the
            scenario gives none [N]: what the shipped touches were demonstrated with (a
            letter's force is its stroke-order model's).
    """

    name: str
    urdf: str
    press_depth_m: float
    force_range_n: tuple[float, float]
    mark_mode: str
    drawing_force_n: float


# A pen writes with about 1 N (the demonstrations' 0.25 N contact threshold to a few N),
# a small grinding burr with a few to tens of N.
TOOL_SPECS: dict[str, ToolSpec] = {
    "pen": ToolSpec("pen", "tools/pen.urdf", 3.2e-4, (0.0, 5.0), "ink", 1.0),
    "grinder": ToolSpec("grinder", "tools/grinder.urdf", 3.3e-4, (0.0, 25.0), "wear", 3.5),
}
TOOLS: tuple[str, ...] = tuple(TOOL_SPECS)
# The tool a touch was learned with, by the first word of its name, for checkpoints that
# do not record it (the shipped ones before format 1.1) and for data folders named so.
TOOL_OF_PREFIX = {"pen": "pen", "grinding": "grinder", "grinder": "grinder"}
# The kinds of touch model: CVAE_traj, and the movement-primitive baselines
# (`hcvae.baselines`), here so that a scenario checks its method without importing torch
TOUCH_METHODS: tuple[str, ...] = ("cvae", "promp", "dmp")


def check_tool(tool: str) -> str:
    """`tool` if it is known; raises ValueError naming the known tools otherwise."""
    if tool not in TOOL_SPECS:
        raise ValueError(f"unknown tool {tool!r}; available: {', '.join(TOOLS)}")
    return tool


def tool_spec(tool: str) -> ToolSpec:
    """The `ToolSpec` of `tool`; raises ValueError naming the known tools otherwise."""
    return TOOL_SPECS[check_tool(tool)]


def tool_from_name(name: str) -> str | None:
    """The tool a touch's name implies ("pen-short" -> "pen"), or None."""
    return TOOL_OF_PREFIX.get(name.split("-")[0])
