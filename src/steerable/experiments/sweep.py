"""Sweeps: seeds x settings, each trial trained and steered, on a process pool or a Ray cluster.

A spec is a TOML (or JSON) file::

    task = "grid"                  # grid, keydoor, maps, a shipped walled map (four-rooms, two-rooms),
                                   # or an ASCII map file with S and G to train grid on
    seeds = 5                      # how many (0 .. N-1), or a list of seeds
    scenarios = ["grid-26"]        # shipped sets or scenario files, steered after training

    [base]                         # settings over the task's defaults (TrainConfig; MapsConfig for maps)
    episodes = 3000

    [grid]                         # every combination of these values is one setting
    subgoal_objective = ["paths", "sil"]

Each finished trial is written to ``DIR/trials/`` as it lands, so ``--resume`` after a kill loses none and
reruns none. Everything returned is plain data.
"""

from __future__ import annotations

import itertools
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from steerable.config import config_from_dict, default_config, read_settings_file, settings_path
from steerable.errors import InputError
from steerable.experiments.parallel import Runner, results_of, run_jobs
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap

SPEC_KEYS = {"task", "seeds", "scenarios", "base", "grid"}
SWEEP_TASKS = ("grid", "keydoor", "maps")
SPEC_FILE, TRIALS_DIR = "spec.json", "trials"
SHIPPED_MAPS = ("four-rooms", "two-rooms")
"""Walled maps shipped with the package, which a spec's task may name instead of a map file."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the task (and its map file), base settings, the grid of overrides, seeds, scenarios."""

    task: str
    map_rows: tuple[str, ...] | None
    base: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: tuple[int, ...]
    scenarios: tuple[str, ...]
    source: str = "<memory>"

    def settings(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values, the grid's keys in sorted order."""
        keys = sorted(self.grid)
        return [dict(zip(keys, values, strict=True)) for values in itertools.product(*(self.grid[k] for k in keys))]

    def config(self, setting: dict[str, Any], seed: int) -> dict[str, Any]:
        """The trial's full config as plain data (checked: a wrong type fails here, before anything runs)."""
        data = {**self.base, **setting, "seed": seed}
        if self.task == "maps":
            from steerable.methods.maps.config import maps_config_from_dict

            return maps_config_from_dict(data, source=self.source).to_dict()
        defaults = default_config(self.task).to_dict()
        return config_from_dict({**defaults, **data}, source=self.source).to_dict()

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "map": list(self.map_rows) if self.map_rows else None,
            "base": self.base,
            "grid": self.grid,
            "seeds": list(self.seeds),
            "scenarios": list(self.scenarios),
        }


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep spec (a file, or the name of one that ships: `steerable.config.shipped_settings`);
    anything wrong is one `InputError` line naming the file and the field."""
    path = settings_path(path, "sweeps")
    data = read_settings_file(path, "sweeps")
    return parse_sweep_spec(data, source=str(path), folder=path.parent)


def parse_sweep_spec(data: dict[str, Any], *, source: str = "<memory>", folder: Path = Path()) -> SweepSpec:
    def fail(field: str, problem: str) -> InputError:
        return InputError(f"{source}: field {field!r}: {problem}")

    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise fail(unknown[0], f"unknown (allowed: {', '.join(sorted(SPEC_KEYS))})")
    task = data.get("task")
    if not isinstance(task, str) or not task:
        raise fail("task", "missing: grid, keydoor, maps, or a map file")
    map_rows = None
    if task not in SWEEP_TASKS:
        map_path = Path(task) if Path(task).is_absolute() else folder / task
        if task in SHIPPED_MAPS:
            map_path = Path(str(resources.files("steerable") / "data" / "maps" / f"{task}.txt"))
        elif not map_path.is_file():
            raise fail("task", f"{task!r} is neither grid, keydoor, maps, a shipped map nor a map file")
        grid_map = GridMap.from_file(map_path)
        if grid_map.start is None or grid_map.target is None:
            raise fail("task", f"the map {task} needs a start S and a target G to train on")
        task, map_rows = "grid", tuple(grid_map.to_rows())
    seeds_value = data.get("seeds", 1)
    if isinstance(seeds_value, bool):
        raise fail("seeds", "a count or a list of seeds")
    if isinstance(seeds_value, int):
        if seeds_value < 1:
            raise fail("seeds", f"at least 1, got {seeds_value}")
        seeds = tuple(range(seeds_value))
    elif (
        isinstance(seeds_value, list)
        and seeds_value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds_value)
    ):
        if len(set(seeds_value)) != len(seeds_value):
            raise fail("seeds", "a seed is listed twice")
        seeds = tuple(seeds_value)
    else:
        raise fail("seeds", "a count or a non-empty list of whole numbers >= 0")
    scenarios = data.get("scenarios", [])
    if not isinstance(scenarios, list) or not scenarios or not all(isinstance(s, str) for s in scenarios):
        raise fail("scenarios", "a non-empty list of shipped set names or scenario files")
    scenarios = [s if not (folder / s).is_file() else str(folder / s) for s in scenarios]
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise fail("base", "a table of settings")
    for key in ("seed", "task"):
        if key in base:
            raise fail(f"base.{key}", "set by the sweep itself")
    grid = data.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise fail("grid", "missing or empty: a table of settings, each with a list of values to sweep")
    for key, values in grid.items():
        if key in ("seed", "task"):
            raise fail(f"grid.{key}", "set by the sweep itself (use seeds)")
        if not isinstance(values, list) or not values:
            raise fail(f"grid.{key}", "a non-empty list of values")
    spec = SweepSpec(task, map_rows, base, grid, seeds, tuple(scenarios), source)
    for setting in spec.settings():
        spec.config(setting, spec.seeds[0])
    _check_scenarios(spec)
    return spec


def _check_scenarios(spec: SweepSpec) -> None:
    """Load every scenario set now: a broken file fails before hours of training, not after."""
    from steerable.evaluation.scenarios import load_keydoor_scenarios, load_scenarios, scenario_env

    for name in spec.scenarios:
        env = scenario_env(name)
        if spec.task == "keydoor":
            if env != "keydoor":
                raise InputError(f"{spec.source}: field 'scenarios': {name} is not a key-door set")
            load_keydoor_scenarios(name)
        elif env == "keydoor":
            raise InputError(f"{spec.source}: field 'scenarios': {name} is a key-door set, the task is {spec.task}")
        elif spec.task == "grid":
            load_scenarios(name, grid_map=GridMap.from_rows(spec.map_rows) if spec.map_rows else None)
        else:
            from steerable.evaluation.controllers import check_map_size

            check_map_size(load_scenarios(name).grid_map)


def trial_name(setting_index: int, seed: int) -> str:
    return f"setting-{setting_index:03d}-seed-{seed}"


def run_trial(payload: dict[str, Any]) -> dict[str, Any]:
    """One trial in a worker (plain data in and out): the task's method (`steerable.methods.registry`) trains,
    then steers every scenario set as ``steerable evaluate`` does."""
    from steerable.evaluation.steering import steer_scenarios
    from steerable.methods.registry import method

    started = time.time()
    clock = time.perf_counter()
    spec = SweepSpec(**payload["spec"])
    config_data = payload["config"]
    run = method(spec.task).train(_settings(spec.task, config_data), _training_task(spec))
    train_seconds = time.perf_counter() - clock
    sets = {name: asdict(steer_scenarios(name, run=run).summary) for name in spec.scenarios}
    rates = [s["success_rate"] for s in sets.values()]
    ratios = [s["mean_optimal_ratio"] for s in sets.values() if s["mean_optimal_ratio"] is not None]
    return {
        "name": trial_name(payload["setting_index"], config_data["seed"]),
        "setting_index": payload["setting_index"],
        "setting": payload["setting"],
        "seed": config_data["seed"],
        "sets": sets,
        "success_rate": float(np.mean(rates)),
        "mean_optimal_ratio": float(np.mean(ratios)) if len(ratios) == len(rates) else None,
        "train_seconds": train_seconds,
        "started_at": started,
        "seconds": time.perf_counter() - clock,
    }


def _settings(task: str, data: dict[str, Any]) -> Any:
    """A trial's config, read back from its plain data."""
    if task == "maps":
        from steerable.methods.maps.config import maps_config_from_dict

        return maps_config_from_dict(data)
    return config_from_dict(data)


