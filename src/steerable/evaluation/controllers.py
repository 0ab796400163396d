"""Controllers the evaluator steers: the `Controller` protocol, the map-conditioned run's `MapController` (which
plans over its learned move model, on any map), and the oracle every learned controller is held to. None of
them needs torch to steer, so steering a real map starts in a fraction of a second; the paper's networks acting
step by step are `steerable.methods.paper.controllers`."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Protocol, cast, runtime_checkable

import numpy as np

from steerable.errors import InputError
from steerable.maps.generate import MAX_SIDE
from steerable.maps.grid_map import MOVES_8, Actions, GridMap, Pos
from steerable.maps.stages import Stage
from steerable.planning.astar import astar_path, astar_path_over
from steerable.planning.bfs import descend, distance_field
from steerable.subgoals.move_table import MoveTable, unpack_moves

if TYPE_CHECKING:
    from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet


class Controller(Protocol):
    """Anything the evaluator can steer: the sub-goal network, the policy network, the BFS oracle, a planner over
    a learned move model. Every member is read by the evaluator; `StepByStep` gives a controller that only acts
    the other three."""

    @property
    def num_moves(self) -> int:
        """Its move set: 4 (up, down, left, right) or 8 (and the diagonals)."""
        ...

    def act(self, position: Pos, goal: Pos) -> int:
        """The action to take at ``position`` while ``goal`` is the given goal."""
        ...

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        """The actions `act` would return from ``position`` on, one a step, as long as each move lands where it
        expects; None or empty: ask `act`. The evaluator plays them in compiled code (`steerable.planning.walk`)
        and asks again at the first surprise."""
        ...

    def bumped(self, position: Pos, action: int) -> None:
        """Told after every move from ``position`` that stayed put (into a wall): a controller that learns from
        it does so here."""
        ...


@runtime_checkable
class KeyAware(Protocol):
    """A key-door controller that is told when the agent takes its stage's key: from then on entering the door
    ends the stage, so a path to any other goal must go round it (the evaluator tells every controller that
    has this member)."""

    def took_key(self, door: Pos) -> None:
        """The key is held from now until the stage ends; ``door`` is where the stage ends."""
        ...


class StepByStep:
    """The members of a `Controller` that acts one step at a time: four moves, no plan ahead, nothing learned
    from a bump. A subclass defines ``act``."""

    num_moves = 4

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        return None

    def bumped(self, position: Pos, action: int) -> None:
        return None


@dataclass
class OracleController:
    """Follows a shortest path to the given goal: the physical limit every learned controller is held to. With
    4 moves BFS's (`steerable.planning.bfs.next_action`); with the benchmark's 8, the path the compiled A*
    finds on the true walls (`steerable.planning.astar.astar_path`), planned once per goal and again from off it."""

    grid_map: GridMap
    num_moves: int = 4
    _fields: dict[Pos, np.ndarray] = field(default_factory=dict, repr=False, compare=False)
    """Each goal's BFS field, looked up once per goal (a map's cache lookup compares maps)."""
    _paths: dict[Pos, _Plan] = field(default_factory=dict, repr=False, compare=False)

    _door: Pos | None = field(default=None, repr=False, compare=False)
    """Key-door, once the key is held: the door, which ends the stage (`KeyAware`), a wall to any other goal."""
    _walled: GridMap | None = field(default=None, repr=False, compare=False)

    def act(self, position: Pos, goal: Pos) -> int:
        if self.num_moves == 4:
            known = self._fields.get(goal)
            if known is None:
                if len(self._fields) > 64:
                    self._fields.clear()
                known = self._fields[goal] = distance_field(self._map_to(goal), goal)
            return descend(self._map_to(goal), known, position, goal)
        return self._plan(position, goal).next_move(position)

    def took_key(self, door: Pos) -> None:
        m = self.grid_map
        self._door, self._walled = door, GridMap(m.width, m.height, frozenset(m.walls) | {door}, None, None)
        self._fields.clear()

    def _map_to(self, goal: Pos) -> GridMap:
        """The true walls, and once the key is held the door too unless it is the goal."""
        return self.grid_map if self._walled is None or goal == self._door else self._walled

    def bumped(self, position: Pos, action: int) -> None:
        return None  # it plans on the true walls: a bump teaches it nothing

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        """With 8 moves, the rest of the A* path's moves from ``position`` (see `Controller`)."""
        if self.num_moves == 4:
            return None
        return self._plan(position, goal).actions_from(position)

    def _plan(self, position: Pos, goal: Pos) -> _Plan:
        def search() -> np.ndarray:
            found = astar_path(~self.grid_map.wall_mask, position, goal, moves=8)
            if not np.isfinite(found.cost):
                raise InputError(f"{list(goal)} cannot be reached from {list(position)}")
            return found.path

        return _plan_towards(self._paths, position, goal, 8, search)


