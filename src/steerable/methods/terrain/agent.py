"""The terrain agent (docs/protocol.md, Terrain): it sees the map (which kind lies where, each cell's colour),
where it stands and the cost each of its steps was observed to take, and learns what each kind of ground costs.

It never reads the world: this module and what it imports know no world (`tests/test_terrain.py` checks the
imports, and that a world changed after training changes nothing until the observed costs differ).

What is learned is a cost model, estimated from the steps' observed costs (each divided by the move's length:
one observation of the cost of the cell entered):

- `KindCosts`: a table, each kind's mean observed cost, with its spread;
- `ShadeCosts` (`steerable.methods.terrain.shade`): a small network from a cell's colour to its cost, for maps
  whose kinds vary in shade cell by cell, where a table of colours cannot say what a shade it never stepped
  on costs.

`TerrainExplorer` chooses where to walk so as to learn what matters: the nearest cell of a kind whose
estimate is not yet precise enough (a kind it has not tried may be cheap; one it knows well needs no more
steps). It stops when every kind it can reach is known to ``precision`` (the standard error of the mean over
the mean), or at its step budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Pos, move_cost, moves_of
from steerable.maps.terrain import TerrainMap
from steerable.methods.terrain.effects import KindEffectsLearner, shifted
from steerable.planning.reach import path_to_nearest


class CostModel(Protocol):
    """A learned cost model: what a terrain run plans with."""

    def observe(self, terrain: TerrainMap, cell: Pos, unit_cost: float) -> None:
        """One step into ``cell`` was observed to cost ``unit_cost`` per unit of move length."""
        ...

    def wanted(self, terrain: TerrainMap) -> list[np.ndarray]:
        """The cells worth stepping on to learn more, most wanted first: (height, width) bool masks, the
        explorer going for the first it can reach (none: nothing left to learn)."""
        ...

    def finish(self, terrain: TerrainMap) -> None:
        """The walk is over: fit what is fitted from all the observations at once."""
        ...

    def cost_grid(self, terrain: TerrainMap) -> np.ndarray:
        """(height, width) float64: the learned cost of entering each cell, inf on walls."""
        ...

    def unknown(self, terrain: TerrainMap) -> list[str]:
        """The kinds of ``terrain`` it can say nothing of (a table: those it never stepped on)."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """What a run's ``costs.json`` keeps of it."""
        ...


@dataclass
class KindStats:
    """Running mean and spread of one kind's observed costs (Welford's)."""

    n: int = 0
    mean: float = 0.0
    m2: float = 0.0

    def add(self, value: float) -> None:
        self.n += 1
        delta = value - self.mean
        self.mean += delta / self.n
        self.m2 += delta * (value - self.mean)

    @property
    def std(self) -> float:
        return math.sqrt(self.m2 / (self.n - 1)) if self.n > 1 else math.inf

    def needs(self, precision: float, least: int) -> int:
        """How many observations this kind needs for its mean's standard error to be ``precision`` of the mean
        (at least ``least``)."""
        if self.n < max(least, 2):
            return max(least, 2)
        spread = self.std / self.mean if self.mean > 0 else math.inf
        return max(least, math.ceil((spread / precision) ** 2)) if math.isfinite(spread) else self.n + 1