def _training_task(spec: SweepSpec) -> Any:
    """What the task's method trains on: key-door's stages, the grid's map with its goal, or nothing (maps)."""
    if spec.task == "keydoor":
        from steerable.maps.stages import default_stages

        return default_stages()
    if spec.task == "grid":
        from steerable.envs.registry import GRID, default_map
        from steerable.envs.vector import grid_task

        return grid_task(GridMap.from_rows(spec.map_rows) if spec.map_rows else default_map(), GRID.goal_reward)
    return None


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    runner: Runner | None = None,
    resume: bool = False,
    log: Callable[[str], None] = lambda line: None,
) -> dict[str, Any]:
    """Every (setting, seed) of ``spec`` on ``runner``; finished trials land in ``out/trials/`` at once.

    With ``resume``, trials already in ``out`` are read back, not rerun (the spec must be the one they ran
    under). Returns the ``results.json`` data.
    """
    out = Path(out)
    runner = runner or Runner()
    trials_dir = out / TRIALS_DIR
    spec_file = out / SPEC_FILE
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a directory")
    if spec_file.exists():
        try:
            earlier = json.loads(spec_file.read_text("utf-8"))
        except ValueError:  # not JSON, or not text
            raise InputError(f"{spec_file}: corrupt (not JSON)") from None
        if not resume:
            raise InputError(f"{out}: already holds a sweep; --resume to finish it, or choose another --out")
        if earlier != spec.to_json():
            raise InputError(f"{out}: holds a sweep of another spec; choose another --out")
    trials_dir.mkdir(parents=True, exist_ok=True)
    write_json_atomic(spec_file, spec.to_json())
    started = time.perf_counter()
    settings = spec.settings()
    done: dict[str, dict[str, Any]] = {}
    jobs: list[tuple[int, dict[str, Any]]] = []
    names: list[str] = []
    spec_data = asdict(spec)  # plain data for the workers: every field as it is
    for i, setting in enumerate(settings):
        for seed in spec.seeds:
            name = trial_name(i, seed)
            file = trials_dir / f"{name}.json"
            if resume and file.exists():
                earlier_trial = _read_trial(file)
                if earlier_trial is not None and earlier_trial.get("name") == name:
                    done[name] = earlier_trial
                    continue  # else a torn or foreign file: run the trial again
            payload = {"spec": spec_data, "setting_index": i, "setting": setting, "config": spec.config(setting, seed)}
            jobs.append((len(jobs), payload))
            names.append(name)
    if done:
        log(f"{len(done)} trial(s) finished earlier, read back from {trials_dir}")
    submitted = time.time()

    def finished(k: int, trial: dict[str, Any]) -> None:
        trial["queued_seconds"] = trial["started_at"] - submitted
        write_json_atomic(trials_dir / f"{names[k]}.json", trial)
        done[names[k]] = trial
        log(
            f"{names[k]} {_describe(trial['setting'])}: success {trial['success_rate']:.0%} "
            f"({trial['seconds']:.0f} s; {len(done)} of {len(settings) * len(spec.seeds)})"
        )

    run_jobs(run_trial, jobs, on_done=finished, runner=runner)
    trials = [done[trial_name(i, s)] for i in range(len(settings)) for s in spec.seeds]
    return results_of(
        "sweep",
        started,
        backend={"backend": runner.backend, "workers": runner.workers, "address": runner.address},
        spec=spec.to_json(),
        resumed_trials=len(trials) - len(jobs),
        summary=sweep_summary(settings, trials),
        trials=trials,
    )


