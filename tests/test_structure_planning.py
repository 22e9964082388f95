"""The planning wing's structure (issue 23): boresight/planning has no import cycle, imports nothing of the
CLI or the reports, parses no command line and formats no text; its modules stay under 450 lines."""

import ast
from pathlib import Path

import boresight.planning

PLANNING = Path(boresight.planning.__file__).parent


def _imports(path: Path) -> set[str]:
    """The boresight modules a planning module imports (relative imports resolved), at any depth of the file."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = ["boresight", "planning"][: 3 - node.level] if node.level <= 2 else []
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [f"{mod}.{a.name}" for a in node.names]
            out |= {mod} | {n for n in names if n.startswith("boresight.planning.")}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
    return {m for m in out if m.startswith("boresight")}


def _graph() -> dict[str, set[str]]:
    mods = {f"boresight.planning.{p.stem}": p for p in PLANNING.glob("*.py") if p.stem != "__init__"}
    return {m: {i for i in _imports(p) if i in mods} for m, p in mods.items()}


def test_the_planning_package_has_no_import_cycle():
    graph = _graph()
    assert {"boresight.planning.single", "boresight.planning.pod", "boresight.planning.model"} <= set(graph)
    state = {}

    def visit(m, path):
        if state.get(m) == "done":
            return
        assert state.get(m) != "open", "import cycle: " + " -> ".join(path + [m])
        state[m] = "open"
        for n in sorted(graph[m]):
            visit(n, path + [m])
        state[m] = "done"

    for m in sorted(graph):
        visit(m, [])
    assert "boresight.planning.single" not in graph["boresight.planning.pod"]   # the old cycle, by name


def test_planning_imports_neither_the_cli_nor_the_reports_and_parses_no_command_line():
    for p in PLANNING.glob("*.py"):
        text = p.read_text()
        assert not {i for i in _imports(p) if i.startswith(("boresight.cli", "boresight.reports"))}, p.name
        assert "add_parser" not in text and "argparse" not in text, p.name
        assert "def format_" not in text, p.name
        assert len(text.splitlines()) < 450, p.name
