"""The house rules that code review would otherwise have to catch: the layers, one
LeafSystem per file, and library imports without side effects."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIBRARY = ("hcvae", "hcvae_common", "drake_systems", "hcvae_app")
# drake_systems' modules that are not a LeafSystem: the diagram and what it and its
# systems are built from
DIAGRAM_MODULES = {
    "chain_kinematics",
    "command_samples",
    "__init__",
    "signals",
    "diagram",
    "plan",
    "dynamics",
    "contact_stiffness",
    "hardware",
    "faults",
    "controller_steps",
    "scenario",
    "station",
    "reach",
    "force_logger",
    "arm",
    "surfaces",
    "surface_spec",
}


def _leaf_systems(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    return [
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef)
        and any(getattr(b, "id", getattr(b, "attr", "")) == "LeafSystem" for b in node.bases)
    ]


def test_drake_systems_holds_leaf_systems_signals_and_the_diagram():
    for path in sorted((ROOT / "drake_systems").glob("*.py")):
        systems = _leaf_systems(path)
        if path.stem in DIAGRAM_MODULES:
            assert not systems, f"{path.name} is not a system's file but defines {systems}"
        else:
            assert len(systems) == 1, f"{path.name}: one LeafSystem per file, found {systems}"


def test_the_app_is_not_imported_by_the_lower_layers():
    """hcvae (learning) and drake_systems (simulation) never import the app."""
    for package in ("hcvae", "drake_systems", "hcvae_common"):
        for path in (ROOT / package).glob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.ImportFrom | ast.Import):
                    names = (
                        [node.module]
                        if isinstance(node, ast.ImportFrom)
                        else [a.name for a in node.names]
                    )
                    assert not any(n and n.startswith("hcvae_app") for n in names), path


def test_no_code_edits_sys_path():
    for folder in ("tools", "tests", "bench", *LIBRARY):
        for path in (ROOT / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Attribute) and node.attr in ("insert", "append"):
                    target = node.value
                    assert not (
                        isinstance(target, ast.Attribute)
                        and target.attr == "path"
                        and getattr(target.value, "id", "") == "sys"
                    ), f"{path} edits sys.path"


def test_importing_the_library_changes_nothing_global():
    """No matplotlib backend chosen, pyplot not loaded, no logging filter installed."""
    modules = [
        f"{p.name}.{m.stem}" if m.stem != "__init__" else p.name
        for p in (ROOT / name for name in LIBRARY)
        for m in sorted(p.rglob("*.py"))
        if "commands" not in m.parts
    ]
    code = "\n".join(
        [
            "import importlib, logging, sys",
            f"for m in {modules!r}: importlib.import_module(m)",
            "import matplotlib",
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'",
            "assert matplotlib.rcParams._get('backend') is matplotlib.rcsetup._auto_backend_sentinel"
            ", matplotlib.rcParams._get('backend')",
            "for name in ['', 'drake', *logging.root.manager.loggerDict]:",
            "    assert not logging.getLogger(name).filters, name",
            "print('ok', len(sys.modules))",
        ]
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.startswith("ok"), r.stderr[-2000:]


def test_no_function_is_over_100_lines():
    """A function that long holds several jobs: split it."""
    long = []
    for package in LIBRARY:
        for path in sorted((ROOT / package).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > 100:
                        long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({lines})")
    assert not long, long
