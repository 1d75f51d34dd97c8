"""The three floors (engine, core, plugins), checked by walking the import statements.

* the engine (granfab_dem) imports nothing of granfab or granfab_models;
* the core (granfab) imports nothing of granfab_models (plugins are found by entry point);
* sympy is imported only by the derivation modules ``granfab.theory.derive*``;
* argparse only by the command line ``granfab.cli`` (and the kernel generator's own
  ``python -m granfab.theory.generate``): the engine and the plugins are functions;
* module-level imports form no circle, and within one package no module leans on one that
  leans back on it, even through imports deferred into functions.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "granfab_dem": ROOT / "dem" / "granfab_dem",
    "granfab": ROOT / "src" / "granfab",
    "granfab_models": ROOT / "models" / "granfab_models",
}
FLOOR = {"granfab_dem": 0, "granfab": 1, "granfab_models": 2}
#: the modules that may build a command line (argparse)
COMMAND_LINES = ("granfab.cli.", "granfab.theory.generate")


def _module_name(package: str, path: Path) -> str:
    rel = path.relative_to(PACKAGES[package]).with_suffix("")
    parts = [package, *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules():
    for package, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            if "_template" in path.parts:
                continue  # the copyable plugin skeleton is its own distribution
            yield package, _module_name(package, path), path


def _imports(name: str, path: Path, top_level_only: bool):
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    if top_level_only:  # also look inside module-level if/try blocks
        stack, nodes = list(tree.body), []
        while stack:
            node = stack.pop()
            nodes.append(node)
            if isinstance(node, ast.If | ast.Try):
                stack.extend(ast.iter_child_nodes(node))
    for node in nodes:
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield mod
            for alias in node.names:
                yield f"{mod}.{alias.name}"


MODULES = list(_modules())


def test_there_are_modules_to_check():
    assert {p for p, _, _ in MODULES} == set(PACKAGES)


@pytest.mark.parametrize(("package", "name", "path"), MODULES, ids=[m[1] for m in MODULES])
def test_no_import_runs_up_a_floor(package, name, path):
    for mod in _imports(name, path, top_level_only=False):
        top = mod.split(".")[0]
        if top in FLOOR:
            assert FLOOR[top] <= FLOOR[package], f"{name} imports {mod}, a floor above it"
        if top == "sympy":
            assert name.startswith("granfab.theory.derive"), f"{name} imports sympy at run time"
        if top == "argparse":
            assert name.startswith(COMMAND_LINES), f"{name} builds a command line"


PARSER_CALLS = {"add_parser", "add_subparsers", "add_argument", "add_argument_group"}


def _parser_calls(path: Path) -> set[str]:
    """The argparse-building methods a module calls (``sub.add_parser(...)`` and the like)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    return {node.func.attr for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and node.func.attr in PARSER_CALLS}


@pytest.mark.parametrize(("package", "name", "path"), MODULES, ids=[m[1] for m in MODULES])
def test_only_the_command_line_builds_parsers(package, name, path):
    """A parser handed in (``register(subparsers)``) is argparse too: outside the command line
    no module adds commands or options."""
    if not name.startswith(COMMAND_LINES):
        assert not _parser_calls(path), f"{name} builds a command line ({_parser_calls(path)})"


def _import_graph(top_level_only: bool, same_package: bool) -> dict[str, set[str]]:
    """Module -> the modules of the three packages it imports (``same_package``: only those of
    its own top-level package). A package importing its own submodules (re-exports) is not a
    circle: the submodule -> parent-package edges are dropped, which Python resolves by
    importing the parent first."""
    known = {name for _, name, _ in MODULES}
    graph = {}
    for package, name, path in MODULES:
        deps = set()
        for mod in _imports(name, path, top_level_only=top_level_only):
            while mod and mod not in known:
                mod = mod.rpartition(".")[0]
            if not mod or mod == name or name.startswith(mod + "."):
                continue
            if same_package and mod.split(".")[0] != package:
                continue
            deps.add(mod)
        graph[name] = deps
    return graph


def _first_circle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` (its modules in order, the first repeated), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node):
        state[node] = 1
        path.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return path[path.index(dep):] + [dep]
            if dep not in state:
                found = visit(dep)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_module_level_imports_form_no_circle():
    circle = _first_circle(_import_graph(top_level_only=True, same_package=False))
    assert circle is None, "import circle: " + " -> ".join(circle or [])


def test_no_circle_inside_a_package_even_through_deferred_imports():
    """Each module leans only on modules below it: counting the imports made inside functions
    too (a deferred import hides a circle from Python, not from the design), the modules of
    each package form no circle."""
    circle = _first_circle(_import_graph(top_level_only=False, same_package=True))
    assert circle is None, "import circle: " + " -> ".join(circle or [])


def test_the_circle_finder_finds_a_deferred_circle():
    """A circle closed by an import inside a function is found (or the test above could never
    fail), and a chain that does not close is not a circle."""
    graph = {"p.a": {"p.b"}, "p.b": {"p.c"}, "p.c": set()}
    assert _first_circle(graph) is None
    graph["p.c"] = {"p.a"}
    assert _first_circle(graph) == ["p.a", "p.b", "p.c", "p.a"]


def test_the_rule_checker_catches_a_violation(tmp_path):
    """The walker must see an upward import, or the tests above could never fail."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from granfab.laws import get_law\n")
    assert "granfab.laws" in set(_imports("granfab_dem.bad", bad, top_level_only=False))
    parser = tmp_path / "parser.py"
    parser.write_text("import argparse\n")
    assert "argparse" in set(_imports("granfab_dem.show", parser, top_level_only=False))
    assert not "granfab_dem.show".startswith(COMMAND_LINES)
    parser.write_text("def register(sub):\n    sub.add_parser('show').add_argument('run')\n")
    assert _parser_calls(parser) == {"add_parser", "add_argument"}
    rel = tmp_path / "rel.py"
    rel.write_text("from .protocol import X\n")
    assert "granfab.laws.protocol" in set(_imports("granfab.laws.rel", rel, top_level_only=True))
