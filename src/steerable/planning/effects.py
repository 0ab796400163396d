"""Ground that pushes back (docs/protocol.md, Effects): slip, hazards and one-way cells, the outcomes of a move
over them, and the expected-cost-optimal policy to a goal (value iteration).

`Effects` says, cell by cell, what ground does. The terrain env samples its moves from the `Effects` of its
world (the truth: `steerable.envs.world.World.effects`); a terrain run plans over the `Effects` it learned
(`steerable.methods.terrain.effects`). This module knows neither a world nor a learner. The rule, for a move ``a`` made
from the cell ``c``:

- the move made is ``a`` with probability ``1 - slip[c]``, and each of the two moves at right angles to it
  (``(-dy, dx)`` and ``(dy, -dx)``: for a straight move the two sideways ones, for a diagonal the two other
  diagonals) with ``slip[c] / 2``;
- a move *opens* where the rule of a move lets it (`steerable.maps.moves`: the cell it reaches is on the map
  and passable, a diagonal cuts no corner), and a one-way cell is entered by exactly the straight move its
  direction names (a diagonal never enters a one-way cell);
- an open move lands there and costs its length (1, or sqrt 2) times the cost of the cell entered; a hazard
  entered ends the run there, a failure;
- the move chosen, closed, is a bump: the agent stays and pays nothing, as on every map;
- a slip into a closed move: the agent stays and pays a straight step's cost of the cell it stands on.

With no slip, no hazard and no one-way cell this is the cost rule of every map (`steerable.planning.weighted`).

`leg_policy` is the policy of least expected cost to a goal, over the cells the leg can need (an ellipse round the
least-cost path of the same costs with no effects, 1.2 times its cost, then 2 times; the whole map where that is not
enough), solved by `steerable.planning.value_iteration`. It keeps the cells from which the goal is reached with
certainty: no outcome of the actions kept there enters a hazard or leaves those cells. It then finds each one's
least expected cost by Gauss-Seidel sweeps of value iteration, in order of moves to the goal, starting from the
least cost with no effects, until no value moves by more than ``1e-8`` of itself in a sweep (every cost is positive,
so any start converges; where death is priced, ``1e-6`` or 300 sweeps, whichever comes first).
Where the start is not among them (no policy is sure to arrive), the cells that reach the goal at all are kept,
and entering a hazard costs ``DEATH_COST`` more: the policy then trades risk for cost, and its values are not
expected costs (`LegPolicy.sure` says which).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import MOVES_8, Pos, move_cost
from steerable.maps.moves import step_on
from steerable.planning.move_counts import MOVE_DX, MOVE_DY
from steerable.planning.value_iteration import DEAD, OUT, solve

ONE_WAY = {"N": 0, "S": 1, "W": 2, "E": 3}
"""A one-way direction's letter -> the straight move (`steerable.maps.grid_map.MOVES` index) that enters."""

PERPENDICULAR = np.array([[MOVES_8.index((-dy, dx)), MOVES_8.index((dy, -dx))] for dx, dy in MOVES_8], dtype=np.int64)
"""Each move's two moves at right angles (the slips), by `MOVES_8` index."""

DEATH_COST = 1e6
"""What entering a hazard adds where no policy is sure to arrive (`leg_policy`)."""


class Outcome(NamedTuple):
    """One outcome of a move: its probability, where it lands, what it costs, whether the agent stayed (a bump
    costs 0; a slip against a wall costs the cell stood on), and whether it entered a hazard."""

    prob: float
    landed: Pos
    cost: float
    stayed: bool
    hazard: bool


