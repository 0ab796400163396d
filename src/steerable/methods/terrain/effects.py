"""What ground does besides its cost, learned from the agent's own steps (docs/protocol.md, Effects): each kind's
slip chance, whether it is a hazard, and the one way it is entered, if only one.

It sees what the terrain agent sees (`steerable.methods.terrain.agent`): the map (which kind lies where), where it
stood, the move it chose, where it landed, what the step was observed to cost, and whether the run ended.
It never reads the world. From a step it tells (the rule of `steerable.planning.effects`):

- landed where the move points: no slip; the kind entered was entered that way;
- stayed at no cost: a bump, no slip; where the map says the cell is open, the kind refused that way;
- anywhere else (beside, or stayed at a cost): a slip of the kind stood on;
- the run ended on the cell entered, not the goal: that kind is a hazard.

Each kind's slip chance is its slips over its moves. A kind is one-way where a straight move refused it and
one straight way entered it; a refused way that no other explains is kept as a closed move of the cells beside
it (`Effects.closed`). `wanted` asks for what is still unknown: moves from each kind until its slip chance's
standard error is below ``slip_error`` (at least ``least`` of them), and an entry into each kind each straight
way, where it can be tried.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import MOVES_8, Pos
from steerable.maps.terrain import TerrainMap
from steerable.planning.effects import ONE_WAY, PERPENDICULAR, Effects

DIRECTIONS = {move: letter for letter, move in ONE_WAY.items()}


@dataclass
class KindSteps:
    """What one kind's steps showed."""

    moves: int = 0
    """Moves made from a cell of the kind (each one draw of its slip)."""
    slips: int = 0
    deaths: int = 0
    """Entries that ended the run."""
    entered: list[int] = field(default_factory=lambda: [0] * 8)
    """Entries by each move (`MOVES_8` index)."""
    refused: list[int] = field(default_factory=lambda: [0] * 8)
    """Moves into it that bumped where the map says it is open."""

    @property
    def slip(self) -> float:
        return self.slips / self.moves if self.moves else 0.0

    @property
    def hazard(self) -> bool:
        return self.deaths > 0

    @property
    def one_way(self) -> str | None:
        """The one straight way it is entered, where another was refused."""
        ways = [m for m in range(4) if self.entered[m]]
        return DIRECTIONS[ways[0]] if any(self.refused) and len(ways) == 1 else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "slip": self.slip,
            "hazard": self.hazard,
            "one_way": self.one_way,
            "moves": self.moves,
            "slips": self.slips,
            "deaths": self.deaths,
            "entered": list(self.entered),
            "refused": list(self.refused),
        }