@dataclass
class WeightedController:
    """Follows a least-cost path over ``costs`` (height, width; a move costs its length times the cost of the
    cell it enters, docs/protocol.md, Terrain), planned by A* once per goal and again from off it. A terrain
    run steers so over the costs it learned; the oracle of a world over the world's true costs; a user who
    has costs gives them (``--weights``): classical weighted planning. Walls are ``grid_map``'s."""

    grid_map: GridMap
    costs: np.ndarray
    num_moves: int = 4
    _paths: dict[Pos, _Plan] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        passable = ~self.grid_map.wall_mask & np.isfinite(self.costs)
        self._passable = np.ascontiguousarray(passable)
        self._costs = np.ascontiguousarray(np.where(passable, self.costs, 1.0), dtype=np.float64)

    def act(self, position: Pos, goal: Pos) -> int:
        return self._plan(position, goal).next_move(position)

    def bumped(self, position: Pos, action: int) -> None:
        return None  # it plans on the map's walls, which are true

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        return self._plan(position, goal).actions_from(position)

    def planned_path(self, position: Pos, goal: Pos) -> np.ndarray:
        """The least-cost path's cells (N, 2) from ``position`` to ``goal``."""
        return self._plan(position, goal).cells

    def _plan(self, position: Pos, goal: Pos) -> _Plan:
        def search() -> np.ndarray:
            if not (self._passable[position[1], position[0]] and self._passable[goal[1], goal[0]]):
                raise InputError(f"{list(goal)} cannot be reached from {list(position)} over known ground")
            found = astar_path(self._passable, position, goal, moves=self.num_moves, costs=self._costs)
            if not np.isfinite(found.cost):
                raise InputError(f"{list(goal)} cannot be reached from {list(position)}")
            return found.path

        return _plan_towards(self._paths, position, goal, self.num_moves, search)


StageControllers = Callable[[int], Controller]
"""A controller per stage of a key-door task: ``controllers(stage)``."""


def oracle_stages(stages: Sequence[Stage]) -> StageControllers:
    """The BFS oracle on each stage's map."""
    return lambda k: OracleController(stages[k].grid_map)


_MOVE_INDEX = np.full((3, 3), -1, dtype=np.int64)
for _a, (_dx, _dy) in enumerate(MOVES_8):
    _MOVE_INDEX[_dy + 1, _dx + 1] = _a


