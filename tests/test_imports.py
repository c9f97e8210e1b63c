"""The imports point down only: no cycle between modules, and no room importing a higher one.

Rooms, bottom to top: ``stability`` (the measure; neither OMPL nor coal), ``robots``, then inside
``planner``: ``plugin`` and ``geometry``, ``scenarios``, ``models``, ``plans``, ``outputs``,
``cli``. Imports inside functions count: they are arrows too, only later.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PLANNER_ROOMS = {"plugin": 0, "geometry": 0, "scenarios": 1, "models": 2, "plans": 3, "outputs": 4, "simulation": 4,
                 "cli": 5}
PACKAGES = ("stability", "robots", "planner")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, name: str) -> set[str]:
    """The project modules ``path`` (module ``name``) imports, at any depth of its code."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [f"{base}.{alias.name}" for alias in node.names]  # a name, else its module (_graph)
        else:
            continue
        out |= {t for t in targets if t.split(".")[0] in PACKAGES}
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    compiled = {_module(p.with_name(p.name.split(".")[0] + ".py")) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.so")}
    graph = {name: set() for name in compiled}
    for name, path in files.items():
        targets = set()
        for t in _imports(path, name):
            while t and t not in files and t not in compiled:  # a name inside a module: the module
                t = t.rpartition(".")[0]
            if t and t != name:
                targets.add(t)
        graph[name] = targets
    return graph


GRAPH = _graph()


def _rank(module: str) -> tuple[int, int] | None:
    parts = module.split(".")
    if parts[0] == "stability":
        return (0, 0)
    if parts[0] == "robots":
        return (1, 0)
    if len(parts) > 1 and parts[1] in PLANNER_ROOMS:
        return (2, PLANNER_ROOMS[parts[1]])
    return None  # planner/__init__.py: the lazy public names, above every room


def test_the_graph_is_found():
    assert len(GRAPH) > 60 and "planner.plans.plan" in GRAPH["planner.cli.plan"]


def test_no_room_imports_a_higher_one():
    wrong = [f"{a} -> {b}" for a, targets in GRAPH.items() for b in targets
             if _rank(a) is not None and (_rank(b) is None or _rank(b) > _rank(a))]
    assert wrong == []


def test_there_is_no_import_cycle():
    # Tarjan-free check: a depth-first search that meets a module on its own stack has a cycle.
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for target in sorted(GRAPH.get(node, ())):
            if target.rpartition(".")[0] == node or node == target.rpartition(".")[0]:
                continue  # a package and its own modules (re-exports in __init__)
            if state.get(target) == 1:
                cycles.append(" -> ".join(stack[stack.index(target):] + [target]))
            elif target not in state:
                visit(target, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(GRAPH):
        if node not in state:
            visit(node, [])
    assert cycles == []


@pytest.mark.parametrize("module", ["ompl", "coal"])
def test_the_measure_imports_neither_ompl_nor_coal(module):
    found = []
    for path in (ROOT / "stability").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            found += [f"{path.name}: {n}" for n in names if n.split(".")[0] == module]
    assert found == []