@dataclass
class KindEffectsLearner:
    """Each kind's effects, tallied step by step (`KindSteps`), and what is still worth a step to learn."""

    slip_error: float = 0.03
    """A kind's moves are wanted until the standard error of its slip chance is below this."""
    least: int = 30
    """The fewest moves from a kind before its slip chance is trusted."""
    kinds: dict[str, KindSteps] = field(default_factory=dict)
    _closed: tuple[Any, np.ndarray] | None = field(default=None, repr=False)

    def observe(
        self, terrain: TerrainMap, position: Pos, action: int, landed: Pos, cost: float, *, ended: bool
    ) -> bool:
        """One step (``ended``: the run ended on ``landed``, not at a goal); whether it was a slip."""
        x, y = position
        dx, dy = MOVES_8[action]
        aimed = (x + dx, y + dy)
        here = self._kind(terrain, position)
        here.moves += 1
        if landed == aimed:
            slipped = False
            self._kind(terrain, landed).entered[action] += 1
        elif landed == position and cost == 0.0:
            slipped = False
            if terrain.grid_map.step(position, action)[0] != position:  # the map says open: the kind refused
                self._kind(terrain, aimed).refused[action] += 1
        else:
            slipped = True
            if landed != position:
                self._kind(terrain, landed).entered[MOVES_8.index((landed[0] - x, landed[1] - y))] += 1
        here.slips += slipped
        if ended:
            self._kind(terrain, landed).deaths += 1
        return slipped

    def signature(self) -> tuple[Any, ...]:
        """What `wanted_moves`, `hazards`, `slips` (whether above 0) and `closed` depend on, changing when they
        may: an explorer recomputes them only then."""
        return tuple(
            (
                label,
                self._needs_moves(label),
                s.hazard,
                s.slips > 0,
                tuple(bool(v) for v in s.entered[:4]),
                tuple(bool(v) for v in s.refused),
            )
            for label, s in sorted(self.kinds.items())
        )

    def _kind(self, terrain: TerrainMap, cell: Pos) -> KindSteps:
        return self.kinds.setdefault(terrain.label_at(cell), KindSteps())

    def hazards(self, terrain: TerrainMap) -> np.ndarray:
        """(height, width) bool: the cells of kinds known to kill."""
        return self._per_kind(terrain, lambda k: k.hazard, False).astype(bool)

    def slips(self, terrain: TerrainMap) -> np.ndarray:
        """(height, width) float64: each cell's learned slip chance (0 where its kind was never moved from)."""
        return self._per_kind(terrain, lambda k: k.slip, 0.0)

    def _per_kind(self, terrain: TerrainMap, of: Any, default: Any) -> np.ndarray:
        values = np.array(
            [of(self.kinds[label]) if label in self.kinds else default for label in terrain.labels] + [default]
        )
        return _by_cell(terrain, values)

    def closed(self, terrain: TerrainMap) -> np.ndarray:
        """(8, height, width) bool: the moves from each cell into a kind that refused them and is not known to
        be one-way (`Effects.closed`), and every move but its way into a kind known one-way."""
        key = (terrain.labels, terrain.kinds.shape, id(terrain.kinds), self.signature())
        if self._closed is not None and self._closed[0] == key:
            return self._closed[1]
        height, width = terrain.kinds.shape
        closed = np.zeros((8, height, width), dtype=bool)
        for label, steps in self.kinds.items():
            if not any(steps.refused) or label not in terrain.labels:
                continue
            way = steps.one_way
            cells = terrain.kinds == terrain.labels.index(label)
            for move, (dx, dy) in enumerate(MOVES_8):
                if way is not None and move == ONE_WAY[way]:
                    continue
                if way is None and not (steps.refused[move] and not steps.entered[move]):
                    continue
                # a move from (x, y) enters (x + dx, y + dy): the cells moved from are the kind's, shifted back
                source = np.zeros_like(cells)
                ys, xs = np.nonzero(cells)
                sx, sy = xs - dx, ys - dy
                keep = (sx >= 0) & (sy >= 0) & (sx < width) & (sy < height)
                source[sy[keep], sx[keep]] = True
                closed[move] |= source
        self._closed = (key, closed)
        return closed

    def effects(self, terrain: TerrainMap, costs: np.ndarray, moves: int) -> Effects:
        """The learned `Effects` of ``terrain`` over the learned ``costs`` (a kind never stepped on: no slip, no
        hazard, two-way; a planner over it learns otherwise when it gets there)."""
        one_way = self._per_kind(terrain, lambda k: ONE_WAY[k.one_way] if k.one_way else -1, -1).astype(np.int8)
        closed = self.closed(terrain)
        return Effects(
            np.asarray(costs, dtype=np.float64),
            self.slips(terrain),
            self.hazards(terrain),
            one_way,
            moves,
            closed if closed.any() else None,
        )

    def risky_moves(self, terrain: TerrainMap, moves: int) -> np.ndarray:
        """(height, width) uint8, bit m set: move m from that cell can slip into a known hazard (the cell is
        known to slip, and a move at right angles to m enters a hazard)."""
        hazards = self.hazards(terrain)
        slips = self.slips(terrain) > 0
        bits = np.zeros(terrain.kinds.shape, dtype=np.uint8)
        for move in range(moves):
            risky = np.zeros_like(hazards)
            for side in PERPENDICULAR[move]:
                sx, sy = MOVES_8[side]
                risky |= shifted(hazards, sx, sy)
            bits |= (risky & slips).astype(np.uint8) << move
        return bits

    def wanted_moves(self, terrain: TerrainMap, moves: int) -> np.ndarray:
        """(height, width) uint8, bit m set: move m from that cell would teach something (`MOVES_8` index):
        any open move from a kind whose slip chance is not yet known well enough, and a straight move into a
        kind not yet entered, nor refused, that way. Moves into known hazards, and from a slippery cell moves
        whose slip could enter one, are left out."""
        height, width = terrain.kinds.shape
        passable = terrain.passable
        hazards = self.hazards(terrain)
        risky_bits = self.risky_moves(terrain, moves)
        closed = self.closed(terrain)
        short = np.array([self._needs_moves(label) for label in terrain.labels] + [False])
        from_short = _by_cell(terrain, short)
        wanted = np.zeros((height, width), dtype=np.uint8)
        for move in range(moves):
            dx, dy = MOVES_8[move]
            target_ok = shifted(passable & ~hazards, dx, dy) & passable & ~closed[move]
            if dx and dy:
                target_ok &= shifted(passable, dx, 0) & shifted(passable, 0, dy)
            risky = ((risky_bits >> move) & 1).astype(bool)
            want = from_short.copy()
            if move < 4:
                untried = np.array([self._untried(label, move) for label in terrain.labels] + [False])
                want |= shifted(_by_cell(terrain, untried), dx, dy)
            wanted |= ((want & target_ok & ~risky & ~hazards).astype(np.uint8)) << move
        return wanted

    def _needs_moves(self, label: str) -> bool:
        steps = self.kinds.get(label)
        if steps is None or steps.hazard:
            return steps is None
        if steps.moves < self.least:
            return True
        p = steps.slip
        return math.sqrt(max(p * (1 - p), 1.0 / steps.moves) / steps.moves) > self.slip_error

    def _untried(self, label: str, move: int) -> bool:
        steps = self.kinds.get(label)
        if steps is None:
            return True
        return not steps.hazard and not steps.entered[move] and not steps.refused[move]

    def table(self) -> dict[str, dict[str, Any]]:
        """Each kind's learned slip, hazard and one-way direction, with the counts behind them."""
        return {label: steps.to_dict() for label, steps in sorted(self.kinds.items())}

    def to_dict(self) -> dict[str, Any]:
        return {"slip_error": self.slip_error, "least": self.least, "kinds": self.table()}

    @classmethod
    def from_dict(cls, data: Any, *, source: str) -> KindEffectsLearner:
        try:
            kinds = {}
            for label, kind in data["kinds"].items():
                entered, refused = [int(v) for v in kind["entered"]], [int(v) for v in kind["refused"]]
                if len(entered) != 8 or len(refused) != 8:
                    raise ValueError(label)
                kinds[str(label)] = KindSteps(
                    int(kind["moves"]), int(kind["slips"]), int(kind["deaths"]), entered, refused
                )
            return cls(float(data["slip_error"]), int(data["least"]), kinds)
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{source}: corrupt effects table") from None


def _by_cell(terrain: TerrainMap, per_kind: np.ndarray) -> np.ndarray:
    """Each cell's value of its kind, from ``per_kind`` (one a kind, then one for walls)."""
    return per_kind[np.where(terrain.kinds >= 0, terrain.kinds, len(terrain.labels))]


def shifted(mask: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """``out[y, x] = mask[y + dy, x + dx]`` (False off the map): for each cell, what its neighbour that way is."""
    height, width = mask.shape
    out = np.zeros_like(mask)
    ys = slice(max(0, -dy), min(height, height - dy))
    xs = slice(max(0, -dx), min(width, width - dx))
    out[ys, xs] = mask[max(0, dy) : min(height, height + dy), max(0, dx) : min(width, width + dx)]
    return out
