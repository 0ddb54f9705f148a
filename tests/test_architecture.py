"""The package's house (issue 21): data flows one way through the subpackages, with no cycle.

Read with the standard library's :mod:`ast` from the source files, so every import counts,
including those inside functions (an import deferred to call time is still a dependency).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "aalrt"

#: The layers, bottom first: a module may import from its own layer or a lower one only.
LAYERS = ["aalrt._validation", "aalrt.io", "aalrt.physics", "aalrt.braking", "aalrt.driving",
          "aalrt.supply", "aalrt.analysis", "aalrt.plots", "aalrt.workbook"]
TOP = {"aalrt", "aalrt.__main__"}  # the front door re-exports everything


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Every aalrt module ``name`` imports (resolved to modules, not names)."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "aalrt"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "aalrt":
                continue
            for a in node.names:  # `from pkg import module` imports the module
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in MODULES else mod)
    return out


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def layer(module: str) -> int:
    for i, prefix in enumerate(LAYERS):
        if module == prefix or module.startswith(prefix + "."):
            return i
    raise KeyError(module)


def test_every_module_has_a_layer():
    missing = [m for m in MODULES if m not in TOP and not any(
        m == p or m.startswith(p + ".") for p in LAYERS)]
    assert not missing, f"modules outside every layer (add them to LAYERS): {missing}"


@pytest.mark.parametrize("module", sorted(set(MODULES) - TOP))
def test_no_import_runs_up_a_layer(module):
    up = sorted(t for t in GRAPH[module] if t not in TOP and layer(t) > layer(module))
    assert not up, f"{module} (layer {LAYERS[layer(module)]}) imports from higher layers: {up}"


def test_nothing_imports_the_front_door():
    users = sorted(m for m, deps in GRAPH.items() if m not in TOP and deps & TOP)
    assert not users, f"modules importing aalrt itself (a cycle through __init__): {users}"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """The first import cycle in ``graph`` (depth-first), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if t not in graph:
                continue
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state and (c := visit(t)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (c := visit(m)):
            return c
    return None


def test_no_import_cycle():
    cycle = find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_checker_sees_a_cycle_and_an_upward_import(tmp_path):
    """The checks above can fail: a deferred upward import inside a function and a two-module
    cycle are both found."""
    b = tmp_path / "b.py"
    b.write_text("from ..supply.loadflow import load_flow\ndef f():\n    from .. import driving\n")
    deps = _imports("aalrt.physics.b", b)
    assert {"aalrt.supply.loadflow", "aalrt.driving"} <= deps
    assert max(layer(t) for t in deps) > layer("aalrt.physics.b")
    assert find_cycle({"x": {"y"}, "y": {"z"}, "z": {"x"}}) == ["x", "y", "z", "x"]
    assert find_cycle({"x": {"y"}, "y": set()}) is None
