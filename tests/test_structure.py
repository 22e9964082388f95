"""The house's structure (docs/architecture.md), read statically from the source: no import cycle between
modules nor between packages, every package arrow pointing down the layer list of docs/architecture.md
("Layers"), argument parsers only in the CLI, modules and functions small enough to read in one sitting (the
numerical kernels excepted, each named with its reason). Every failure lists every offender."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "boresight"
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80

#: functions allowed past MAX_FUNCTION_LINES (docs/architecture.md "Size"): "path:function" -> why
KERNELS = {
    "boresight/estimate/qmethod.py:_q_method_fast": "the batched closed-form q-method eigen-solver, one "
                                                     "unrolled numerical sequence pinned by mutation tests",
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _trees():
    return {name: ast.parse(path.read_text(encoding="utf-8"), str(path)) for name, path in MODULES.items()}


TREES = _trees()


def _imports(name: str, tree: ast.AST) -> set[str]:
    """The package's modules that ``name`` imports anywhere (module top or inside a function)."""
    is_pkg = MODULES[name].name == "__init__.py"
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:   # boresight.a.b.name -> boresight.a.b
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


GRAPH = {name: _imports(name, tree) for name, tree in TREES.items()}


def _cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read():
    """The import graph sees what it must (else every check below would pass on an empty graph)."""
    assert "boresight.estimate.serialise" in GRAPH["boresight.estimate.pipeline"] or \
        "boresight.estimate.result" in GRAPH["boresight.estimate.pipeline"]
    assert "boresight.formats.session" in GRAPH["boresight.estimate.pipeline"]
    assert "boresight.cli.common" in GRAPH["boresight.cli.export"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycle():
    cycles = _cycles(GRAPH)
    assert not cycles, "import cycles (each a set of modules importing one another):\n" + "\n".join(
        " <-> ".join(c) for c in cycles)


def _layers(text: str) -> list[list[str]]:
    """The layer list of docs/architecture.md: the code block under "## Layers", one layer a line, top first."""
    block = re.search(r"^## Layers\n.*?^```\n(.*?)^```", text, re.S | re.M)
    assert block, "docs/architecture.md has no ## Layers code block"
    return [line.split() for line in block.group(1).splitlines() if line.strip()][::-1]


#: the package's face (``boresight/__init__.py``: ``__version__``, imported by any layer, and ``q_method``'s lazy
#: re-export) stands outside the layers
FACE = "boresight"
LAYERS = _layers((ROOT / "docs" / "architecture.md").read_text(encoding="utf-8"))


def _package(module: str) -> str | None:
    """``boresight.estimate.align`` -> ``estimate``; ``boresight.errors`` -> ``errors``; the face -> None."""
    return None if module == FACE else module.split(".")[1]


def _package_graph(graph) -> dict[str, dict[str, list[str]]]:
    """{package: {package it imports: ["module -> module", ...]}}."""
    out = {}
    for name, targets in graph.items():
        a = _package(name)
        if a is None:
            continue
        out.setdefault(a, {})
        for t in sorted(targets):
            b = _package(t)
            if b is not None and b != a:
                out[a].setdefault(b, []).append(f"{name} -> {t}")
    return out


PACKAGES = _package_graph(GRAPH)


def test_the_layers_name_every_package_once():
    named = [p for layer in LAYERS for p in layer]
    assert len(named) == len(set(named)), f"a package on two layers: {named}"
    assert set(named) == set(PACKAGES), (f"not in the layers: {sorted(set(PACKAGES) - set(named))}; "
                                         f"no such package: {sorted(set(named) - set(PACKAGES))}")
    assert _layers("## Layers\n\n```\ncli\nestimate planning\ngeometry\n```\n") == [
        ["geometry"], ["estimate", "planning"], ["cli"]]


def test_no_package_cycle():
    graph = {a: set(bs) for a, bs in PACKAGES.items()}
    assert {"estimate", "planning", "formats"} <= set(graph) and "estimate" in graph["planning"]
    cycles = _cycles(graph)
    assert not cycles, "package cycles:\n" + "\n".join(
        " <-> ".join(c) + ": " + "; ".join(m for a in c for b in c for m in PACKAGES[a].get(b, [])[:2])
        for c in cycles)


def test_package_arrows_point_down_the_layers():
    floor = {p: k for k, layer in enumerate(LAYERS) for p in layer}
    bad = [f"{a} (layer {floor[a]}) imports {b} (layer {floor[b]}): {', '.join(how[:3])}"
           for a, bs in sorted(PACKAGES.items()) for b, how in sorted(bs.items()) if floor[b] >= floor[a]]
    assert not bad, "package arrows not pointing down (docs/architecture.md, Layers):\n" + "\n".join(bad)


@pytest.mark.parametrize("floor", ["formats", "geometry"])
def test_formats_and_geometry_never_import_estimate(floor):
    bad = [f"{name} imports {t}" for name in sorted(GRAPH) if name.startswith(f"boresight.{floor}")
           for t in sorted(GRAPH[name]) if t.startswith("boresight.estimate")]
    assert not bad, "arrows climbing up:\n" + "\n".join(bad)


def test_argument_parsers_only_in_the_cli():
    bad = []
    for name, tree in TREES.items():
        if name.startswith("boresight.cli"):
            continue
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name == "add_parser":
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{node.lineno}: def add_parser")
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr in ("add_parser", "add_argument", "add_subparsers")):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{node.lineno}: .{node.func.attr}(...)")
            elif isinstance(node, (ast.Import, ast.ImportFrom)) and "argparse" in (
                    [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{node.lineno}: import argparse")
    assert not bad, "argument parsing outside boresight/cli/:\n" + "\n".join(bad)


def test_modules_are_small():
    bad = [f"{p.relative_to(ROOT)}: {n} lines" for p in MODULES.values()
           if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES]
    assert not bad, f"modules over {MAX_MODULE_LINES} lines:\n" + "\n".join(bad)


def test_functions_are_small():
    bad = []
    for name, tree in TREES.items():
        rel = MODULES[name].relative_to(ROOT).as_posix()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and f"{rel}:{node.name}" not in KERNELS:
                    bad.append(f"{rel}:{node.lineno}: {node.name}: {n} lines")
    assert not bad, f"functions over {MAX_FUNCTION_LINES} lines (not numerical kernels):\n" + "\n".join(bad)


def test_the_kernels_listed_exist_and_are_long():
    """A kernel that was split, renamed or removed leaves the list (no stale exceptions)."""
    for key in KERNELS:
        rel, func = key.split(":")
        tree = ast.parse((ROOT / rel).read_text(encoding="utf-8"))
        sizes = [n.end_lineno - n.lineno + 1 for n in ast.walk(tree)
                 if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) and n.name == func]
        assert sizes and max(sizes) > MAX_FUNCTION_LINES, key


def test_exit_codes_are_stated_once():
    """``SystemExit``/``sys.exit`` take the names of ``cli.exit_codes``, never a number written out there."""
    bad = []
    for name, tree in TREES.items():
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and (getattr(node.func, "id", None) == "SystemExit"
                                                or getattr(node.func, "attr", None) == "exit")
                    and node.args and isinstance(node.args[0], ast.Constant) and node.args[0].value):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{node.lineno}: exit code {node.args[0].value!r}")
    assert not bad, "exit codes written out (use boresight.cli.exit_codes):\n" + "\n".join(bad)


def test_no_logic_on_an_error_messages_words():
    """An error is told apart by its type or fields (``InputError.file/line/field``, ``SolveError.camera``,
    ``FileChangedError``, ``NoRowsError``), never by the English of its message."""
    words = re.compile(r"""["'][^"']*["']\s+(not\s+)?in\s+(str\(\w+\)|\w+\.message)|\.(search|match)\(str\(\w+\)""")
    bad = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}" for path in MODULES.values()
           for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if words.search(line)]
    assert not bad, "logic on an error message's words:\n" + "\n".join(bad)
    assert words.search('if "has no rows" in err.message:') and words.search("m = _CAMERA.search(str(err))")
