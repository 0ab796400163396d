"""What ``steerable serve`` serves, read the same way in the server and in each of its steering workers
(`steerable.web.pool`): the runs under a folder, the maps of ``--maps DIR`` and the worlds of ``--worlds DIR``,
each loaded on first use and kept, and the report a steer request's body asks for. A request names a map or a
world; no path a client sends is ever opened."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from steerable.envs.world import World, read_world
from steerable.errors import InputError
from steerable.evaluation.controllers import OracleController
from steerable.evaluation.planning import Order
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.results import EvalReport
from steerable.evaluation.scenarios import parse_scenarios
from steerable.evaluation.steerable_run import (
    CostSteering,
    MapSteering,
    StageSteering,
    SteerableRun,
    run_moves,
    steering_costs,
)
from steerable.evaluation.steering import steer_scenarios
from steerable.maps.grid_map import GridMap
from steerable.methods.registry import load_run
from steerable.methods.run_files import CONFIG_FILE

STEER_KEYS = frozenset({"run", "controller", "order", "scenarios", "map_name", "world", "moves", "rollouts", "seed"})
POLICY_KEYS = frozenset({"run", "from", "goal"})
POLICY_WINDOW = 64
"""A policy's moves are answered within this many cells of the cell asked about (a square of 129 cells a side at
most): all of a small map's, and of a big one what is drawn around the cell a user clicked."""
MAP_SUFFIXES = (".map", ".txt")
"""The files `Maps` lists: Moving AI maps and our ASCII rows."""


class Maps:
    """The maps of ``steerable serve --maps DIR``, by name (the file's stem); read on first use and kept."""

    def __init__(self, folder: Path | None) -> None:
        self.folder = folder.resolve() if folder is not None else None
        if self.folder is not None and not self.folder.is_dir():
            raise InputError(f"--maps {folder}: no such folder")
        self._files = (
            {p.stem: p for p in sorted(self.folder.iterdir()) if p.suffix in MAP_SUFFIXES and p.is_file()}
            if self.folder is not None
            else {}
        )
        self._read: dict[str, GridMap] = {}
        self._lock = threading.Lock()

    def names(self) -> list[str]:
        return sorted(self._files)

    def path_of(self, name: str) -> Path:
        """The file of a listed name; `LookupError` for any other (nothing a client types reaches elsewhere)."""
        if name not in self._files:
            listed = ", ".join(self.names()) or "none: serve with --maps DIR"
            raise LookupError(f"no map {name!r} here (maps: {listed})")
        return self._files[name]

    def get(self, name: str) -> GridMap:
        path = self.path_of(name)
        with self._lock:
            if name not in self._read:
                self._read[name] = GridMap.from_file(path)
            return self._read[name]

    def listing(self) -> list[dict[str, Any]]:
        """Each map's name and size, every map read (and kept) by the reader that steering uses, so that a
        map listed is a map that steers."""

        def size(name: str) -> dict[str, Any]:
            grid_map = self.get(name)
            return {"width": grid_map.width, "height": grid_map.height}

        return _listing(self.names(), "name", size, InputError)


class Worlds:
    """The worlds of ``steerable serve --worlds DIR`` (each ``*.json``), by name (the file's stem); read on first
    use and kept. Only the server reads them: a request names one, and the world's truth (what each kind of
    ground costs) measures a terrain run's path and plans the oracle's."""

    def __init__(self, folder: Path | None) -> None:
        self.folder = folder.resolve() if folder is not None else None
        if self.folder is not None and not self.folder.is_dir():
            raise InputError(f"--worlds {folder}: no such folder")
        self._files = (
            {p.stem: p for p in sorted(self.folder.iterdir()) if p.suffix == ".json" and p.is_file()}
            if self.folder is not None
            else {}
        )
        self._read: dict[str, World] = {}
        self._lock = threading.Lock()

    def names(self) -> list[str]:
        return sorted(self._files)

    def get(self, name: str) -> World:
        """The world of a listed name; `LookupError` for any other (a path included: it is only a name here)."""
        if name not in self._files:
            listed = ", ".join(self.names()) or "none: serve with --worlds DIR"
            raise LookupError(f"no world {name!r} here (worlds: {listed})")
        with self._lock:
            if name not in self._read:
                self._read[name] = read_world(self._files[name])
            return self._read[name]

    def listing(self) -> list[dict[str, Any]]:
        """Each world's name and its kinds of ground, every world read (and kept), so that a world listed is a
        world that steers."""
        return _listing(self.names(), "name", lambda name: {"kinds": sorted(self.get(name).costs)}, InputError)


