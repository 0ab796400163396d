"""Controllers the evaluator steers: the `Controller` protocol, the learned networks as policies (the paper's on
the map they were trained on, the map-conditioned one on any map), and the BFS oracle every learned controller
is held to."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch

from steerable.agent.networks import ActorCritic, SubgoalCellNet, SubgoalNet, goal_features, takes_cells
from steerable.envs.astar import shortest_path, shortest_path_over
from steerable.envs.distances import descend, distance_field
from steerable.envs.generate import MAX_SIDE
from steerable.envs.keydoor import Stage
from steerable.envs.maps import MOVES_8, Actions, GridMap, Pos
from steerable.errors import InputError
from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet, patch_q


class Controller(Protocol):
    """Anything the evaluator can steer: the sub-goal network, the policy network, the BFS oracle.

    A controller that plans a path may also offer ``plan_ahead(position, goal)``: the actions `act` would
    return from ``position`` on, one a step, as long as each move lands where it expects (None or empty: ask
    `act`). The evaluator then plays them in compiled code (`steerable.envs.walk`) and calls ``act`` or
    ``plan_ahead`` again at the first surprise. A controller that learns from a move that stayed put offers
    ``bumped(position, action)``, which the evaluator calls after every move into a wall.
    """

    def act(self, position: Pos, goal: Pos) -> int:
        """The action to take at ``position`` while ``goal`` is the given goal."""
        ...


@dataclass
class OracleController:
    """Follows a shortest path to the given goal: the physical limit every learned controller is held to. With
    4 moves BFS's (`steerable.envs.distances.next_action`); with the benchmark's 8, the path the compiled A*
    finds on the true walls (`steerable.envs.astar.shortest_path`), planned once per goal and again from off it."""

    grid_map: GridMap
    num_moves: int = 4
    _fields: dict[Pos, np.ndarray] = field(default_factory=dict, repr=False, compare=False)
    """Each goal's BFS field, looked up once per goal (a map's cache lookup compares maps)."""
    _paths: dict[Pos, _Plan] = field(default_factory=dict, repr=False, compare=False)

    def act(self, position: Pos, goal: Pos) -> int:
        if self.num_moves == 4:
            known = self._fields.get(goal)
            if known is None:
                if len(self._fields) > 64:
                    self._fields.clear()
                known = self._fields[goal] = distance_field(self.grid_map, goal)
            return descend(self.grid_map, known, position, goal)
        return self._plan(position, goal).next_move(position)

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        """With 8 moves, the rest of the A* path's moves from ``position`` (see `Controller`)."""
        if self.num_moves == 4:
            return None
        return self._plan(position, goal).actions_from(position)

    def _plan(self, position: Pos, goal: Pos) -> _Plan:
        def search() -> np.ndarray:
            found = shortest_path(~self.grid_map.wall_mask, position, goal, moves=8)
            if not np.isfinite(found.cost):
                raise InputError(f"{list(goal)} cannot be reached from {list(position)}")
            return found.path

        return _plan_towards(self._paths, position, goal, 8, search)


@dataclass
class SubgoalController:
    """A goal-conditioned network, acting greedily (argmax) towards the given goal by default.

    The sub-goal network, or the shared ablation's policy network: anything whose first output is the logits
    over goal features ``[s, g, g - s]``.
    """

    net: SubgoalNet | SubgoalCellNet | ActorCritic
    grid_map: GridMap
    greedy: bool = True
    rng: np.random.Generator | None = None
    stage: int = 0
    """On a task of several stages (key-door): the stage the agent is on, and how many there are."""
    num_stages: int = 1
    mask_walls: bool = False
    """Never choose a move into a wall or off the map (the map is known when a user steers on it). Without
    it a greedy agent that mistakes a wall for a passage pushes against it until the budget runs out."""

    def act(self, position: Pos, goal: Pos) -> int:
        features = goal_features(
            np.array([position]),
            np.array([goal]),
            self.grid_map.width,
            self.grid_map.height,
            stages=np.array([self.stage]),
            num_stages=self.num_stages,
            cells=takes_cells(self.net),
        )
        with torch.inference_mode():
            logits = self.net(torch.from_numpy(features))[0][0]
        if self.mask_walls:
            blocked = [self.grid_map.step(position, a)[0] == position for a in range(len(logits))]
            if not all(blocked):
                logits = logits.masked_fill(torch.tensor(blocked), float("-inf"))
        return _choose(logits, self.greedy, self.rng)


