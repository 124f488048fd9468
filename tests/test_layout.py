"""The package layout stays true: no import loops, and no stage imports a later stage.

Every import is counted, the ones inside functions included, since a deferred import is still a
dependency. The stage order is README's layout section.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "simgrasp"

# Earliest first. A unit may import itself and the units before it, never one after it.
STAGES = (
    "errors",
    "fileio",
    "config",
    "objects",
    "grasps",
    "gripper",
    "collision",
    "forceclosure",
    "graspnet",
    "pipeline",
    "sampler",
    "sim",
    "store",
    "record",
    "report",
    "summary",
    "generate",
    "demo",
    "cli",
)


def module_names() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the package."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of `name` that is a module of the package."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the package modules it imports (absolute imports; relative ones are refused)."""
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                assert node.level == 0, f"{path}: relative import; the layout test reads absolute imports"
                if node.module and node.module.split(".")[0] == "simgrasp":
                    targets = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names if a.name.split(".")[0] == "simgrasp"]
            for target in targets:
                resolved = resolve(target, modules)
                if resolved and resolved != module and resolved != "simgrasp":
                    graph[module].add(resolved)
    return graph


def unit(module: str) -> str:
    """The stage a module belongs to: its package under simgrasp, or itself at the top level."""
    return module.split(".")[1] if "." in module else module


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's components of more than one module, and self-loops."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_no_import_loops() -> None:
    graph = import_graph(module_names())
    assert strongly_connected(graph) == []


def test_no_stage_imports_a_later_stage() -> None:
    modules = module_names()
    graph = import_graph(modules)
    rank = {name: i for i, name in enumerate(STAGES)}
    upward = []
    for module, targets in graph.items():
        if module == "simgrasp":
            continue
        assert unit(module) in rank, f"{module}: its stage is not in the layout (tests/test_layout.py STAGES)"
        for target in targets:
            if rank[unit(target)] > rank[unit(module)]:
                upward.append(f"{module} -> {target}")
    assert upward == []


def test_collision_stage_reads_no_yaml() -> None:
    """The gripper is resolved where the pipeline starts and handed down: collision loads no file."""
    for path in (PACKAGE / "collision").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                assert all(a.name != "yaml" for a in node.names), path
            if isinstance(node, ast.ImportFrom):
                assert node.module not in ("yaml", "simgrasp.fileio.yaml_mapping"), path
                names = {a.name for a in node.names}
                assert not names & {"gripper_for", "load_gripper", "read_yaml_mapping"}, path


def test_the_checker_sees_a_loop_and_an_upward_import() -> None:
    """The two checks above can fail: a planted loop and a planted upward import are found."""
    graph = {"simgrasp.a": {"simgrasp.b"}, "simgrasp.b": {"simgrasp.c"}, "simgrasp.c": {"simgrasp.a"}}
    assert strongly_connected(graph) == [["simgrasp.a", "simgrasp.b", "simgrasp.c"]]
    real = import_graph(module_names())
    assert "simgrasp.objects.model" in real and "simgrasp.config" in real["simgrasp.objects.model"]
    rank = {name: i for i, name in enumerate(STAGES)}
    assert rank[unit("simgrasp.sim.run")] > rank[unit("simgrasp.forceclosure.fast")]


@pytest.mark.parametrize("package", sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()))
def test_every_package_names_what_it_offers(package: str) -> None:
    doc = ast.get_docstring(ast.parse((PACKAGE / package / "__init__.py").read_text()))
    assert doc and "May import" in doc