class Runs:
    """The runs under ``root`` (itself a run, or a folder of runs), loaded once each and kept."""

    def __init__(self, root: Path) -> None:
        self.root = root.resolve()
        if not self.root.is_dir():
            raise InputError(f"{root}: no such run directory or folder of runs")
        self._loaded: dict[str, SteerableRun] = {}
        self._stamps: dict[str, tuple[tuple[str, int, int], ...]] = {}
        self._lock = threading.Lock()
        if not self.ids():
            raise InputError(f"{root}: holds no run (no {CONFIG_FILE} in it or below it)")

    def ids(self) -> list[str]:
        """Each run's id: its path relative to ``root``, or the folder's name when ``root`` is the run."""
        if (self.root / CONFIG_FILE).is_file():
            return [self.root.name or "run"]
        found = [p.parent for p in self.root.rglob(CONFIG_FILE) if "tb" not in p.relative_to(self.root).parts]
        return sorted(p.relative_to(self.root).as_posix() for p in found)

    def path_of(self, run_id: str) -> Path:
        """The run's folder; `LookupError` for an id that names no run under ``root`` (``..`` included)."""
        if run_id not in self.ids():  # only ids found under root: nothing a client types reaches elsewhere
            raise LookupError(f"no run {run_id!r} here (runs: {', '.join(self.ids())})")
        return self.root if (self.root / CONFIG_FILE).is_file() else (self.root / run_id).resolve()

    def get(self, run_id: str) -> SteerableRun:
        """The run, loaded on its first request (the folder is searched only then) and kept while its files
        stay as they were: a run folder deleted while served is a `LookupError` (404), one changed is read
        again, and one that no longer reads is a `RunUnreadableError` (422)."""
        with self._lock:
            path = self.path_of(run_id)
            stamp = _files_stamp(path)
            if stamp is None:
                self._loaded.pop(run_id, None)
                raise LookupError(f"run {run_id!r} is gone from the served folder")
            if run_id not in self._loaded or self._stamps.get(run_id) != stamp:
                self._loaded.pop(run_id, None)
                try:
                    self._loaded[run_id] = load_run(path)
                except InputError as err:
                    raise RunUnreadableError(f"run {run_id!r} cannot be read now: {err}") from None
                self._stamps[run_id] = stamp
            return self._loaded[run_id]

    def listing(self) -> list[dict[str, Any]]:
        """Each run's id, task, map and seed, each run loaded (and kept) as a steer request loads it."""

        def about(run_id: str) -> dict[str, Any]:
            run = self.get(run_id)
            return {"task": run.kind, "map": run.where, "seed": run.seed}

        return _listing(self.ids(), "id", about, RunUnreadableError, LookupError)


def _listing(
    names: list[str], key: str, describe: Callable[[str], dict[str, Any]], *broken: type[Exception]
) -> list[dict[str, Any]]:
    """``{key: name, **describe(name)}`` for each name; one that raises ``broken`` (a file that does not read,
    a run gone since it was found) is listed with its reason, not hidden."""
    out: list[dict[str, Any]] = []
    for name in names:
        try:
            out.append({key: name, **describe(name)})
        except broken as err:
            out.append({key: name, "error": str(err)})
    return out


class RunUnreadableError(Exception):
    """A served run whose files no longer read (changed or corrupted while served): answered 422."""


def _files_stamp(folder: Path) -> tuple[tuple[str, int, int], ...] | None:
    """Each file's name, modification time and size in ``folder`` (None: the folder or its config is gone)."""
    try:
        if not (folder / CONFIG_FILE).is_file():
            return None
        return tuple(sorted((p.name, p.stat().st_mtime_ns, p.stat().st_size) for p in folder.iterdir() if p.is_file()))
    except OSError:
        return None


