"""The package layout: imports go one way, down the layers, with no cycles.

Read from the code with :mod:`ast`, so that the layering stays true as the
code changes. A module may import its own subpackage and any lower layer;
two packages on the same rank may not import each other. Only the command
line and the top-level package import lazily (inside functions), to keep
start-up light; anywhere else a function-level import would hide a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import perfbox

PACKAGE = Path(perfbox.__file__).parent

# Rank of each top-level part of perfbox, lowest first.
RANKS = {
    "units": 0, "errors": 0, "resources": 0, "version": 0,
    "files": 1, "coerce": 1, "compiled": 1,  # each raises perfbox.errors
    "atmosphere": 2,
    "tables": 3,
    "aircraft": 4,
    "trim": 5, "synth": 5,
    "flight": 6,
    "apdb": 7, "charts": 7,
    "plots": 8,
    "studies": 9,
    "cli": 10,
    "__init__": 11, "__main__": 11,
}
LAZY_ALLOWED = {"cli", "__init__"}


def _modules() -> dict[str, Path]:
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        found[".".join(("perfbox", *parts))] = path
    return found


MODULES = _modules()


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _resolve(name: str) -> str | None:
    """The perfbox module an imported dotted name lives in (or None)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str) -> list[tuple[str, bool]]:
    """(imported perfbox module, imported inside a function) pairs of a module."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    found: list[tuple[str, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.Import):
                names = [alias.name for alias in child.names]
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                names = [child.module] + [f"{child.module}.{a.name}" for a in child.names]
            else:
                visit(child, nested)
                continue
            for name in names:
                if name == "perfbox" or name.startswith("perfbox."):
                    target = _resolve(name)
                    if target is not None and target != module:
                        found.append((target, in_function))
    visit(tree, False)
    return found


GRAPH = {module: _imports(module) for module in MODULES}


def test_every_part_has_a_rank() -> None:
    assert {_part(m) for m in MODULES} <= set(RANKS), {_part(m) for m in MODULES} - set(RANKS)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_the_layers(module: str) -> None:
    part = _part(module)
    upward = []
    for target, _ in GRAPH[module]:
        other = _part(target)
        if other == part or (part == "__init__" and other != "__init__"):
            continue
        if RANKS[other] >= RANKS[part]:
            upward.append(target)
    assert not upward, f"{module} imports {upward} from its own rank or above"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_function_level_imports_outside_the_command_line(module: str) -> None:
    if _part(module) in LAZY_ALLOWED:
        return
    lazy = [target for target, in_function in GRAPH[module] if in_function]
    assert not lazy, f"{module} imports {lazy} inside a function"


def test_no_import_cycles() -> None:
    # The top-level package's own lazy table names every layer; it is the root, not a cycle.
    edges = {m: {t for t, _ in GRAPH[m] if t != "perfbox"} for m in MODULES}
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges[node]):
            # A package's __init__ re-exporting its own submodules is the one allowed edge back.
            if nxt == node.rpartition(".")[0]:
                continue
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                walk(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(edges):
        if module not in state:
            walk(module)


def test_readme_names_are_importable() -> None:
    for name in perfbox.__all__:
        assert getattr(perfbox, name) is not None


def test_every_subpackage_is_installed() -> None:
    # pyproject.toml lists the packages explicitly: a subpackage missing there works from
    # the source tree but is absent from an installed wheel (read from the source tree,
    # whichever copy of perfbox the tests import)
    import tomllib

    root = Path(__file__).resolve().parents[1]
    pyproject = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    listed = set(pyproject["tool"]["setuptools"]["packages"])
    found = {".".join(("perfbox", *p.parent.relative_to(root / "perfbox").parts))
             for p in (root / "perfbox").rglob("__init__.py")}
    assert found - listed == set()