@dataclass
class PolicyController:
    """The policy network: it only knows the training target, so the given goal is ignored."""

    net: ActorCritic
    grid_map: GridMap
    greedy: bool = True
    rng: np.random.Generator | None = None

    def act(self, position: Pos, goal: Pos) -> int:
        with torch.inference_mode():
            logits, _, _ = self.net(torch.from_numpy(self.grid_map.normalise(position))[None])
        return _choose(logits[0], self.greedy, self.rng)


def _choose(logits: torch.Tensor, greedy: bool, rng: np.random.Generator | None) -> int:
    if greedy:
        return int(logits.argmax())
    probs = torch.softmax(logits.double(), -1).numpy()
    return int((rng or np.random.default_rng()).choice(len(probs), p=probs / probs.sum()))


def subgoal_stages(
    net: SubgoalNet | SubgoalCellNet, stages: Sequence[Stage], *, mask_walls: bool = False
) -> Callable[[int], SubgoalController]:
    """The sub-goal network of a key-door run as a controller per stage (`StageControllers`)."""
    return lambda k: SubgoalController(net, stages[k].grid_map, stage=k, num_stages=len(stages), mask_walls=mask_walls)


StageControllers = Callable[[int], Controller]
"""A controller per stage of a key-door task: ``controllers(stage)``."""


def oracle_stages(stages: Sequence[Stage]) -> StageControllers:
    """The BFS oracle on each stage's map."""
    return lambda k: OracleController(stages[k].grid_map)


_MOVE_INDEX = np.full((3, 3), -1, dtype=np.int64)
for _a, (_dx, _dy) in enumerate(MOVES_8):
    _MOVE_INDEX[_dy + 1, _dx + 1] = _a


@dataclass(frozen=True)
class _Plan:
    path: list[Pos]
    index: dict[Pos, int]
    """Each cell's place on the path."""
    actions: np.ndarray
    """The move (of `MOVES_8`, whose first four are `MOVES`) from each cell of the path to the next."""

    @classmethod
    def of(cls, cells: np.ndarray, num_moves: int) -> _Plan:
        """The plan along ``cells`` (N, 2) ``[x, y]``, each one move of ``num_moves`` from the one before."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        steps = np.diff(cells, axis=0)
        actions = _MOVE_INDEX[steps[:, 1] + 1, steps[:, 0] + 1]
        assert (actions >= 0).all() and (actions < num_moves).all(), "a path's steps are single moves"
        path = [(int(x), int(y)) for x, y in cells.tolist()]
        return cls(path, {cell: i for i, cell in enumerate(path)}, actions)

    def next_move(self, position: Pos) -> int:
        """The move from ``position`` to the next cell of the path (up at the goal, or with no path)."""
        i = self.index.get(position)
        if i is None or i + 1 >= len(self.path):
            return int(Actions.UP)
        return int(self.actions[i])

    def actions_from(self, position: Pos) -> np.ndarray:
        """The moves from ``position`` to the path's end (none off the path)."""
        i = self.index.get(position)
        return self.actions[i:] if i is not None else self.actions[:0]


