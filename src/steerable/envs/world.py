"""Worlds: what each kind of ground does (docs/protocol.md, Worlds). A world is the environment's truth: the
terrain env (`steerable.envs.terrain`) and the measurements of a run read it; nothing an agent decides with
does (`tests/methods/test_terrain.py` proves it of the terrain agent).

A world file is JSON::

    {"terrain": {".": {"cost": 1.0}, "S": {"cost": 3.2}, "W": {"cost": 6.0}},
     "noise": 0.15,
     "colours": {"#3a7d2c": "F"},
     "costs": "costs.npy"}

- ``terrain``: each kind's ``cost``, a positive number (below 1 allowed): a move costs its length (1, or sqrt 2
  for a diagonal) times the cost of the cell it enters; and what else it does (`steerable.planning.effects`
  has the rule): ``"slip": p`` (0 <= p < 1: a move made from it goes to one of the two moves at right angles
  instead, p / 2 each), ``"hazard": true`` (entering it ends the run, a failure), ``"one_way": "N"|"E"|"S"|"W"``
  (it is entered only by the straight move that way; any other is a bump);
- ``noise`` (default 0): the cost a step is observed to take is its cost times a factor uniform in
  [1 - noise, 1 + noise], 0 <= noise < 1;
- ``colours`` (PNG maps): each colour's kind, a letter ``terrain`` names;
- ``costs``: a per-cell cost grid (``.npy``, (height, width), beside the world file or a path from it), for a
  world whose costs vary cell by cell; it replaces ``terrain`` and ``colours``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from steerable.errors import InputError
from steerable.files import read_text_file
from steerable.maps.terrain import TerrainMap, is_colour_label, read_cost_array
from steerable.planning.effects import ONE_WAY, Effects

WORLD_KEYS = ("terrain", "noise", "colours", "costs")
KIND_KEYS = ("cost", "slip", "hazard", "one_way")


@dataclass(frozen=True)
class KindEffects:
    """What a kind of ground does besides its cost (`steerable.planning.effects`)."""

    slip: float = 0.0
    hazard: bool = False
    one_way: str | None = None
    """``N``, ``E``, ``S`` or ``W``: the only way it is entered."""

    def to_dict(self) -> dict[str, Any]:
        return {"slip": self.slip, "hazard": self.hazard, "one_way": self.one_way}


@dataclass(frozen=True)
class World:
    """A world read from its file: each kind's cost, the observation noise, and for PNG maps the colours' kinds
    or a per-cell cost grid."""

    costs: dict[str, float]
    """Each kind letter's cost."""
    noise: float = 0.0
    colours: dict[str, str] = field(default_factory=dict)
    """``#rrggbb`` -> a letter of `costs`."""
    cost_grid: np.ndarray | None = None
    """(height, width) float64 per-cell costs, where the world gives them cell by cell."""
    source: str = "<world>"
    name: str = "world"
    """The file's stem: what tables and the web page call it."""
    effects: dict[str, KindEffects] = field(default_factory=dict)
    """The kinds that do more than cost (`KindEffects`), by letter; every other kind only costs."""

    @property
    def letters(self) -> tuple[str, ...]:
        """The kinds it names: how a map is read in it (`read_terrain`'s ``kinds``: ``S`` and ``G`` among them are
        kinds of ground, not the start and the goal)."""
        return tuple(self.costs)

    @property
    def has_effects(self) -> bool:
        """Whether any kind slips, kills or is one-way."""
        return bool(self.effects)

    def cell_effects(self, terrain: TerrainMap, moves: int = 4) -> Effects:
        """The truth of ``terrain`` in this world cell by cell: its costs (`cell_costs`) and each kind's slip,
        hazard and one-way direction."""
        costs = self.cell_costs(terrain)
        found = Effects.plain(costs, moves)
        if not self.effects:
            return found
        slip, hazard, one_way = found.slip.copy(), found.hazard.copy(), found.one_way.copy()
        for index, label in enumerate(terrain.labels):
            letter = self.colours.get(label) if is_colour_label(label) else label
            kind = self.effects.get(letter or "")
            if kind is None:
                continue
            cells = terrain.kinds == index
            slip[cells] = kind.slip
            hazard[cells] = kind.hazard
            one_way[cells] = ONE_WAY[kind.one_way] if kind.one_way else -1
        return Effects(costs, slip, hazard, one_way, moves)

    def cell_costs(self, terrain: TerrainMap) -> np.ndarray:
        """The true cost of entering each cell of ``terrain`` (height, width) float64, inf on walls. A kind the
        world does not name is one `InputError` line naming it and its first cell."""
        passable = terrain.passable
        if self.cost_grid is not None:
            if self.cost_grid.shape != passable.shape:
                raise InputError(
                    f"{self.source}: its cost grid is {self.cost_grid.shape[1]} x {self.cost_grid.shape[0]}, "
                    f"the map {terrain.source} is {terrain.width} x {terrain.height}"
                )
            bad = np.argwhere(passable & ~(np.isfinite(self.cost_grid) & (self.cost_grid > 0)))
            if len(bad):
                y, x = bad[0]
                raise InputError(f"{self.source}: the cost at [{x}, {y}] is {self.cost_grid[y, x]}, not positive")
            return np.where(passable, self.cost_grid, np.inf)
        per_kind = np.empty(len(terrain.labels))
        for index, label in enumerate(terrain.labels):
            letter = self.colours.get(label) if is_colour_label(label) else label
            if letter is None or letter not in self.costs:
                x, y = terrain.first_cell(index)
                what = "colour" if is_colour_label(label) else "letter"
                raise InputError(
                    f"{terrain.source}: the {what} {label!r} (first at [{x}, {y}]) is not a kind the world "
                    f"{self.source} names"
                )
            per_kind[index] = self.costs[letter]
        return np.where(terrain.kinds >= 0, per_kind[np.maximum(terrain.kinds, 0)], np.inf)


