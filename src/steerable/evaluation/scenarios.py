"""Scenario files (`docs/protocol.md`, Scenario files): load, validate with errors that name the place, list the
shipped sets; random sets are drawn by `steerable.evaluation.random_scenarios`.

A scenario file is JSON::

    {"map": ["....", ...],            # optional: default is the map the run was trained on
     "order": "nearest",              # optional: nearest | given | optimal
     "budget_per_subgoal": 100,       # optional: steps allowed for each given goal
     "scenarios": [{"name": "...", "start": [x, y], "subgoals": [[x, y], ...], "target": [x, y]}]}

A key-door scenario file (``"env": "keydoor"``) lists, per scenario, the user's sub-goals of every stage; each
stage is then played from its start through those sub-goals, the key and the door, in that order::

    {"env": "keydoor", "budget_per_subgoal": 100,
     "scenarios": [{"name": "...", "stages": [{"subgoals": [[x, y], ...]}, ...]}]}   # one entry per stage
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from steerable.envs.registry import default_map
from steerable.errors import InputError
from steerable.evaluation.planning import Order
from steerable.maps.grid_map import GridMap, Pos, as_pos
from steerable.maps.stages import Stage, default_stages

DEFAULT_ORDER = Order.NEAREST
DEFAULT_BUDGET = 100
_FILE_KEYS = {"env", "map", "order", "budget_per_subgoal", "scenarios"}
_KEYDOOR_FILE_KEYS = {"env", "budget_per_subgoal", "scenarios"}
_SCENARIO_KEYS = {"name", "start", "subgoals", "target"}
_REQUIRED_SCENARIO_KEYS = ("name", "start", "target")


@dataclass(frozen=True)
class Scenario:
    """A start, sub-goals to pass (in any order the protocol chooses) and a final target."""

    name: str
    start: Pos
    subgoals: tuple[Pos, ...]
    target: Pos

    @property
    def is_round_trip(self) -> bool:
        return self.start == self.target


@dataclass(frozen=True)
class ScenarioSet:
    """Validated scenarios on one map, with the protocol's settings."""

    scenarios: tuple[Scenario, ...]
    grid_map: GridMap
    order: Order = DEFAULT_ORDER
    budget_per_subgoal: int = DEFAULT_BUDGET
    source: str = "<memory>"
    budget_given: bool = True
    """Whether the file set ``budget_per_subgoal`` (False: the default was taken)."""

    def __len__(self) -> int:
        return len(self.scenarios)


def shipped_sets(env: str | None = None) -> list[str]:
    """Names of the scenario sets that ship with steerable (``grid-26``, ``grid-20``, ``keydoor``, ...); with
    ``env``, only those for that env (``grid`` or ``keydoor``)."""
    folder = resources.files("steerable") / "data" / "scenarios"
    names = sorted(p.name.removesuffix(".json") for p in folder.iterdir() if p.name.endswith(".json"))
    return [n for n in names if env is None or scenario_env(n) == env]


def shipped_set_text(name: str) -> str:
    """The JSON text of the shipped scenario set ``name`` (one of `shipped_sets`)."""
    return (resources.files("steerable") / "data" / "scenarios" / f"{name}.json").read_text("utf-8")


def _read_source(source: str | Path) -> tuple[str, str]:
    """The text of a scenario file, or of a shipped set by name; returns (label, text)."""
    path = Path(source)
    if not path.exists() and str(source) in shipped_sets():
        return str(source), shipped_set_text(str(source))
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        hint = f" or shipped scenario set (shipped: {', '.join(shipped_sets())})" if path.suffix == "" else ""
        raise InputError(f"{source}: no such file{hint}") from None
    except IsADirectoryError:
        raise InputError(f"{source}: is a directory, not a scenario file") from None
    try:
        return str(source), raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{source}: not a UTF-8 text file (is it binary?)") from None


def _read_json(source: str | Path) -> tuple[str, Any]:
    label, text = _read_source(source)
    try:
        return label, json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(f"{label}: not valid JSON: {err.msg} at line {err.lineno} column {err.colno}") from None


def _env_of(data: Any) -> str:
    return data.get("env", "grid") if isinstance(data, dict) else "grid"


def scenario_env(source: str | Path) -> str:
    """Which env a scenario file is for: ``grid`` or ``keydoor`` (its ``env`` key)."""
    return _env_of(_read_json(source)[1])


def load_scenarios(source: str | Path, *, grid_map: GridMap | None = None) -> ScenarioSet:
    """Load and validate a scenario file (a path, or the name of a shipped set).

    ``grid_map`` is the map the scenarios will run on (a trained run's map); a file's own map must have the
    same size and walls. Without either, the default grid. Raises `InputError` naming the file, the scenario
    and the field.
    """
    label, data = _read_json(source)
    if _env_of(data) == "keydoor":
        raise InputError(f"{label}: a key-door scenario file; steer a key-door run with it")
    return parse_scenarios(data, source=label, grid_map=grid_map)


