"""The package layout stays true: no import loops, and no stage imports a later stage.

Every import is counted, the ones inside functions included, since a deferred import is still a
dependency. The stage order is the import-linter contract in pyproject.toml (`lint-imports`).
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "simgrasp"

ROOT = PACKAGE.parent


def lint_imports(root: Path) -> subprocess.CompletedProcess[str]:
    """`lint-imports` on the package under root, by pyproject.toml's contracts."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    script = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or "lint-imports"
    return subprocess.run([script, "--no-cache"], cwd=root, env=env, capture_output=True, text=True, timeout=120)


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
    result = lint_imports(ROOT)
    assert result.returncode == 0 and "1 kept, 0 broken" in result.stdout, result.stdout + result.stderr


def test_every_package_is_a_layer() -> None:
    layers = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
    units = {unit(m) for m in module_names() if m != "simgrasp"}
    assert units == set(layers)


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


def test_the_checker_sees_a_loop_and_an_upward_import(tmp_path: Path) -> None:
    """The two checks above can fail: a planted loop and a planted upward import are found."""
    graph = {"simgrasp.a": {"simgrasp.b"}, "simgrasp.b": {"simgrasp.c"}, "simgrasp.c": {"simgrasp.a"}}
    assert strongly_connected(graph) == [["simgrasp.a", "simgrasp.b", "simgrasp.c"]]
    real = import_graph(module_names())
    assert "simgrasp.objects.model" in real and "simgrasp.config" in real["simgrasp.objects.model"]
    shutil.copytree(PACKAGE, tmp_path / "simgrasp", ignore=shutil.ignore_patterns("__pycache__", "_data"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    with open(tmp_path / "simgrasp" / "objects" / "model.py", "a") as f:
        f.write("\n\ndef _planted() -> None:\n    from simgrasp.report import build  # an upward import\n")
    result = lint_imports(tmp_path)
    assert result.returncode != 0 and "simgrasp.objects.model -> simgrasp.report.build" in result.stdout


@pytest.mark.parametrize("package", sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()))
def test_every_package_names_what_it_offers(package: str) -> None:
    doc = ast.get_docstring(ast.parse((PACKAGE / package / "__init__.py").read_text()))
    assert doc and "May import" in doc
