"""No function of the three packages takes more than 12 named parameters.

Scalars that travel together (a state, a stress, its rate, a strain rate, a fabric, a set of
law parameters) go as one tuple of floats: numba passes it by value and unpacks it for free,
and the signature says what belongs together. The generated theory kernels follow the argument
groups of their KernelSpecs. Found by walking the syntax trees, so nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = (ROOT / "dem" / "granfab_dem", ROOT / "src" / "granfab",
            ROOT / "models" / "granfab_models")
MAX_PARAMETERS = 12


def _n_parameters(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = node.args
    return len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)


def long_signatures(folders=PACKAGES) -> dict[tuple[str, str], int]:
    """(module path relative to the repository, function name) -> its number of named
    parameters, for every function (methods and nested ones too) over the limit."""
    found = {}
    for folder in folders:
        for path in sorted(folder.rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    n = _n_parameters(node)
                    if n > MAX_PARAMETERS:
                        where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                        found[(where.as_posix(), node.name)] = n
    return found


def test_no_function_takes_more_than_twelve_parameters():
    over = long_signatures()
    assert not over, "group the arguments that travel together into tuples: " + ", ".join(
        f"{path}:{name} ({n})" for (path, name), n in sorted(over.items()))


def test_the_scan_counts_every_kind_of_named_parameter(tmp_path):
    (tmp_path / "m.py").write_text(
        "def ok(a, b, c, d, e, f, g, h, i, j, k, l, *args, **kw):\n    pass\n"
        "class C:\n    def long(self, a, /, b, c, d, e, f, g, h, i, j, k, *, l=0):\n        pass\n")
    assert {name: n for (_, name), n in long_signatures([tmp_path]).items()} == {"long": 13}
