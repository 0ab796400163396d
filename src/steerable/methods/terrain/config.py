"""The terrain method's settings (`steerable train terrain`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, Literal

from steerable.config import check_choices
from steerable.errors import InputError


@dataclass(frozen=True)
class TerrainConfig:
    """Everything `steerable.methods.terrain.train.train_terrain` needs (`steerable train terrain`): learning what
    each kind of ground of a map costs from the agent's own steps (`steerable.methods.terrain.agent`)."""

    moves: int = 4
    """4, or 8 (diagonals: sqrt 2 times the cost of the cell entered, no corner cut)."""
    steps: int | None = None
    """The step budget; None: one step per free cell of the start's region (two with ``effects``)."""
    model: Literal["table", "shade"] = "table"
    """``table``: each kind's mean observed cost; ``shade``: a small network from a cell's colour to its cost
    (maps whose kinds vary in shade cell by cell)."""
    precision: float = 0.005
    """``table``: a kind is explored until its mean's standard error is this share of its mean."""
    least: int = 8
    """``table``: the fewest steps onto a kind before its spread is trusted."""
    seed: int = 0
    """Seeds the environment's noise (and the shade network) (`steerable.seeding`)."""
    effects: bool = True
    """Learn what ground does besides its cost too (`steerable.methods.terrain.effects`; model ``table`` only): each
    kind's slip chance, whether it kills, the one way it is entered; the step budget is then two steps per free
    cell. False: costs alone, the walk of a world known to have no effects (`reproduce terrain`'s)."""
    slip_error: float = 0.03
    """With ``effects``: a kind's moves are wanted until its slip chance's standard error is below this."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> TerrainConfig:
        """Refuse, in one line, a setting out of range; the config itself when all is well."""
        check_choices(self)
        if self.moves not in (4, 8) or isinstance(self.moves, bool):
            raise InputError(f"moves are 4 or 8, got {self.moves}")
        if self.steps is not None and self.steps < 1:
            raise InputError(f"steps must be 1 or more, got {self.steps}")
        if not (math.isfinite(self.precision) and 0.0 < self.precision < 1.0):
            raise InputError(f"precision is a share above 0 and below 1, got {self.precision}")
        if not (math.isfinite(self.slip_error) and 0.0 < self.slip_error < 1.0):
            raise InputError(f"slip_error is a chance above 0 and below 1, got {self.slip_error}")
        if self.least < 2 or self.seed < 0:
            raise InputError(f"least must be 2 or more and seed 0 or more, got {self.least}, {self.seed}")
        return self

    def to_dict(self) -> dict[str, Any]:
        """Every setting by name, as a run's config.json holds them."""
        return dataclasses.asdict(self)


def terrain_config_from_dict(data: dict[str, Any], *, source: str = "config") -> TerrainConfig:
    """A `TerrainConfig` from a dict, refusing unknown keys, wrong types and values out of range in one line."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: a config is an object of settings")
    known = {f.name for f in fields(TerrainConfig)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{source}: unknown setting {unknown[0]!r} (see `steerable train terrain --help`)")
    try:
        return TerrainConfig(**data)
    except (InputError, TypeError) as err:
        raise InputError(f"{source}: {err}") from None