def steer_report(runs: Runs, data: Any, maps: Maps | None = None, worlds: Worlds | None = None) -> Any:
    """`steer_scenarios`'s `EvalReport` for a ``POST /api/steer`` body (what a worker steers).

    ``world`` names a world of ``--worlds DIR``: a terrain run's path is then measured against the optimum
    over its true costs, and the oracle plans over them. ``moves`` is the oracle's move set, by default the
    named run's: the optimum the page draws beside a run's path moves as the run does."""
    if not isinstance(data, dict):
        raise InputError("request body: a JSON object with 'scenarios' (and 'run', 'controller', 'order')")
    unknown = sorted(set(data) - STEER_KEYS)
    if unknown:
        raise InputError(f"request body: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(STEER_KEYS))})")
    run_id = data.get("run")
    if run_id is not None and not isinstance(run_id, str):
        raise InputError("run: a run id from /api/runs, or null for the oracle")
    order = data.get("order")
    scenarios = data.get("scenarios")
    if not isinstance(scenarios, dict):
        raise InputError("scenarios: a scenario file's JSON object (as `steerable evaluate --scenarios` reads)")
    moves = data.get("moves")
    if moves is not None and (isinstance(moves, bool) or moves not in (4, 8)):
        raise InputError(f"moves: 4 or 8, got {moves!r}")
    world_name = data.get("world")
    if world_name is not None and not isinstance(world_name, str):
        raise InputError("world: a world's name from /api/worlds")
    world = (worlds or Worlds(None)).get(world_name) if world_name is not None else None
    map_name = data.get("map_name")
    map_file: GridMap | None = None
    if map_name is not None:
        if not isinstance(map_name, str):
            raise InputError("map_name: a map's name from /api/maps")
        if "map" in scenarios:
            raise InputError("scenarios: give the map by map_name or in the scenarios, not both")
        map_file = (maps or Maps(None)).get(map_name)  # read once a worker, not once a scenario
    run = runs.get(run_id) if run_id is not None else None
    # a run steers by its first controller unless the body names one; with no run, the oracle
    controller = data.get("controller") or (run.controllers[0] if run is not None else "oracle")
    if map_file is not None and run is not None and not (isinstance(run, MapSteering) and run.steers_any_map):
        raise InputError(f"map_name: a {run.kind} run steers on its own map; a train-maps run steers on any")
    own = run_moves(run) if run is not None else None
    if run is not None and moves is not None and controller != "oracle" and moves != own:
        raise InputError(f"moves: a {run.kind} run steers with its own {own} moves, not {moves}")
    if moves is None:
        moves = own or 4
    costed = steering_costs(run)
    if world is not None and costed is None:
        raise InputError("world: a world measures a terrain run (train terrain); name one in 'run'")
    rollouts = data.get("rollouts")
    if rollouts is not None:
        return _rollouts(costed, scenarios, controller, world, rollouts, data.get("seed", 0))
    if "seed" in data:
        raise InputError("seed: the seed of the world's chance, with rollouts")
    if costed is not None:
        return _steer_terrain_run(costed, scenarios, controller, order, moves, world, map_name, maps)
    stages = None
    if controller == "oracle" and run is not None and map_file is None:  # BFS where the run steers
        if isinstance(run, StageSteering):
            stages = run.stages
        elif isinstance(run, MapSteering) and run.layout is not None and scenarios.get("env", "grid") == "grid":
            scenarios = {**scenarios, "map": list(run.layout.to_rows(marks=False))}  # key-door: their own stages
    if controller == "oracle":
        run = None
        if moves == 8:
            return _oracle_8_moves(scenarios, order, map_file, stages)
    return steer_scenarios(
        scenarios, run=run, controller=controller, order=order, stages=stages, map_file=map_file, label="scenarios"
    )


def _rollouts(
    run: CostSteering | None, scenarios: dict[str, Any], controller: str, world: World | None, rollouts: Any, seed: Any
) -> dict[str, Any]:
    """A request with ``rollouts``: each scenario played that many times with the world's chance
    (`steer_rollouts`), by the terrain run's controller or, with ``controller: "oracle"``, by the optimal policy
    over the world's truth on the run's map. The answer: ``{"rollouts": N, "scenarios": [rows], "meta": ...}``,
    each row as ``evaluate --rollouts`` writes it."""
    from steerable.evaluation.steering import steer_rollouts

    if isinstance(rollouts, bool) or not isinstance(rollouts, int) or rollouts < 1:
        raise InputError(f"rollouts: a whole number of plays a scenario, 1 or more, got {rollouts!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed: a whole number, 0 or more, got {seed!r}")
    if world is None or run is None:
        raise InputError("rollouts: play a terrain run (train terrain) in a world; name both ('run', 'world')")
    if controller == "oracle":  # on the run's map as it was read in training: no file read again
        report = steer_rollouts(
            scenarios,
            map_file=run.terrain_map(None),
            world=world,
            rollouts=rollouts,
            seed=seed,
            moves=run.moves,
            label="scenarios",
        )
    else:
        report = steer_rollouts(
            scenarios, run=run, controller=controller, world=world, rollouts=rollouts, seed=seed, label="scenarios"
        )
    return {"rollouts": rollouts, "scenarios": [r.to_json() for r in report.scenarios], "meta": report.meta}


def _position(data: dict[str, Any], key: str) -> tuple[int, int]:
    value = data.get(key)
    if not isinstance(value, list) or len(value) != 2 or not all(type(v) is int and v >= 0 for v in value):
        raise InputError(f"{key}: a cell [x, y] of two whole numbers, 0 or more, got {value!r}")
    return value[0], value[1]