@dataclass
class KindCosts:
    """Each kind's cost, learned as the mean of its observed costs."""

    precision: float = 0.005
    """The standard error of a kind's mean over its mean at which exploring it stops."""
    least: int = 8
    """The fewest observations of a kind before its spread is trusted."""
    stats: dict[str, KindStats] = field(default_factory=dict)

    def observe(self, terrain: TerrainMap, cell: Pos, unit_cost: float) -> None:
        self.stats.setdefault(terrain.label_at(cell), KindStats()).add(unit_cost)

    def wanted(self, terrain: TerrainMap) -> list[np.ndarray]:
        """First the kinds stepped on fewer than ``least`` times (every kind gets a first estimate before any
        is refined, so a short budget still learns them all), then those short of ``precision``."""
        counts = [self.stats[label].n if label in self.stats else 0 for label in terrain.labels]
        needed = [
            self.stats[label].needs(self.precision, self.least) if n else self.least
            for label, n in zip(terrain.labels, counts, strict=True)
        ]
        few = np.array([n < self.least for n in counts] + [False])
        short = np.array([n < need for n, need in zip(counts, needed, strict=True)] + [False])
        kinds = np.where(terrain.kinds >= 0, terrain.kinds, len(terrain.labels))
        return [mask[kinds] for mask in (few, short) if mask.any()]

    def finish(self, terrain: TerrainMap) -> None:
        return None  # each mean is kept up to date as it goes

    def learned(self, label: str) -> float | None:
        """The learned cost of kind ``label`` (None: never stepped on)."""
        found = self.stats.get(label)
        return found.mean if found is not None and found.n > 0 else None

    def cost_grid(self, terrain: TerrainMap) -> np.ndarray:
        """Each kind's learned cost; a kind never stepped on (its walk's budget ran out first) the dearest
        learned: planned round where it can be, entered where it must."""
        known = [c for label in terrain.labels if (c := self.learned(label)) is not None]
        guess = max(known, default=1.0)
        per_kind = np.array([self.learned(label) or guess for label in terrain.labels] + [math.inf])
        return per_kind[np.where(terrain.kinds >= 0, terrain.kinds, len(terrain.labels))]

    def unknown(self, terrain: TerrainMap) -> list[str]:
        """The kinds of ``terrain`` it never stepped on."""
        return [label for label in terrain.labels if self.learned(label) is None]

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": "table",
            "precision": self.precision,
            "least": self.least,
            "kinds": {
                label: {"cost": s.mean, "n": s.n, "std": s.std if s.n > 1 else None}
                for label, s in sorted(self.stats.items())
            },
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str) -> KindCosts:
        try:
            stats = {}
            for label, kind in data["kinds"].items():
                n, mean, std = int(kind["n"]), float(kind["cost"]), kind.get("std")
                m2 = (float(std) ** 2) * (n - 1) if std is not None else 0.0
                if n < 1 or not mean > 0:
                    raise ValueError(label)
                stats[str(label)] = KindStats(n, mean, m2)
            return cls(float(data["precision"]), int(data["least"]), stats)
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{source}: corrupt cost table") from None


