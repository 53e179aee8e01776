"""The tools a touch is learned and drawn with, and what each one can press.

The one home of these facts: the demonstrator, the importers, the data report, training,
the checkpoints and the station all read them here.
"""

from __future__ import annotations

TOOLS: tuple[str, ...] = ("pen", "grinder")
# The tool a touch was learned with, by the first word of its name, for checkpoints that
# do not record it (the shipped ones before format 1.1) and for data folders named so.
TOOL_OF_PREFIX = {"pen": "pen", "grinding": "grinder", "grinder": "grinder"}
# The normal force [N] each tool is meant to press with: a pen writes with about 1 N
# (the demonstrations' 0.25 N contact threshold to a few N), a small grinding burr with a
# few to tens of N. A touch that asks for more is refused before a run (hcvae_app.fit),
# and the data report warns about demonstrations above it.
FORCE_RANGE_N = {"pen": (0.0, 5.0), "grinder": (0.0, 25.0)}


def check_tool(tool: str) -> str:
    """`tool` if it is known; raises ValueError naming the known tools otherwise."""
    if tool not in TOOLS:
        raise ValueError(f"unknown tool {tool!r}; available: {', '.join(TOOLS)}")
    return tool


def tool_from_name(name: str) -> str | None:
    """The tool a touch's name implies ("pen-short" -> "pen"), or None."""
    return TOOL_OF_PREFIX.get(name.split("-")[0])