def load_keydoor_scenarios(source: str | Path, *, stages: Sequence[Stage] | None = None) -> KeyDoorScenarioSet:
    """Load and validate a key-door scenario file (a path, or a shipped set's name) for ``stages`` (default:
    the shipped four)."""
    label, data = _read_json(source)
    if _env_of(data) != "keydoor":
        raise InputError(f'{label}: not a key-door scenario file (it needs "env": "keydoor")')
    return parse_keydoor_scenarios(data, source=label, stages=stages)


def parse_scenarios(data: Any, *, source: str = "<memory>", grid_map: GridMap | None = None) -> ScenarioSet:
    """Validate already-parsed JSON; see `load_scenarios`."""
    fail = _fail_in(source)

    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a JSON object with a 'scenarios' list")
    unknown = sorted(set(data) - _FILE_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key (allowed: {', '.join(sorted(_FILE_KEYS))})")

    file_map = None
    if "map" in data:
        try:
            file_map = GridMap.from_rows(data["map"])
        except InputError as err:
            raise fail("map", str(err)) from None
    if file_map is not None and grid_map is not None and not file_map.same_layout(grid_map):
        raise fail("map", f"a {file_map.describe()}, but the run uses a {grid_map.describe()}")
    the_map = grid_map or file_map or default_map()

    if data.get("env", "grid") != "grid":
        raise fail("env", f"must be 'grid' or 'keydoor', got {data['env']!r}")
    order_value = data.get("order", DEFAULT_ORDER.value)
    if order_value not in {o.value for o in Order}:
        raise fail("order", f"{order_value!r} is not one of {', '.join(o.value for o in Order)}")
    budget = _parse_budget(data, fail)

    items = data.get("scenarios")
    if not isinstance(items, list):
        raise fail(
            "scenarios", "missing or not a list" if items is None else f"must be a list, got {type(items).__name__}"
        )
    if not items:
        raise fail("scenarios", "the list is empty")
    scenarios = []
    seen: set[str] = set()
    for i, item in enumerate(items):
        scenario = _parse_scenario(item, i, the_map, fail)
        if scenario.name in seen:
            raise fail("name", f"{scenario.name!r} is used twice", f"scenario {scenario.name!r} (#{i}): ")
        seen.add(scenario.name)
        scenarios.append(scenario)
    return ScenarioSet(tuple(scenarios), the_map, Order(order_value), budget, source, "budget_per_subgoal" in data)


def _fail_in(source: str) -> Any:
    def fail(field: str, problem: str, where: str = "") -> InputError:
        return InputError(f"{source}: {where}field {field!r}: {problem}")

    return fail


def _parse_budget(data: dict[str, Any], fail: Any) -> int:
    budget = data.get("budget_per_subgoal", DEFAULT_BUDGET)
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise fail("budget_per_subgoal", f"must be a whole number of steps >= 1, got {budget!r}")
    return budget


@dataclass(frozen=True)
class KeyDoorScenario:
    """Per stage, a grid `Scenario` from the stage's start through the user's sub-goals and the key (in that
    order) to the door."""

    name: str
    stages: tuple[Scenario, ...]


@dataclass(frozen=True)
class KeyDoorScenarioSet:
    """Validated key-door scenarios; the protocol's order is `Order.GIVEN` (`docs/protocol.md`, Test protocol)."""

    scenarios: tuple[KeyDoorScenario, ...]
    stages: tuple[Stage, ...]
    budget_per_subgoal: int = DEFAULT_BUDGET
    source: str = "<memory>"
    order: Order = Order.GIVEN

    def __len__(self) -> int:
        return len(self.scenarios)


def parse_keydoor_scenarios(
    data: Any, *, source: str = "<memory>", stages: Sequence[Stage] | None = None
) -> KeyDoorScenarioSet:
    """Validate an already-parsed key-door scenario file; see `load_keydoor_scenarios`."""
    fail = _fail_in(source)
    stage_list = tuple(stages) if stages is not None else default_stages()
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a JSON object with a 'scenarios' list")
    unknown = sorted(set(data) - _KEYDOOR_FILE_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key in a key-door file (allowed: {', '.join(sorted(_KEYDOOR_FILE_KEYS))})")
    budget = _parse_budget(data, fail)
    items = data.get("scenarios")
    if not isinstance(items, list) or not items:
        raise fail("scenarios", "missing, empty or not a list")
    scenarios: list[KeyDoorScenario] = []
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("name"), str) or not item["name"]:
            raise fail(f"scenarios[{i}]", "must be an object with a non-empty 'name' and 'stages'")
        name = item["name"]
        where = f"scenario {name!r} (#{i}): "
        unknown = sorted(set(item) - {"name", "stages"})
        if unknown:
            raise fail(unknown[0], "unknown key (allowed: name, stages)", where)
        if any(s.name == name for s in scenarios):
            raise fail("name", f"{name!r} is used twice", where)
        raw = item.get("stages")
        if not isinstance(raw, list) or len(raw) != len(stage_list):
            raise fail("stages", f"must list all {len(stage_list)} stages, got {raw!r:.60}", where)
        per_stage = []
        for k, (entry, stage) in enumerate(zip(raw, stage_list, strict=True)):
            if not isinstance(entry, dict) or set(entry) - {"subgoals"}:
                raise fail(f"stages[{k}]", "must be an object with only 'subgoals'", where)
            stage_fail = _fail_in(f"{source}: stage {k + 1}")
            user = entry.get("subgoals", [])
            if not isinstance(user, list):
                raise stage_fail("subgoals", f"must be a list of [x, y], got {type(user).__name__}", where)
            grid = {
                "name": f"{name}/stage {k + 1}",
                "start": list(stage.start),
                "subgoals": [*user, list(stage.key)],  # the key comes after the user's sub-goals
                "target": list(stage.door),
            }
            per_stage.append(_parse_scenario(grid, i, stage.grid_map, stage_fail))
        scenarios.append(KeyDoorScenario(name, tuple(per_stage)))
    return KeyDoorScenarioSet(tuple(scenarios), stage_list, budget, source)


def _parse_scenario(item: Any, i: int, grid_map: GridMap, fail: Any) -> Scenario:
    where = f"scenario #{i}: "
    if not isinstance(item, dict):
        raise fail(f"scenarios[{i}]", f"must be an object with keys {', '.join(sorted(_SCENARIO_KEYS))}")
    name = item.get("name")
    if isinstance(name, str) and name:
        where = f"scenario {name!r} (#{i}): "
    unknown = sorted(set(item) - _SCENARIO_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown key (allowed: {', '.join(sorted(_SCENARIO_KEYS))})", where)
    for key in _REQUIRED_SCENARIO_KEYS:
        if key not in item:
            raise fail(key, "missing", where)
    if not isinstance(name, str) or not name:
        raise fail("name", f"must be a non-empty string, got {name!r}", where)

    def position(field: str, value: Any) -> Pos:
        try:
            pos = as_pos(value)
        except InputError as err:
            raise fail(field, str(err), where) from None
        if not grid_map.in_bounds(pos):
            raise fail(field, f"{list(pos)} is off the {grid_map.width}x{grid_map.height} map", where)
        if pos in grid_map.walls:
            raise fail(field, f"{list(pos)} is on a wall", where)
        return pos

    start = position("start", item["start"])
    target = position("target", item["target"])
    raw_subgoals = item.get("subgoals", [])
    if not isinstance(raw_subgoals, list):
        raise fail("subgoals", f"must be a list of [x, y], got {type(raw_subgoals).__name__}", where)
    subgoals = tuple(position(f"subgoals[{k}]", value) for k, value in enumerate(raw_subgoals))
    return Scenario(name, start, subgoals, target)  # one no path joins is answered as such (`evaluate`)


def keydoor_scenario_set_to_json(scenario_set: KeyDoorScenarioSet) -> dict[str, Any]:
    """The JSON object of a key-door scenario set, as `load_keydoor_scenarios` reads it."""
    return {
        "env": "keydoor",
        "budget_per_subgoal": scenario_set.budget_per_subgoal,
        "scenarios": [
            {"name": s.name, "stages": [{"subgoals": [list(g) for g in stage.subgoals[:-1]]} for stage in s.stages]}
            for s in scenario_set.scenarios
        ],
    }


def scenario_set_to_json(scenario_set: ScenarioSet, *, include_map: bool = True) -> dict[str, Any]:
    """The JSON object of a scenario set, as `load_scenarios` reads it."""
    data: dict[str, Any] = {}
    if include_map:
        data["map"] = scenario_set.grid_map.to_rows(marks=False)
    data["order"] = scenario_set.order.value
    data["budget_per_subgoal"] = scenario_set.budget_per_subgoal
    data["scenarios"] = [
        {"name": s.name, "start": list(s.start), "subgoals": [list(g) for g in s.subgoals], "target": list(s.target)}
        for s in scenario_set.scenarios
    ]
    return data


def map_budget(grid_map: GridMap) -> int:
    """The sub-goal budget for steering across a whole map when none is given: the default 100, or the map's
    free cells when they are more (a leg of a 32 x 32 maze can be 300 steps, of a real map thousands)."""
    return max(DEFAULT_BUDGET, int((~grid_map.wall_mask).sum()))