TRIAL_KEYS = frozenset({"name", "setting_index", "setting", "seed", "sets", "success_rate", "train_seconds"})


def _read_trial(file: Path) -> dict[str, Any] | None:
    """A finished trial's file, or None when it is not one (torn by a kill, or not a trial)."""
    try:
        data = json.loads(file.read_text("utf-8"))
    except (ValueError, OSError):
        return None
    return data if isinstance(data, dict) and set(data) >= TRIAL_KEYS else None


def _describe(setting: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in setting.items())


T_975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131)
"""Student's t at 0.975 for 1 to 15 degrees of freedom (1.96 beyond): the 95% interval of a mean over seeds."""


def mean_ci(values: list[float | None]) -> dict[str, float | int | None]:
    """Mean and the half-width of its 95% confidence interval over the values that are there."""
    known = [float(v) for v in values if v is not None]
    if not known:
        return {"mean": None, "ci95": None, "n": 0}
    mean = float(np.mean(known))
    if len(known) < 2:
        return {"mean": mean, "ci95": None, "n": 1}
    t = T_975[len(known) - 2] if len(known) - 1 <= len(T_975) else 1.96
    return {"mean": mean, "ci95": t * float(np.std(known, ddof=1)) / math.sqrt(len(known)), "n": len(known)}


def sweep_summary(settings: list[dict[str, Any]], trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per setting: mean and 95% interval over seeds of success, steps/optimal and training time."""
    rows = []
    for i, setting in enumerate(settings):
        mine = [t for t in trials if t["setting_index"] == i]
        sets = list(mine[0]["sets"]) if mine else []
        rows.append(
            {
                "setting": setting,
                "seeds": [t["seed"] for t in mine],
                "sets": {name: mean_ci([t["sets"][name]["success_rate"] for t in mine]) for name in sets},
                **{
                    key: mean_ci([t[key] for t in mine])
                    for key in ("success_rate", "mean_optimal_ratio", "train_seconds")
                },
            }
        )
    return rows
