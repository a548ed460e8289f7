"""The import direction of the package, by role, and no import cycles.

Every module's imports are read with ``ast``, function-local ones included. The roles, from the
bottom: ``systems`` (the LeafSystems), the builders (``diagrams``' top level), the harness
(``diagrams/harness/``), ``training``, and the entry point (``diagrams/cli.py``, the ``airhockey``
command). A module imports only from its own role and the roles below it; training uses the
harness's public names only; no project module reaches itself through its imports.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("systems", "diagrams", "training", "models")
ENTRY_POINTS = {"diagrams.cli"}
# What each role may import (models/ holds data, so any role may read it).
ALLOWED = {
    "systems": {"systems", "models"},
    "builders": {"systems", "builders", "models"},
    "harness": {"systems", "builders", "harness", "models"},
    "training": {"systems", "builders", "harness", "training", "models"},
    "entry": {"systems", "builders", "harness", "training", "entry", "models"},
    "models": {"models"},
}


def role(name: str) -> str:
    if name in ENTRY_POINTS:
        return "entry"
    if name == "diagrams.harness" or name.startswith("diagrams.harness."):
        return "harness"
    package = name.split(".")[0]
    return "builders" if package == "diagrams" else package


def project_modules() -> dict[str, Path]:
    """{'systems.referee': path, 'diagrams': path of its __init__, ...}"""
    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = (package, *path.relative_to(ROOT / package).with_suffix("").parts)
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def imports_of(name: str, path: Path, modules: dict) -> set[str]:
    """The project modules that module ``name`` imports, anywhere in its body."""
    package = name if path.stem == "__init__" else name.rpartition(".")[0]
    found = set()

    def add(target: str) -> None:
        target = target.removeprefix("airhockey.")
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target and target != name:
            found.add(target)

    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "airhockey" or alias.name.startswith("airhockey."):
                    add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)] if package else []
                base = ".".join(base)
            elif node.module == "airhockey" or (node.module or "").startswith("airhockey."):
                base = ""
            else:
                continue
            module = ".".join(p for p in (base, node.module) if p)
            for alias in node.names:  # ``from . import x`` imports the module x
                candidate = f"{module}.{alias.name}".removeprefix("airhockey.")
                add(candidate if candidate in modules else module)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, result = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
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
            if len(component) > 1:
                result.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return result


def test_the_graph_sees_the_known_imports():
    graph = import_graph()
    assert "systems.robot_specs" in graph["systems.robot_kinematics"]
    assert "diagrams.world" in graph["diagrams.harness.match"]
    assert "training.sac" in graph["diagrams.cli"]  # a function-local import
    assert "diagrams.harness.evaluation" in graph["training.pgpe"]


def test_the_roles():
    assert role("systems.referee") == "systems"
    assert role("diagrams") == role("diagrams.world") == role("diagrams.match_diagram") == "builders"
    assert role("diagrams.harness") == role("diagrams.harness.evaluation") == "harness"
    assert role("diagrams.cli") == "entry"
    assert role("training.pgpe") == "training"


def test_each_role_imports_only_itself_and_the_roles_below():
    """systems <- builders <- harness <- training <- entry point: the builders import no harness
    module, the harness no entry point, and only the entry point imports training."""
    bad = {
        name: sorted(t for t in targets if role(t) not in ALLOWED[role(name)])
        for name, targets in import_graph().items()
    }
    assert not {k: v for k, v in bad.items() if v}


def test_training_uses_the_harness_public_names_only():
    bad = []
    for name, path in project_modules().items():
        if role(name) != "training":
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and "harness" in (node.module or "").split("."):
                bad += [f"{name}: {node.module}.{a.name}" for a in node.names if a.name.startswith("_")]
    assert bad == []


def test_no_import_cycles():
    assert cycles(import_graph()) == []