class _Plan:
    """A planned path and its moves. A cell's place on it is looked up in an index made on first need: a
    benchmark query plays its whole plan from the start, and for it the index of thousands of cells was a
    tenth of its time."""

    def __init__(self, cells: np.ndarray, actions: np.ndarray) -> None:
        self.cells = cells
        """(N, 2) ``[x, y]`` int64, start to end; (0, 2) for no path."""
        self.actions = actions
        """The move (of `MOVES_8`, whose first four are `MOVES`) from each cell of the path to the next."""
        self.start: Pos | None = (int(cells[0, 0]), int(cells[0, 1])) if len(cells) else None

    @classmethod
    def of(cls, cells: np.ndarray, num_moves: int) -> _Plan:
        """The plan along ``cells`` (N, 2) ``[x, y]``, each one move of ``num_moves`` from the one before."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        steps = np.diff(cells, axis=0)
        actions = _MOVE_INDEX[steps[:, 1] + 1, steps[:, 0] + 1]
        assert (actions >= 0).all() and (actions < num_moves).all(), "a path's steps are single moves"
        return cls(cells, actions)

    def place(self, position: Pos) -> int | None:
        """Where ``position`` lies on the path (None: off it)."""
        return 0 if position == self.start else self._index.get(position)

    @cached_property
    def _index(self) -> dict[Pos, int]:
        return {(x, y): i for i, (x, y) in enumerate(self.cells.tolist())}

    def next_move(self, position: Pos) -> int:
        """The move from ``position`` to the next cell of the path (up at the goal, or with no path)."""
        i = self.place(position)
        if i is None or i + 1 >= len(self.cells):
            return int(Actions.UP)
        return int(self.actions[i])

    def actions_from(self, position: Pos) -> np.ndarray:
        """The moves from ``position`` to the path's end (none off the path)."""
        i = self.place(position)
        return self.actions[i:] if i is not None else self.actions[:0]


def _plan_towards(
    paths: dict[Pos, _Plan], position: Pos, goal: Pos, num_moves: int, search: Callable[[], np.ndarray]
) -> _Plan:
    """The plan towards ``goal`` kept in ``paths``, made anew from ``search()`` (a path (N, 2) from ``position``)
    for a new goal or a position off its path; ``paths`` starts again past 64 goals (a long session)."""
    plan = paths.get(goal)
    if plan is None or plan.place(position) is None:
        if len(paths) > 64:
            paths.clear()
        plan = paths[goal] = _Plan.of(search(), num_moves)
    return plan


STEER_MAX_SIDE = 4096
"""The largest side of a map a train-maps run steers on with its A* planner (a 4096 x 4096 move model is 64 MB)."""
VALUE_ITERATION_MAX_SIDE = 2 * MAX_SIDE
"""The largest with value iteration, the planner that learns: its cost grows with cells x path length."""
PLANNERS = ("astar", "value_iteration")


def check_map_size(grid_map: GridMap, planner: str = "astar") -> None:
    side = STEER_MAX_SIDE if planner == "astar" else VALUE_ITERATION_MAX_SIDE
    if grid_map.width > side or grid_map.height > side:
        raise InputError(f"a train-maps run steers on maps up to {side} x {side}, got a {grid_map.describe()}")