def _plan_towards(
    paths: dict[Pos, _Plan], position: Pos, goal: Pos, num_moves: int, search: Callable[[], np.ndarray]
) -> _Plan:
    """The plan towards ``goal`` kept in ``paths``, made anew from ``search()`` (a path (N, 2) from ``position``)
    for a new goal or a position off its path; ``paths`` starts again past 64 goals (a long session)."""
    plan = paths.get(goal)
    if plan is None or position not in plan.index:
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
    (`MapsSubgoalNet.believed_moves`, once per map). The planner searches it: ``astar`` (the default) finds a
    shortest path over the believed moves (`steerable.envs.astar.shortest_path_over`) and follows it,
    planning again from wherever it stands off the path; ``value_iteration`` runs the network's own value
    iteration to its fixed point, once per goal, and acts greedily on Q (what it trains with; up to
    `VALUE_ITERATION_MAX_SIDE`). Over the same model both walk shortest believed paths; ties may differ.
    Neither reads the true walls: those are the env's.
    """

    net: MapsSubgoalNet | PatchNet
    grid_map: GridMap
    planner: str = "astar"
    _plans: dict[Pos, np.ndarray] = field(default_factory=dict, repr=False)
    _paths: dict[Pos, _Plan] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise InputError(f"planner is one of {', '.join(PLANNERS)}, got {self.planner!r}")
        if isinstance(self.net, PatchNet):
            self.planner = "value_iteration"  # it has no move model to search: it acts on its own Q
        check_map_size(self.grid_map, self.planner if isinstance(self.net, MapsSubgoalNet) else "value_iteration")
        self._walls = np.array(self.grid_map.wall_mask)  # its own copy: torch reads it (a map's mask is read-only)
        self._model: np.ndarray | None = None
        self.num_moves = self.net.num_moves if isinstance(self.net, MapsSubgoalNet) else 4

    @property
    def model(self) -> np.ndarray:
        """The moves the network believes open on this map (4, H, W)."""
        if self._model is None:
            assert isinstance(self.net, MapsSubgoalNet)
            self._model = self.net.believed_moves(self._walls)
        return self._model

    def planned_path(self, position: Pos, goal: Pos) -> list[Pos]:
        """The A* path over the believed moves from ``position`` to ``goal`` ([] when none is believed)."""
        result = shortest_path_over(self.model, position, goal)
        return [(int(x), int(y)) for x, y in result.path]

    def bumped(self, position: Pos, action: int) -> None:
        """A move from ``position`` stayed put: it bumped into a wall the model took for open, and the agent
        believes the bump from now on (a move off the map would have ended the run). A* plans anew."""
        believed = self.planner == "astar" and isinstance(self.net, MapsSubgoalNet)
        if believed and self.model[action, position[1], position[0]]:
            self.model[action, position[1], position[0]] = False
            self._paths.clear()

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        """With the ``astar`` planner, the moves of the believed path from ``position`` (see `Controller`)."""
        if self.planner != "astar" or isinstance(self.net, PatchNet):
            return None
        return self._plan(position, goal).actions_from(position)

    def _plan(self, position: Pos, goal: Pos) -> _Plan:
        return _plan_towards(
            self._paths, position, goal, self.num_moves, lambda: shortest_path_over(self.model, position, goal).path
        )

    def q_map(self, goal: Pos) -> np.ndarray:
        """Q (4, H, W) of every cell for ``goal``: minus the steps the network expects to need."""
        if goal not in self._plans:
            assert isinstance(self.net, MapsSubgoalNet)
            walls = torch.from_numpy(self._walls[None])
            values, moves, _ = self.net.plan(walls, torch.tensor([goal]))
            q = self.net.q_values(moves, values, self.net.floor(walls))[0].numpy()
            if len(self._plans) > 64:  # a long session of many goals: start the cache again
                self._plans.clear()
            self._plans[goal] = q
        return self._plans[goal]

    def act(self, position: Pos, goal: Pos) -> int:
        if isinstance(self.net, PatchNet):
            return int(np.argmax(patch_q(self.net, self._walls, position, goal)))
        if self.planner == "astar":
            return self._plan(position, goal).next_move(position)  # at the goal, or none believed: up
        return int(np.argmax(self.q_map(goal)[:, position[1], position[0]]))