@dataclass
class TerrainExplorer:
    """Walks where its cost model wants to learn: the nearest wanted cell (fewest moves), a wanted neighbour
    first; then, with ``effects`` (`steerable.methods.terrain.effects`), the moves that teach what ground does besides
    its cost. It never walks into a kind known to kill, and from slippery ground makes no move whose slip
    could enter one, unless no other way leads on; nor onto a trap (slippery ground from which every move
    could slip into one: a swamp bridge between two lakes) while anything it wants lies elsewhere. `act`
    returns None when nothing reachable is left to learn."""

    terrain: TerrainMap
    model: CostModel
    num_moves: int = 4
    effects: KindEffectsLearner | None = None
    _plan: list[int] = field(default_factory=list, repr=False)
    _wanted: list[np.ndarray] | None = field(default=None, repr=False)
    _moves_wanted: tuple[Any, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, repr=False
    )

    def __post_init__(self) -> None:
        self._moves = moves_of(self.num_moves)
        self._passable = np.ascontiguousarray(self.terrain.passable)

    def observe(self, position: Pos, action: int, landed: Pos, cost: float, *, ended: bool = False) -> None:
        """A step from ``position`` by ``action`` landed on ``landed`` at the observed ``cost`` (``ended``: the
        run ended there, not at a goal)."""
        dx, dy = self._moves[action]
        if landed != position:
            self.model.observe(self.terrain, landed, cost / move_cost(action))
            self._wanted = None
        if landed != (position[0] + dx, position[1] + dy) or ended:
            self._plan.clear()  # a bump or a slip: the plan was for where it meant to go; plan again
        if self.effects is not None:
            self.effects.observe(self.terrain, position, action, landed, cost, ended=ended)

    def restarted(self) -> None:
        """The run ended and the walk goes on from its start: forget the plan."""
        self._plan.clear()

    def act(self, position: Pos) -> int | None:
        if self._plan:
            return self._plan.pop(0)
        if self._wanted is None:
            self._wanted = self.model.wanted(self.terrain)
        safe, untrapped, careful, closed, moves_wanted = self._ways()
        action = None
        if untrapped is not None:  # by moves whose slips cannot kill, and round the traps
            if not untrapped[position[1], position[0]]:  # it stands in one: out of it, by care, to the rest
                untrapped = untrapped.copy()
                untrapped[position[1], position[0]] = True
            action = self._next(position, untrapped, careful, moves_wanted)
        if action is None:  # what it wants lies only in traps: in, carefully, all the same
            action = self._next(position, safe, careful, moves_wanted)
        if action is not None or careful is None:
            return action
        # nothing more within careful reach: across the risky moves, by the fewest, to the nearest firm cell
        # (one with a careful move) where something is still wanted, or, boxed in on slippery ground beside a
        # hazard (where a death put it back, say), to any firm cell; learning goes on from there by care
        firm = self._firm(safe, careful)
        wanted = np.zeros_like(firm)
        for mask in self._wanted or []:
            wanted |= mask
        if moves_wanted is not None:
            wanted |= moves_wanted > 0
        targets = firm & safe & wanted if firm[position[1], position[0]] else firm
        if self._go_to(position, targets, safe, closed):
            return self._plan.pop(0)
        return None

    def _untrapped(self, safe: np.ndarray, careful: np.ndarray) -> np.ndarray:
        """``safe`` less its traps: the cells left once those with no careful move into what is left are taken
        out, again until none is (the moves along a bridge lead only to more bridge)."""
        left = safe
        while True:
            firm = self._firm(left, careful)
            if np.array_equal(firm, left):
                return np.ascontiguousarray(left)
            left = firm

    def _firm(self, safe: np.ndarray, careful: np.ndarray) -> np.ndarray:
        """The cells with a careful move that enters a cell it may step on."""
        firm = np.zeros_like(safe)
        for move, (dx, dy) in enumerate(self._moves):
            firm |= shifted(safe, dx, dy) & ~((careful >> move) & 1).astype(bool)
        return firm & safe

    def _next(
        self, position: Pos, safe: np.ndarray, closed: np.ndarray | None, moves_wanted: np.ndarray | None
    ) -> int | None:
        x, y = position
        for wanted in self._wanted or []:
            wanted = wanted & safe
            for action, (dx, dy) in enumerate(self._moves):
                if self._opens(position, action, closed) and wanted[y + dy, x + dx]:
                    return action
            if self._go_to(position, wanted, safe, closed):
                return self._plan.pop(0)
        if moves_wanted is None:
            return None
        here = int(moves_wanted[y, x])
        if here:
            kind = self.terrain.kinds[y, x]
            options = [a for a in range(self.num_moves) if (here >> a) & 1]
            same = [a for a in options if self.terrain.kinds[y + self._moves[a][1], x + self._moves[a][0]] == kind]
            return (same or options)[0]
        if self._go_to(position, moves_wanted > 0, safe, closed):
            return self._plan.pop(0)
        return None

    def _opens(self, position: Pos, action: int, closed: np.ndarray | None) -> bool:
        if self.terrain.grid_map.step(position, action)[0] == position:
            return False
        return closed is None or not (int(closed[position[1], position[0]]) >> action) & 1

    def _go_to(self, position: Pos, wanted: np.ndarray, passable: np.ndarray, closed: np.ndarray | None) -> bool:
        """Plan the fewest moves to the nearest ``wanted`` cell over ``passable``, ``closed`` moves left out."""
        path = path_to_nearest(passable, position, wanted, moves=self.num_moves, closed=closed)
        if len(path) < 2:
            return False
        steps = np.diff(path, axis=0).tolist()
        self._plan = [self._moves.index((dx, dy)) for dx, dy in steps]
        return True

    def _ways(
        self,
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """Where it may step (no known hazard); those cells less the traps (`_untrapped`); the moves it leaves
        out walking with care (bits: those closed to it, and from slippery ground the moves whose slip could
        enter a known hazard); the moves closed to it (bits); and the moves wanted for what ground does (bits).
        Each solved again only when what it learned of the kinds changes. Without ``effects``: the map, None."""
        if self.effects is None:
            return self._passable, None, None, None, None
        key = self.effects.signature()
        if self._moves_wanted is None or self._moves_wanted[0] != key:
            hazards = self.effects.hazards(self.terrain)
            closed = np.zeros(self.terrain.kinds.shape, dtype=np.uint8)
            for move, shut in enumerate(self.effects.closed(self.terrain)):
                closed |= shut.astype(np.uint8) << move
            careful = closed | self.effects.risky_moves(self.terrain, self.num_moves)
            wanted = self.effects.wanted_moves(self.terrain, self.num_moves)
            safe = np.ascontiguousarray(self._passable & ~hazards)
            self._moves_wanted = (key, safe, self._untrapped(safe, careful), careful, closed, wanted)
        _, safe, untrapped, careful, closed, wanted = self._moves_wanted
        return safe, untrapped, careful, closed, wanted