def policy_report(runs: Runs, data: Any) -> dict[str, Any]:
    """``POST /api/policy``: the move a terrain run's policy (the least expected cost over what it learned of
    its ground, docs/protocol.md, Effects) would take from ``from`` towards ``goal``, and the move it would take
    from every cell of the policy's region within `POLICY_WINDOW` of it: ``rows`` from ``[x0, y0]``, one
    character a cell, the move's index in ``moves`` or ``.`` where it has none (a wall, the goal, a cell
    outside the region, or one from which the goal is not reached)."""
    import numpy as np

    from steerable.maps.grid_map import moves_of

    if not isinstance(data, dict):
        raise InputError("request body: a JSON object with 'run', 'from' and 'goal'")
    unknown = sorted(set(data) - POLICY_KEYS)
    if unknown:
        raise InputError(f"request body: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(POLICY_KEYS))})")
    run_id = data.get("run")
    if not isinstance(run_id, str):
        raise InputError("run: a run id from /api/runs")
    here, goal = _position(data, "from"), _position(data, "goal")
    run = steering_costs(runs.get(run_id))
    if run is None or "expected" not in run.controllers:
        raise InputError(f"run: {run_id} has no policy over effects (a train-terrain run that learned them)")
    grid_map = run.terrain_map(None).grid_map
    for label, (x, y) in (("from", here), ("goal", goal)):
        if not grid_map.is_free((x, y)):
            raise InputError(f"{label}: {[x, y]} is off the map or on a wall")
    leg = run.controller("expected", grid_map).policy(here, goal)  # type: ignore[attr-defined]
    x0, y0 = max(0, here[0] - POLICY_WINDOW), max(0, here[1] - POLICY_WINDOW)
    x1 = min(grid_map.width, here[0] + POLICY_WINDOW + 1)
    y1 = min(grid_map.height, here[1] + POLICY_WINDOW + 1)
    window = leg.actions[y0:y1, x0:x1]
    chars = np.where(window >= 0, window.astype(np.int16) + ord("0"), ord(".")).astype(np.uint8)
    value = leg.value(here)
    return {
        "from": list(here),
        "goal": list(goal),
        "action": leg.act(here),
        "expected_cost": value if np.isfinite(value) and leg.sure else None,
        "sure": leg.sure,
        "moves": [list(m) for m in moves_of(run.moves)],
        "x0": x0,
        "y0": y0,
        "rows": [row.tobytes().decode("ascii") for row in chars],
    }


def answer(runs: Runs, data: Any, maps: Maps | None = None, worlds: Worlds | None = None) -> Any:
    """What a worker answers a body with: ``{"policy": {...}}`` (from ``POST /api/policy``) by `policy_report`,
    every other by `steer_report`."""
    if isinstance(data, dict) and set(data) == {"policy"}:
        return policy_report(runs, data["policy"])
    return steer_report(runs, data, maps, worlds)


def _steer_terrain_run(
    run: CostSteering,
    scenarios: dict[str, Any],
    controller: str,
    order: Any,
    moves: int,
    world: World | None,
    map_name: str | None,
    maps: Maps | None,
) -> EvalReport:
    """A terrain run's request: the run by A* over its learned costs, or the oracle where it steers (over the
    world's true costs with a world; without one, the shortest path in steps), on its own map or a served one."""
    map_path = (maps or Maps(None)).path_of(map_name) if map_name is not None else None
    if controller != "oracle":
        return steer_scenarios(
            scenarios, run=run, controller=controller, order=order, map_file=map_path, world=world, label="scenarios"
        )
    terrain = run.terrain_map(map_path)
    if world is not None:  # the oracle reads the terrain from its file (10 ms for 512 x 512)
        terrain_file = Path(terrain.source)
        return steer_scenarios(
            scenarios,
            controller="oracle",
            order=order,
            map_file=terrain_file,
            world=world,
            moves=moves,
            label="scenarios",
        )
    if moves == 8:
        return _oracle_8_moves(scenarios, order, terrain.grid_map, None)
    return steer_scenarios(scenarios, controller="oracle", order=order, map_file=terrain.grid_map, label="scenarios")


def _oracle_8_moves(
    scenarios: dict[str, Any], order: Any, map_file: GridMap | None, stages: tuple[Any, ...] | None
) -> EvalReport:
    """The oracle with the benchmark's 8 moves on a grid map, measured as `steer_scenarios` measures the
    oracle (which moves 4 ways on a grid map): the optimum beside an 8-move run's path."""
    if stages is not None or scenarios.get("env", "grid") != "grid":
        raise InputError("moves: key-door stages are steered with 4 moves")
    if order is not None and order not in [o.value for o in Order]:
        raise InputError(f"order must be one of {', '.join(o.value for o in Order)}, got {order!r}")
    scenario_set = parse_scenarios(scenarios, source="scenarios", grid_map=map_file)
    oracle = OracleController(scenario_set.grid_map, 8)
    return evaluate(oracle, scenario_set, order=Order(order) if order else None, controller_name="oracle")
