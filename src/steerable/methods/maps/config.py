"""The map-conditioned method's settings (`steerable train maps`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

from steerable.config import check_choices, settings_from_dict
from steerable.errors import InputError


@dataclass(frozen=True)
class MapsConfig:
    """Everything `steerable.methods.maps.train.train_maps` needs: the map-conditioned method (`steerable train maps`),
    trained on a stream of generated maps and steered on any map."""

    episodes: int = 1500
    """Training maps, one exploration walk each."""
    min_side: int = 7
    """Training maps are squares of a side drawn from ``min_side..max_side``."""
    max_side: int = 12
    """The largest side of a training map."""
    families: tuple[str, ...] = ("rooms", "maze", "maze-loops", "obstacles")
    """Map families the training maps take in turn (`steerable.maps.generate.FAMILIES`)."""
    walk_factor: float = 2.0
    """Exploration steps per free cell of the map."""
    explore_epsilon: float = 0.1
    """Share of the explorer's moves drawn at random instead of by novelty."""
    network: Literal["planner", "patch"] = "planner"
    """``planner`` (`MapsSubgoalNet`: value iteration over a learned move model, ours) or ``patch`` (`PatchNet`:
    an MLP on the local wall patch and the goal offset)."""
    loss: Literal["td", "sil"] = "td"
    """``td`` (Bellman backups on D_s's transitions: ours) or ``sil`` (the paper's loss on hindsight returns)."""
    shaping: bool = False
    """``sil``: the paper's reward shaping, a penalty of one for every step a hindsight return took beyond the
    BFS shortest path on the training map (``td`` needs none, and no BFS enters its training)."""
    bidirectional: bool = True
    """Add the reverse of every move (from the inverse module) to D_s."""
    move_supervision: float = 1.0
    """``planner`` with ``td``: weight of the move model's own loss, on what each move of D_s did (left its cell
    or bumped; binary cross-entropy). 0 learns the move model from the Bellman error alone."""
    move_gradient: Literal["straight_through", "sigmoid"] = "straight_through"
    """``planner``: the move model's gradient, ``straight_through`` (linear in the logits: ours) or ``sigmoid``."""
    hidden: int = 16
    """Channels of the move model's convolutions."""
    learning_rate: float = 1e-2
    """Adam step size of the sub-goal network."""
    updates_per_episode: int = 4
    """Sub-goal network updates after each training map's walk."""
    batch_maps: int = 16
    """(map, sub-goal) pairs per update; each plans once and learns from ``batch_transitions`` of its D_s."""
    batch_transitions: int = 128
    """Samples of D_s per map of a batch."""
    buffer_maps: int = 200
    """D_s keeps the samples of this many recent maps."""
    subgoals_per_step: int = 4
    """``sil``: hindsight sub-goals edited per step of a walk (the "future" strategy)."""
    inverse_hidden: int = 32
    """Width of the inverse module."""
    inverse_updates: int = 4
    """Inverse module updates after each training map's walk."""
    moves: int = 4
    """4 (the paper's) or 8, the Moving AI benchmark's: diagonals cost sqrt 2 and may not cut a corner (the
    ``planner`` network with the ``td`` loss only)."""
    seed: int = 0
    """Seeds torch, the numpy generator and the training maps (`steerable.seeding`)."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> MapsConfig:
        """Refuse, in one line, any setting out of range or any two that do not go together; the config itself
        when all is well. Called on construction, as `TrainConfig.validate`."""
        from steerable.maps.generate import FAMILIES, MAX_SIDE, MIN_SIDE

        check_choices(self)
        if not MIN_SIDE <= self.min_side <= self.max_side <= MAX_SIDE:
            raise InputError(f"training map sides are {MIN_SIDE} <= min_side <= max_side <= {MAX_SIDE}")
        unknown = [f for f in self.families if f not in FAMILIES]
        if unknown or not self.families:
            raise InputError(f"families are some of {', '.join(FAMILIES)}, got {list(self.families)}")
        positive = ("episodes", "batch_maps", "batch_transitions", "buffer_maps", "hidden")
        for name in (*positive, "subgoals_per_step", "inverse_hidden", "updates_per_episode"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be 1 or more, got {getattr(self, name)}")
        if self.moves not in (4, 8) or isinstance(self.moves, bool):
            raise InputError(f"moves are 4 or 8, got {self.moves}")
        if self.moves == 8 and (self.network != "planner" or self.loss != "td"):
            raise InputError("8 moves are learned by the planner network with the td loss")
        if self.inverse_updates < 0 or self.seed < 0:
            raise InputError(f"inverse_updates and seed must be 0 or more, got {self.inverse_updates}, {self.seed}")
        for name, low, high in (("walk_factor", 0.0, 100.0), ("learning_rate", 0.0, 1.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and low < value <= high):
                raise InputError(f"{name} must be above {low} and at most {high}, got {value}")
        if not (math.isfinite(self.explore_epsilon) and 0.0 <= self.explore_epsilon <= 1.0):
            raise InputError(f"explore_epsilon is a share from 0 to 1, got {self.explore_epsilon}")
        return self

    def to_dict(self) -> dict[str, Any]:
        """Every setting by name, as a config file and a run's config.json hold them."""
        data = dataclasses.asdict(self)
        data["families"] = list(self.families)
        return data


def maps_config_from_dict(data: dict[str, Any], *, source: str = "config") -> MapsConfig:
    """A `MapsConfig` from a dict (``task`` may be given, as ``maps``), refusing unknown keys, wrong types and
    values out of range with one line."""
    if isinstance(data, dict) and data.get("task", "maps") != "maps":
        raise InputError(f"{source}: a config for task {data['task']!r}, but training maps")
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k != "task"}
    values = settings_from_dict(MapsConfig, data, source=source, command="steerable train maps")
    try:
        return MapsConfig(**values)
    except InputError as err:
        raise InputError(f"{source}: {err}") from None