@dataclass(frozen=True)
class Effects:
    """What ground does, cell by cell (arrays (height, width)); `plain` has no effects."""

    costs: np.ndarray
    """float64: the cost of entering each cell; inf on walls (what is not finite is not passable)."""
    slip: np.ndarray
    """float64 in [0, 1): the chance that a move made from the cell goes sideways instead."""
    hazard: np.ndarray
    """bool: entering ends the run, a failure."""
    one_way: np.ndarray
    """int8: -1, or the straight move (`ONE_WAY`) that alone enters the cell."""
    moves: int = 4
    closed: np.ndarray | None = None
    """(8, height, width) bool: moves closed besides the rule (what a learner saw refused and cannot say
    why), by `MOVES_8` index and the cell moved from."""

    @classmethod
    def plain(cls, costs: np.ndarray, moves: int = 4) -> Effects:
        """``costs`` with no slip, no hazard and no one-way cell."""
        shape = np.shape(costs)
        return cls(
            np.asarray(costs, dtype=np.float64),
            np.zeros(shape),
            np.zeros(shape, dtype=bool),
            np.full(shape, -1, dtype=np.int8),
            moves,
        )

    def __post_init__(self) -> None:
        shapes = {np.shape(a) for a in (self.costs, self.slip, self.hazard, self.one_way)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 2:
            raise InputError(f"effects are arrays of one (height, width) shape, got {sorted(shapes)}")
        if self.moves not in (4, 8):
            raise InputError(f"moves are 4 or 8, got {self.moves}")

    @property
    def passable(self) -> np.ndarray:
        return np.isfinite(self.costs)

    @property
    def shape(self) -> tuple[int, int]:
        return self.costs.shape

    @cached_property
    def walls(self) -> np.ndarray:
        """(height, width) bool: the cells that are not passable (the effects' arrays are not changed once
        made, so this is read once)."""
        return ~np.isfinite(self.costs)

    def opens(self, pos: Pos, move: int) -> bool:
        """Whether ``move`` (a `MOVES_8` index) from ``pos`` enters the cell it points to: the rule of a move
        (`steerable.maps.moves.step_on`), then one-way cells and the moves closed besides (`_open_moves`
        answers the same for many cells at once; a rollout asks this every step)."""
        x, y = pos
        dx, dy = MOVES_8[move]
        nx, ny, _ = step_on.py_func(self.walls, x, y, dx, dy)
        if nx == x and ny == y:
            return False
        way = self.one_way[ny, nx]
        if way >= 0 and way != move:
            return False
        return self.closed is None or not self.closed[move, y, x]

    def made(self, pos: Pos, action: int, u: float) -> int:
        """The move made when ``action`` is chosen at ``pos`` and ``u`` is a uniform draw in [0, 1)."""
        slip = float(self.slip[pos[1], pos[0]])
        if u < 1.0 - slip:
            return action
        return int(PERPENDICULAR[action, 0 if u < 1.0 - slip / 2 else 1])

    def resolve(self, pos: Pos, move: int, *, chosen: bool) -> Outcome:
        """What ``move`` made from ``pos`` does (its probability left 1): ``chosen`` says whether it is the
        move the agent chose (closed: a bump at no cost) or a slip (closed: stays at the cell's cost)."""
        x, y = pos
        if self.opens(pos, move):
            dx, dy = MOVES_8[move]
            landed = (x + dx, y + dy)
            cost = move_cost(move) * float(self.costs[landed[1], landed[0]])
            return Outcome(1.0, landed, cost, False, bool(self.hazard[landed[1], landed[0]]))
        return Outcome(1.0, pos, 0.0 if chosen else float(self.costs[y, x]), True, False)

    def sample(self, pos: Pos, action: int, rng: np.random.Generator) -> tuple[Outcome, bool]:
        """What choosing ``action`` at ``pos`` does, a slip drawn from ``rng`` (only where the cell can slip,
        so that ground without slip draws nothing), and whether the move chosen was closed (a bump)."""
        move = self.made(pos, action, float(rng.random())) if self.slip[pos[1], pos[0]] > 0 else action
        out = self.resolve(pos, move, chosen=move == action)
        return out, out.stayed and move == action

    def outcomes(self, pos: Pos, action: int) -> list[Outcome]:
        """Every outcome of choosing ``action`` at ``pos``, with its probability (those of probability 0 left
        out)."""
        slip = float(self.slip[pos[1], pos[0]])
        found = [self.resolve(pos, action, chosen=True)._replace(prob=1.0 - slip)]
        if slip > 0:
            found += [self.resolve(pos, int(m), chosen=False)._replace(prob=slip / 2) for m in PERPENDICULAR[action]]
        return found


def _open_moves(effects: Effects, ys: np.ndarray, xs: np.ndarray, move: int) -> np.ndarray:
    """Whether ``move`` opens from each cell ``(xs, ys)``: `Effects.opens` over many cells at once, in numpy
    (``tests/planning/test_move_rule.py`` holds the two equal on every cell and move of random worlds)."""
    height, width = effects.shape
    dx, dy = MOVES_8[move]
    nx, ny = xs + dx, ys + dy
    inside = (nx >= 0) & (ny >= 0) & (nx < width) & (ny < height)
    cx, cy = np.clip(nx, 0, width - 1), np.clip(ny, 0, height - 1)
    passable = effects.passable
    opens = inside & passable[cy, cx]
    if dx and dy:
        opens &= passable[ys, np.clip(xs + dx, 0, width - 1)] & passable[np.clip(ys + dy, 0, height - 1), xs]
    way = effects.one_way[cy, cx]
    opens &= (way < 0) | (way == move)
    if effects.closed is not None:
        opens &= ~effects.closed[move, ys, xs]
    return opens


def closed_moves(effects: Effects) -> np.ndarray:
    """(height, width) uint8, bit m set where move m (of ``effects.moves``) does not open from that cell: what a
    path over the cells must leave out (`steerable.planning.reach.path_to_nearest`'s ``closed``)."""
    ys, xs = np.nonzero(effects.passable)
    bits = np.zeros(effects.shape, dtype=np.uint8)
    for move in range(effects.moves):
        shut = ~_open_moves(effects, ys, xs, move)
        bits[ys[shut], xs[shut]] |= np.uint8(1 << move)
    return bits


def walkable(effects: Effects, cells: list[Pos], closed: np.ndarray | None = None) -> bool:
    """Whether a walk with no slip goes through ``cells`` in order by moves that open, entering no hazard (a
    one-way cell only its way): what a scenario drawn on a world with ledges must allow. ``closed``: the
    `closed_moves` of ``effects``, where the caller has them already."""
    from steerable.planning.reach import path_to_nearest

    closed = closed_moves(effects) if closed is None else closed
    safe = effects.passable & ~effects.hazard
    for here, there in itertools.pairwise(cells):
        if here == there:
            continue
        wanted = np.zeros_like(safe)
        wanted[there[1], there[0]] = True
        if not len(path_to_nearest(safe, here, wanted, moves=effects.moves, closed=closed)):
            return False
    return True


@dataclass(frozen=True)
class LegPolicy:
    """The least-expected-cost policy to ``goal`` over ``region`` (`leg_policy`)."""

    goal: Pos
    region: np.ndarray
    """(height, width) bool: the cells it was solved over."""
    values: np.ndarray
    """(height, width) float64: the least expected cost to the goal; inf where it has no action."""
    actions: np.ndarray
    """(height, width) int8: the move to choose; -1 at the goal and where it has none."""
    sure: bool
    """Whether the values are expected costs of arriving surely (else hazards cost ``DEATH_COST`` more)."""

    def act(self, pos: Pos) -> int | None:
        """The move at ``pos``, None where the policy has none (off its region, or at the goal)."""
        action = int(self.actions[pos[1], pos[0]])
        return action if action >= 0 else None

    def value(self, pos: Pos) -> float:
        return float(self.values[pos[1], pos[0]])


def leg_policy(effects: Effects, start: Pos, goal: Pos, *, margin: float = 0.2) -> LegPolicy:
    """The policy of least expected cost from ``start`` (and every cell near the way) to ``goal`` (the module's
    doc): over an ellipse of cells whose least cost through them with no effects is at most ``1 + margin``
    times the least from start to goal (plus a few steps); over the whole map where the start is not sure to
    arrive from that ellipse."""
    height, width = effects.shape
    for label, (x, y) in (("start", start), ("goal", goal)):
        if not (0 <= x < width and 0 <= y < height) or not effects.passable[y, x]:
            raise InputError(f"the {label} {[x, y]} is off the map or on a wall")
    if effects.hazard[goal[1], goal[0]]:
        raise InputError(f"the goal {list(goal)} is a hazard: entering it ends the run")
    from steerable.planning.weighted import weighted_cost_field

    safe = effects.passable & ~effects.hazard
    safe[start[1], start[0]] = True
    grid = np.ascontiguousarray(np.where(safe, effects.costs, 1.0))
    to_goal = weighted_cost_field(safe, grid, goal, moves=effects.moves)  # no effects: where the sweeps start
    best = float(to_goal[start[1], start[0]])
    ellipses = []
    if math.isfinite(best):
        through = to_goal + _from_start(safe, grid, start, effects.moves)  # the least cost by way of each cell
        ellipses = [_ellipse(safe, grid, through, best, grown) for grown in (margin, 5 * margin)]
    for region in ellipses:
        found = _solve_over(effects, region, start, goal, to_goal, sure=True)
        if np.isfinite(found.values[start[1], start[0]]):
            return found
    found = _solve_over(effects, safe, start, goal, to_goal, sure=True)
    if np.isfinite(found.values[start[1], start[0]]) or start == goal:
        return found
    for region in ellipses[-1:]:
        risky = _solve_over(effects, region, start, goal, to_goal, sure=False)
        if np.isfinite(risky.values[start[1], start[0]]):
            return risky
    return _solve_over(effects, safe, start, goal, to_goal, sure=False)


def _ellipse(safe: np.ndarray, grid: np.ndarray, through: np.ndarray, best: float, margin: float) -> np.ndarray:
    """The cells whose least cost by way of them is at most ``1 + margin`` times ``best`` (and a few steps),
    grown by one cell round: where a slip lands beside the way."""
    least = float(np.min(grid[safe]))
    bound = (1.0 + margin) * best + 4.0 * float(np.max(grid[safe])) + least
    region = safe & (through <= bound)
    grown = region.copy()
    grown[1:] |= region[:-1]
    grown[:-1] |= region[1:]
    grown[:, 1:] |= region[:, :-1]
    grown[:, :-1] |= region[:, 1:]
    return grown & safe


def _from_start(safe: np.ndarray, grid: np.ndarray, start: Pos, moves: int) -> np.ndarray:
    """Near the least cost from ``start`` to every cell: the cost from the cell to the start, less what the
    start costs to enter, plus what the cell does (exact where every move is straight; the ellipse is only a
    bound on where to solve, and `leg_policy` solves over the whole map where it was not enough)."""
    from steerable.planning.weighted import weighted_cost_field

    field = weighted_cost_field(safe, grid, start, moves=moves)
    return field + np.where(safe, grid, 0.0) - float(grid[start[1], start[0]])


def _solve_over(
    effects: Effects, region: np.ndarray, start: Pos, goal: Pos, to_goal: np.ndarray, *, sure: bool
) -> LegPolicy:
    region = region.copy()
    region[goal[1], goal[0]] = True
    region[start[1], start[0]] = True
    ys, xs = np.nonzero(region)
    index = np.full(effects.shape, OUT, dtype=np.int64)
    index[ys, xs] = np.arange(len(ys))
    dest, prob, cost, valid = _tables(effects, ys, xs, index)
    values, actions = solve(dest, prob, cost, valid, int(index[goal[1], goal[0]]), to_goal[ys, xs], sure, DEATH_COST)
    value_grid = np.full(effects.shape, np.inf)
    value_grid[ys, xs] = values
    action_grid = np.full(effects.shape, -1, dtype=np.int8)
    action_grid[ys, xs] = actions
    return LegPolicy(goal, region, value_grid, action_grid, sure)


def _tables(
    effects: Effects, ys: np.ndarray, xs: np.ndarray, index: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per region cell and action, its three outcomes (the move chosen, the two slips): where each lands (a
    region index; ``DEAD``: a hazard; ``OUT``: off the region), its probability and its cost; and whether
    the move chosen opens (a bump is never worth choosing). `Effects.resolve` over many cells at once, in numpy
    (held equal to it by ``tests/planning/test_move_rule.py``)."""
    n, moves = len(ys), effects.moves
    height, width = effects.shape
    land = np.empty((8, n), dtype=np.int64)
    pay = np.empty((8, n))
    opens = np.empty((8, n), dtype=bool)
    for m in range(8):
        opens[m] = _open_moves(effects, ys, xs, m)
        nx = np.clip(xs + MOVE_DX[m], 0, width - 1)
        ny = np.clip(ys + MOVE_DY[m], 0, height - 1)
        land[m] = np.where(effects.hazard[ny, nx], DEAD, index[ny, nx])
        pay[m] = move_cost(m) * np.where(opens[m], effects.costs[ny, nx], 0.0)
    slip = effects.slip[ys, xs]
    here = np.arange(n)
    dest = np.empty((n, moves, 3), dtype=np.int64)
    prob = np.empty((n, moves, 3))
    cost = np.empty((n, moves, 3))
    for a in range(moves):
        dest[:, a, 0] = np.where(opens[a], land[a], here)
        prob[:, a, 0] = 1.0 - slip
        cost[:, a, 0] = pay[a]
        for o, m in enumerate(PERPENDICULAR[a], start=1):
            dest[:, a, o] = np.where(opens[m], land[m], here)
            prob[:, a, o] = slip / 2
            cost[:, a, o] = np.where(opens[m], pay[m], effects.costs[ys, xs])
    return dest, prob, cost, opens[:moves].T.copy()
