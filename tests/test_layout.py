"""The package layout: one folder per part of the paper, dependencies in one direction, no cycles."""

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import handover_drake

PACKAGE = Path(handover_drake.__file__).parent

# Lower layers never import higher ones (README, "Architecture").  The top-level helpers
# (slots, paths, ...) are layer 0 and import no subpackage.
LAYERS = {"criterion": 1, "sensing": 2, "scene": 3, "free_space": 4, "contact": 4, "handover": 5,
          "example_1d": 5, "evaluation": 6, "hardware": 6, "cli": 7}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, modules: set) -> set:
    """Modules of the package that ``path`` imports anywhere (top level or inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        else:
            continue
        found.update(name for name in names if name in modules)
    return found


def _graph() -> dict:
    files = sorted(PACKAGE.rglob("*.py"))
    modules = {_module_name(f) for f in files}
    return {_module_name(f): _imports(f, modules) - {_module_name(f)} for f in files}


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def test_no_import_cycle():
    graph = _graph()
    state = {}

    def visit(module, path):
        state[module] = "open"
        for dep in sorted(graph.get(module, ())):
            if state.get(dep) == "open":
                cycle = path[path.index(dep):] + [dep]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if dep not in state:
                visit(dep, path + [dep])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


def test_dependencies_point_one_way():
    wrong = [f"{m} (layer {_layer(m)}) imports {d} (layer {_layer(d)})"
             for m, deps in _graph().items() for d in deps
             if _layer(d) > _layer(m)]
    assert not wrong, "\n".join(wrong)


def test_the_old_systems_folder_is_gone():
    assert not (PACKAGE / "systems").exists()


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_each_part_says_what_it_is_and_exports(package):
    module = importlib.import_module(f"handover_drake.{package}")
    doc = (module.__doc__ or "").strip()
    assert len(doc.splitlines()) >= 2, f"{package}/__init__.py needs a docstring of two lines or more"
    exported = getattr(module, "__all__", [])
    assert exported, f"{package} exports nothing"
    for name in exported:  # every lazy export resolves to a real object
        assert getattr(module, name) is not None


def test_every_module_imports():
    for info in pkgutil.walk_packages([str(PACKAGE)], prefix="handover_drake."):
        if info.name.endswith("__main__"):
            continue
        importlib.import_module(info.name)