@dataclass
class MapController:
    """The map-conditioned sub-goal network steering on ``grid_map``.

    What is learned is the move model: which moves leave each cell, read by a 3 x 3 convolution from the map
    and looked up in its table (`steerable.subgoals.move_table.MoveTable`, once per map). The planner searches
    it: ``astar`` (the default) finds a shortest path over the believed moves
    (`steerable.planning.astar.astar_path_over`) and follows it, planning again from wherever it stands off the
    path; ``value_iteration`` runs the network's own value iteration to its fixed point, once per goal, and acts
    greedily on Q (what it trains with; up to `VALUE_ITERATION_MAX_SIDE`; it needs the network, and torch).
    Over the same model both walk shortest believed paths; ties may differ. Neither reads the true walls: those
    are the env's. ``net`` is the network, or only its move table (all the ``astar`` planner reads).
    """

    net: MapsSubgoalNet | PatchNet | MoveTable
    grid_map: GridMap
    planner: str = "astar"
    _plans: dict[Pos, np.ndarray] = field(default_factory=dict, repr=False)
    _paths: dict[Pos, _Plan] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InputError(f"planner is one of {', '.join(PLANNERS)}, got {self.planner!r}")
        self._table = self.net if isinstance(self.net, MoveTable) else getattr(self.net, "move_table", lambda: None)()
        """The move model's table; None for the patch network, which has no move model and acts on its Q."""
        if self._table is None:
            self.planner = "value_iteration"
        elif self.planner == "value_iteration" and isinstance(self.net, MoveTable):
            raise InputError("the value_iteration planner needs the network, not only its move table")
        check_map_size(self.grid_map, self.planner if self._table is not None else "value_iteration")
        self._walls = np.array(self.grid_map.wall_mask)  # its own copy: torch reads it (a map's mask is read-only)
        self._packed: np.ndarray | None = None
        self.num_moves = self._table.num_moves if self._table is not None else 4

    @property
    def packed_model(self) -> np.ndarray:
        """The moves the network believes open on this map, one byte a cell (H, W) uint8, bit m for move m:
        looked up once per map, then corrected by bumps; what A* searches."""
        if self._packed is None:
            assert self._table is not None
            self._packed = self._table.packed(self._walls)
        return self._packed

    @property
    def model(self) -> np.ndarray:
        """The same, unpacked (M, H, W) bool: a copy to read (`believe` changes a belief)."""
        return unpack_moves(self.packed_model, self.num_moves)

    def believe(self, position: Pos, action: int, is_open: bool) -> None:
        """From now on, believe that ``action`` from ``position`` leaves the cell (``is_open``) or bumps."""
        bit = np.uint8(1 << action)
        cell = self.packed_model[position[1], position[0]]
        self.packed_model[position[1], position[0]] = cell | bit if is_open else cell & ~bit
        self._paths.clear()

    def planned_path(self, position: Pos, goal: Pos) -> list[Pos]:
        """The A* path over the believed moves from ``position`` to ``goal`` ([] when none is believed)."""
        result = astar_path_over(self.packed_model, position, goal, num_moves=self.num_moves)
        return [(int(x), int(y)) for x, y in result.path]

    def bumped(self, position: Pos, action: int) -> None:
        """A move from ``position`` stayed put: it bumped into a wall the model took for open, and the agent
        believes the bump from now on (a move off the map would have ended the run). A* plans anew."""
        if self.planner == "astar" and self.packed_model[position[1], position[0]] >> action & 1:
            self.believe(position, action, False)

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        """With the ``astar`` planner, the moves of the believed path from ``position`` (see `Controller`)."""
        if self.planner != "astar":
            return None
        return self._plan(position, goal).actions_from(position)

    def _plan(self, position: Pos, goal: Pos) -> _Plan:
        def search() -> np.ndarray:
            return astar_path_over(self.packed_model, position, goal, num_moves=self.num_moves).path

        return _plan_towards(self._paths, position, goal, self.num_moves, search)

    def q_map(self, goal: Pos) -> np.ndarray:
        """Q (4, H, W) of every cell for ``goal``: minus the steps the network expects to need."""
        import torch  # value iteration is the network's own: only this planner needs torch

        if goal not in self._plans:
            net = cast("MapsSubgoalNet", self.net)  # a table alone was refused this planner
            walls = torch.from_numpy(self._walls[None])
            values, moves, _ = net.plan(walls, torch.tensor([goal]))
            q = net.q_values(moves, values, net.floor(walls))[0].numpy()
            if len(self._plans) > 64:  # a long session of many goals: start the cache again
                self._plans.clear()
            self._plans[goal] = q
        return self._plans[goal]

    def act(self, position: Pos, goal: Pos) -> int:
        if self._table is None:
            from steerable.subgoals.maps_net import patch_q

            return int(np.argmax(patch_q(cast("PatchNet", self.net), self._walls, position, goal)))
        if self.planner == "astar":
            return self._plan(position, goal).next_move(position)  # at the goal, or none believed: up
        return int(np.argmax(self.q_map(goal)[:, position[1], position[0]]))