COST_WORLDS = ("lakes", "roads")
"""The shipped worlds of costs alone (`steerable reproduce terrain`'s)."""
EFFECT_WORLDS = ("thaw",)
"""The shipped worlds whose kinds slip, kill or are one-way: ``thaw``, on a painted map, has lakes that
drown (``W``), slippery swamp round them (``S``) and rock ledges entered only moving south (``R``)."""
SHIPPED_WORLDS = COST_WORLDS + EFFECT_WORLDS
"""The worlds in ``steerable/data/worlds``, readable by name (`read_world`)."""


def shipped_world_path(name: str) -> Path:
    """The file of a shipped world (`SHIPPED_WORLDS`)."""
    from importlib import resources

    return Path(str(resources.files("steerable") / "data" / "worlds" / f"{name}.json"))


def read_world(path: str | Path) -> World:
    """Read and check a world file, or a shipped world by name (``lakes``, ``roads``, ``thaw``) where no such file is
    there; every error is one `InputError` line naming the file."""
    path = Path(path)
    if str(path) in SHIPPED_WORLDS and not path.exists():
        path = shipped_world_path(str(path))
    try:
        data = json.loads(read_text_file(path, "world file"))
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: not JSON ({err.msg}, line {err.lineno})") from None
    return world_of(data, source=path)


def world_of(data: Any, *, source: str | Path) -> World:
    """A world from its parsed JSON; ``source`` (its file) names it in errors and finds a ``costs`` grid."""
    source = Path(source)
    if not isinstance(data, dict):
        raise InputError(f"{source}: a world is a JSON object")
    unknown = sorted(set(data) - set(WORLD_KEYS))
    if unknown:
        raise InputError(f"{source}: unknown key {unknown[0]!r}; a world has {', '.join(WORLD_KEYS)}")
    if "terrain" not in data and "costs" not in data:
        raise InputError(f"{source}: a world names its kinds' costs (terrain) or a cost grid (costs)")
    costs: dict[str, float] = {}
    terrain = data.get("terrain", {})
    if not isinstance(terrain, dict):
        raise InputError(f'{source}: terrain maps each kind\'s letter to {{"cost": C}}')
    effects: dict[str, KindEffects] = {}
    for letter, kind in terrain.items():
        if len(letter) != 1 or not (33 <= ord(letter) < 127) or letter in "@OT#":
            raise InputError(f"{source}: terrain key {letter!r} is not one letter of ground (walls are @ O T #)")
        cost = kind.get("cost") if isinstance(kind, dict) else None
        if isinstance(kind, dict) and set(kind) - set(KIND_KEYS):
            extra = sorted(set(kind) - set(KIND_KEYS))[0]
            raise InputError(f"{source}: terrain {letter!r} has {extra!r}; a kind has {', '.join(KIND_KEYS)}")
        if isinstance(cost, bool) or not isinstance(cost, (int, float)) or not (0 < cost < float("inf")):
            raise InputError(f"{source}: terrain {letter!r} needs a cost above 0, got {cost!r}")
        costs[letter] = float(cost)
        kind_effects = _kind_effects(kind, letter, source)
        if kind_effects != KindEffects():
            effects[letter] = kind_effects
    noise = data.get("noise", 0.0)
    if isinstance(noise, bool) or not isinstance(noise, (int, float)) or not 0 <= noise < 1:
        raise InputError(f"{source}: noise is a number from 0 up to (not including) 1, got {noise!r}")
    colours = data.get("colours", {})
    if not isinstance(colours, dict):
        raise InputError(f'{source}: colours maps "#rrggbb" to a kind\'s letter')
    checked: dict[str, str] = {}
    for colour, letter in colours.items():
        label = str(colour).lower()
        if not is_colour_label(label) or any(c not in "0123456789abcdef" for c in label[1:]):
            raise InputError(f"{source}: colour {colour!r} is not #rrggbb")
        if letter not in costs:
            raise InputError(f"{source}: colour {colour} is kind {letter!r}, which terrain does not name")
        checked[label] = letter
    grid = _read_cost_grid(data["costs"], source) if "costs" in data else None
    if grid is not None and effects:
        raise InputError(f"{source}: a world with a cost grid (costs) has no kinds to give slip, hazard or one_way")
    return World(costs, float(noise), checked, grid, str(source), source.stem, effects)


def _kind_effects(kind: dict[str, Any], letter: str, source: Path) -> KindEffects:
    slip = kind.get("slip", 0.0)
    if isinstance(slip, bool) or not isinstance(slip, (int, float)) or not 0 <= slip < 1:
        raise InputError(f"{source}: terrain {letter!r} slip is a chance from 0 up to (not including) 1, got {slip!r}")
    hazard = kind.get("hazard", False)
    if not isinstance(hazard, bool):
        raise InputError(f"{source}: terrain {letter!r} hazard is true or false, got {hazard!r}")
    one_way = kind.get("one_way")
    if one_way is not None and one_way not in ONE_WAY:
        raise InputError(f"{source}: terrain {letter!r} one_way is one of N, E, S, W, got {one_way!r}")
    return KindEffects(float(slip), hazard, one_way)


def _read_cost_grid(name: Any, source: Path) -> np.ndarray:
    if not isinstance(name, str) or not name.endswith(".npy"):
        raise InputError(f"{source}: costs names a .npy file of per-cell costs, got {name!r}")
    path = source.parent / name
    if not path.is_file():
        raise InputError(f"{path}: no such cost grid (named by {source})")
    return read_cost_array(path)
