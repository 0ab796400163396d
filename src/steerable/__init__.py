"""steerable: train a path-planning agent once, then steer it through any waypoints you choose.

The public API is importable from here (``from steerable import train, evaluate, TrainConfig``); it loads its
modules on first use, so ``import steerable`` (which registers the envs with Gymnasium) stays light.
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType
from typing import TYPE_CHECKING, Any

from steerable.envs import register_envs
from steerable.version import __version__

_PUBLIC = {
    "TrainConfig": "steerable.config",
    "default_config": "steerable.config",
    "GridMap": "steerable.maps.grid_map",
    "default_map": "steerable.envs.registry",
    "train": "steerable.methods.paper.train",
    "TrainResult": "steerable.methods.paper.train",
    "Checkpointing": "steerable.methods.paper.checkpoint",
    "save_run": "steerable.methods.registry",
    "load_run": "steerable.methods.registry",
    "method": "steerable.methods.registry",
    "register": "steerable.methods.registry",
    "SteerableRun": "steerable.evaluation.steerable_run",
    "learn_subgoals": "steerable.subgoals.learn",
    "evaluate": "steerable.evaluation.protocol",
    "evaluate_keydoor": "steerable.evaluation.protocol",
    "Controller": "steerable.evaluation.controllers",
    "StepByStep": "steerable.evaluation.controllers",
    "steer_scenarios": "steerable.evaluation.steering",
    "steer_queries": "steerable.evaluation.steering",
    "SubgoalController": "steerable.methods.paper.controllers",
    "PolicyController": "steerable.methods.paper.controllers",
    "OracleController": "steerable.evaluation.controllers",
    "load_scenarios": "steerable.evaluation.scenarios",
    "load_keydoor_scenarios": "steerable.evaluation.scenarios",
    "generate_map": "steerable.maps.generate",
    "MapsConfig": "steerable.methods.maps.config",
    "train_maps": "steerable.methods.maps.train",
    "MapController": "steerable.evaluation.controllers",
    "TerrainConfig": "steerable.methods.terrain.config",
    "TerrainMap": "steerable.maps.terrain",
    "read_terrain": "steerable.maps.terrain",
    "World": "steerable.envs.world",
    "read_world": "steerable.envs.world",
    "train_terrain": "steerable.methods.terrain.train",
    "steer_terrain": "steerable.evaluation.steering",
    "WeightedController": "steerable.evaluation.controllers",
}
"""Each public name and the module that defines it."""

__all__ = [
    "Checkpointing",
    "Controller",
    "GridMap",
    "MapController",
    "MapsConfig",
    "OracleController",
    "PolicyController",
    "SteerableRun",
    "StepByStep",
    "SubgoalController",
    "TerrainConfig",
    "TerrainMap",
    "TrainConfig",
    "TrainResult",
    "WeightedController",
    "World",
    "__version__",
    "default_config",
    "default_map",
    "evaluate",
    "evaluate_keydoor",
    "generate_map",
    "learn_subgoals",
    "load_keydoor_scenarios",
    "load_run",
    "load_scenarios",
    "method",
    "read_terrain",
    "read_world",
    "register",
    "save_run",
    "steer_queries",
    "steer_scenarios",
    "steer_terrain",
    "train",
    "train_maps",
    "train_terrain",
]

if TYPE_CHECKING:
    from steerable.config import TrainConfig, default_config
    from steerable.envs.registry import default_map
    from steerable.evaluation.controllers import Controller, MapController, OracleController, StepByStep
    from steerable.evaluation.protocol import evaluate, evaluate_keydoor
    from steerable.evaluation.scenarios import load_keydoor_scenarios, load_scenarios
    from steerable.evaluation.steerable_run import SteerableRun
    from steerable.evaluation.steering import steer_queries, steer_scenarios
    from steerable.maps.generate import generate_map
    from steerable.maps.grid_map import GridMap
    from steerable.methods.maps.config import MapsConfig
    from steerable.methods.maps.train import train_maps
    from steerable.methods.paper.checkpoint import Checkpointing
    from steerable.methods.paper.controllers import PolicyController, SubgoalController
    from steerable.methods.paper.train import TrainResult, train
    from steerable.methods.registry import load_run, method, register, save_run
    from steerable.subgoals.learn import learn_subgoals


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(f"module 'steerable' has no attribute {name!r}")
    value = getattr(importlib.import_module(_PUBLIC[name]), name)
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))


class _RegisterAfterLoading:
    """Gymnasium's own loader, and `register_envs` once the package has run. (A loader and a finder need only
    their methods: importlib.abc's classes would import importlib.resources, 20 ms.)"""

    def __init__(self, loader: Any) -> None:
        self._loader = loader

    def create_module(self, spec: Any) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._loader.exec_module(module)
        register_envs()

    def __getattr__(self, name: str) -> Any:  # resources, source, file names: as Gymnasium's loader has them
        return getattr(self._loader, name)


class _GymnasiumWatch:
    """Finds nothing itself: when Gymnasium is first imported, it hands the other finders' spec back with a
    loader that registers the envs after the package has run. It then leaves ``sys.meta_path``."""

    def find_spec(self, name: str, path: Any = None, target: ModuleType | None = None) -> Any:
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = None
        for finder in list(sys.meta_path):  # as the import system asks them, in order
            find = getattr(finder, "find_spec", None)
            spec = find(name, path, target) if find is not None else None
            if spec is not None:
                break
        if spec is not None and spec.loader is not None:
            spec.loader = _RegisterAfterLoading(spec.loader)
        return spec


def _register_with_gymnasium() -> None:
    """Register the envs with Gymnasium: now if it is loaded, else the moment it is imported (`gym.make`
    needs it imported first, so either way the ids are there by then). Importing Gymnasium takes 40 ms that a
    command which steers on a map, and never makes an env, has no use for."""
    if "gymnasium" in sys.modules:
        register_envs()
    elif not any(isinstance(finder, _GymnasiumWatch) for finder in sys.meta_path):
        sys.meta_path.insert(0, _GymnasiumWatch())


_register_with_gymnasium()
