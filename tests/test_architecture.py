"""The package's floors run one way (the CLI uses experiments, experiments use training, training uses
evaluation (a run steers through the controllers), the agent and sub-goals, everything uses envs), no modules
import each other in a cycle, and the public API is importable from the top."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import steerable

SRC = Path(steerable.__file__).resolve().parent

FLOORS = {
    "errors": 0,
    "files": 1,
    "seeding": 1,
    "envs": 2,
    "config": 3,
    "agent": 4,
    "subgoals": 5,
    "evaluation": 6,
    "training": 7,
    "experiments": 8,
    "web": 9,
    "cli": 10,
}
"""A package (or top-level module) imports only from floors below its own, and from itself."""


def _module_name(path: Path) -> str:
    return ".".join(("steerable", *path.relative_to(SRC).with_suffix("").parts)).removesuffix(".__init__")


def _imports() -> dict[str, set[str]]:
    """Every module's steerable imports, at any depth (function-level ones too)."""
    found: dict[str, set[str]] = {}
    for path in SRC.rglob("*.py"):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("steerable"):
                names.add(node.module)
            elif isinstance(node, ast.Import):
                names.update(a.name for a in node.names if a.name.startswith("steerable"))
        found[_module_name(path)] = names
    return found


def _floor_of(module: str) -> str:
    return module.split(".")[1] if "." in module else "steerable"


def test_every_module_sits_on_a_floor():
    assert {_floor_of(m) for m in _imports()} - {"steerable", "py"} <= set(FLOORS)


def test_imports_run_down_the_floors_only():
    upward = []
    for module, names in _imports().items():
        here = _floor_of(module)
        for name in names:
            there = _floor_of(name)
            if here == "steerable" or there == "steerable" or there == here:
                continue  # the top package (the version, the public API) and a floor's own modules
            if FLOORS[there] >= FLOORS[here]:
                upward.append(f"{module} imports {name}")
    assert not upward, upward


def test_no_import_cycles_between_modules():
    graph = {m: {n for n in names if n != m} for m, names in _imports().items()}
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(module: str, path: list[str]) -> None:
        state[module] = 1
        for name in sorted(graph.get(module, ())):
            if name == "steerable":
                continue
            assert state.get(name) != 1, " -> ".join([*path, module, name])
            if name not in state:
                visit(name, [*path, module])
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [])


@pytest.mark.parametrize("name", sorted(set(steerable.__all__) - {"__version__"}))
def test_the_public_api_is_importable_from_the_top(name):
    assert getattr(steerable, name).__name__ == name


def test_importing_steerable_stays_light():
    """Registering the envs must not pull in torch; the public names load their modules on first use."""
    code = "import sys, steerable; print('torch' in sys.modules); steerable.train; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "True"]
    with pytest.raises(AttributeError, match="no attribute 'trian'"):
        steerable.trian  # noqa: B018


def _imported_by_tests() -> set[str]:
    """Every steerable module a test file imports: ``import steerable.x.y``, ``from steerable.x.y import name``,
    and ``from steerable.x import y`` (``steerable.x.y`` counts where y is a module of x)."""
    found: set[str] = set()
    for path in Path(__file__).resolve().parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and not node.level and (node.module or "").split(".")[0] == "steerable":
                found.add(node.module)
                found.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.split(".")[0] == "steerable")
    return found


def test_every_module_is_imported_by_some_test():
    modules = {_module_name(path) for path in SRC.rglob("*.py") if path.name not in ("__init__.py", "__main__.py")}
    assert "steerable.envs.render" in modules and "steerable.cli.parser" in modules  # the walk finds them
    untested = sorted(modules - _imported_by_tests())
    assert not untested, f"no test imports {', '.join(untested)}"
