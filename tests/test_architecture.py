"""The package's floors run one way (the CLI on top; the experiments, a leaf only the CLI uses, and the web
server beside them; training; evaluation, steering among it; the sub-goals and the agent; the config; the
Gymnasium envs; the planners; the maps; files and seeds; errors at the bottom), no modules import each other
in a cycle, no caller asks which kind of run or controller it holds, and the public API is importable from the
top."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import steerable

SRC = Path(steerable.__file__).resolve().parent

FLOORS = {
    "errors": 0,
    "version": 0,
    "files": 1,
    "seeding": 1,
    "machine": 1,
    "words": 1,
    "maps": 2,
    "planning": 3,
    "envs": 4,
    "config": 5,
    "agent": 6,
    "subgoals": 7,
    "evaluation": 8,
    "methods": 9,
    "experiments": 10,
    "bench": 10,
    "web": 10,
    "ogbench": 10,
    "cli": 11,
}
"""A package (or top-level module) imports only from floors below its own, and from itself: two packages on one
floor (the experiments and the web server) never import each other."""

RUN_READERS = {"methods/paper/run.py", "methods/maps/run.py", "methods/registry.py", "methods/run_files.py"}
"""The modules that read run directories: the only ones that may ask what kind of run they hold."""

RUN_CLASSES = {"PaperRun", "GridRun", "KeyDoorRun", "MapsRun", "TerrainRun"}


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


def _trees() -> dict[str, ast.Module]:
    return {str(path.relative_to(SRC)): ast.parse(path.read_text()) for path in SRC.rglob("*.py")}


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


def test_only_the_cli_imports_the_experiments():
    importers = sorted(
        module
        for module, names in _imports().items()
        if _floor_of(module) not in ("experiments", "cli") and any(_floor_of(n) == "experiments" for n in names)
    )
    assert not importers, importers


def _asks_which_run(node: ast.AST) -> bool:
    """``isinstance(x, Run)`` (or ``MapsRun``, or a tuple naming one), or ``x.kind == ...`` / ``!=`` / ``in``."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance":
        classes = node.args[1] if len(node.args) == 2 else None
        named = classes.elts if isinstance(classes, ast.Tuple) else [classes]
        return any(
            isinstance(c, ast.Name | ast.Attribute) and getattr(c, "id", getattr(c, "attr", None)) in RUN_CLASSES
            for c in named
        )
    if isinstance(node, ast.Compare):
        sides = [node.left, *node.comparators]
        return any(
            isinstance(side, ast.Attribute) and side.attr == "kind" and not _is_args(side.value) for side in sides
        )
    return False


def _is_args(node: ast.AST) -> bool:
    """``args.kind``: the command line's own ``--kind`` flag (a kind of generated map), not a run's."""
    return isinstance(node, ast.Name) and node.id == "args"


def test_no_caller_asks_which_kind_of_run_it_holds():
    asking = [
        f"{name}:{node.lineno}"
        for name, tree in _trees().items()
        if name not in RUN_READERS
        for node in ast.walk(tree)
        if _asks_which_run(node)
    ]
    assert not asking, asking


def test_the_check_for_asking_which_run_would_catch_it():
    caught = [
        "isinstance(run, MapsRun)",
        "isinstance(run, (GridRun, TerrainRun))",
        "run.kind != 'maps'",
        "self.run.kind == 'keydoor'",
        "run.kind in ('grid', 'keydoor')",
    ]
    for code in caught:
        assert any(_asks_which_run(node) for node in ast.walk(ast.parse(code))), code
    for code in ("isinstance(x, GridMap)", "args.kind == 'rooms'", "isinstance(run, CostSteering)"):
        assert not any(_asks_which_run(node) for node in ast.walk(ast.parse(code))), code


def test_nothing_reads_a_controller_or_a_run_by_getattr():
    """The protocols (`Controller`, `SteerableRun`) declare every member their callers read."""
    reading = [
        f"{name}:{node.lineno}"
        for name, tree in _trees().items()
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ("getattr", "hasattr")
        and isinstance(node.args[0], ast.Name)
        and node.args[0].id in ("controller", "steerer", "run")
    ]
    assert not reading, reading


def _public_names(tree: ast.Module) -> list[str]:
    """The public functions, classes and type aliases (``Pos = tuple[int, int]``: a CamelCase name assigned at
    the top) a module defines."""
    names = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef):
            names.append(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names += [t.id for t in targets if isinstance(t, ast.Name) and t.id[:1].isupper() and not t.id.isupper()]
    return [name for name in names if not name.startswith("_")]


def test_one_public_name_means_one_thing():
    """No two modules define a public function, class or type alias of the same name (two ``shortest_path``
    with different arguments and answers once lived in the BFS and the A* modules; two ``PolicyController``,
    the policy network's and value iteration's, in two controllers' modules)."""
    where: dict[str, list[str]] = {}
    for name, tree in _trees().items():
        for public in _public_names(tree):
            where.setdefault(public, []).append(name)
    twice = {name: files for name, files in where.items() if len(files) > 1}
    assert not twice, twice


def test_the_check_for_one_meaning_would_catch_a_class_and_an_alias():
    code = "Pos = tuple[int, int]\nMOVES = 4\nclass PolicyController:\n    pass\ndef plan():\n    pass\n_hidden = 1\n"
    assert _public_names(ast.parse(code)) == ["Pos", "PolicyController", "plan"]


MAX_MODULE_LINES, MAX_FUNCTION_LINES = 450, 100
LONG_AS_MEASURED = {"astar8"}
"""The 8-move A* search stays whole: split, its inner loop measured slower."""


def test_no_module_or_function_grows_past_its_size():
    too_long = []
    for name, tree in _trees().items():
        lines = len((SRC / name).read_text().splitlines())
        if lines > MAX_MODULE_LINES:
            too_long.append(f"{name}: {lines} lines")
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name not in LONG_AS_MEASURED:
                length = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                if length > MAX_FUNCTION_LINES:
                    too_long.append(f"{name}.{node.name}: {length} lines")
    assert not too_long, too_long


def test_one_save_run_and_one_load_run():
    """Every method's run is written by its own ``save`` and read through `steerable.methods.registry.load_run`:
    no reader or writer of one kind of run beside them, and no question whether a directory holds one kind."""
    found = [
        f"{name}.{node.name}"
        for name, tree in _trees().items()
        for node in tree.body
        if isinstance(node, ast.FunctionDef)
        and node.name.startswith(("load_", "save_", "is_", "open_"))
        and node.name.endswith("_run")
        and node.name not in ("load_run", "save_run")
    ]
    assert not found, found
    definers = {
        name
        for name, tree in _trees().items()
        for node in tree.body
        if isinstance(node, ast.FunctionDef) and node.name in ("load_run", "save_run")
    }
    assert definers == {"methods/registry.py"}


def test_no_module_imports_the_packages_face():
    """``steerable/__init__.py`` is the public face; the package's own modules import where things live."""
    climbing = [
        name
        for name, tree in _trees().items()
        if name != "__init__.py"
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "steerable"
    ]
    assert not climbing, climbing
