"""Why steering fails where it does: the sub-goal network's greedy moves against BFS, what D_s holds, and
what a network of the same shape can learn when it is told the answer.

For every stage and every (cell, goal) pair of free, mutually reachable cells:
- ``greedy_shortest``: the share of pairs where the network's greedy move is a BFS-shortest move;
- ``reached`` and ``mean_ratio``: the share of pairs the network steers from cell to goal greedily within the
  budget, and its steps over the BFS distance on those it reaches;
- ``coverage`` and ``shortest_coverage``: the share of pairs D_s holds at least one sample of, and at least one
  sample whose action is BFS-shortest;
- ``upper_bound``: ``greedy_shortest`` and ``reached`` of a network of the same inputs and size trained by
  supervision on the BFS-shortest moves of every pair (`supervised_upper_bound`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch

from steerable.agent.networks import (
    SubgoalCellNet,
    SubgoalNet,
    goal_feature_dim,
    goal_features,
    keys_for,
    takes_cells,
)
from steerable.evaluation.scenarios import DEFAULT_BUDGET
from steerable.maps.grid_map import GridMap, tabulate
from steerable.planning.bfs import all_pairs_distances, shortest_moves
from steerable.seeding import derive_seed
from steerable.subgoals.learner import HELD, SHORTEST


@dataclass(frozen=True)
class Pairs:
    """Every (cell, goal) pair of a map's free cells that a path joins, cells numbered ``y * width + x``."""

    cells: np.ndarray
    """(P,) int64."""
    goals: np.ndarray
    """(P,) int64."""
    distances: np.ndarray
    """(P,) int64: BFS steps from cell to goal (at least 1)."""
    shortest: np.ndarray
    """(P, 4) bool: which actions are BFS-shortest moves from cell towards goal."""

    @classmethod
    def of(cls, grid_map: GridMap) -> Pairs:
        table = all_pairs_distances(grid_map)
        cells, goals = np.nonzero(table > 0)
        shortest = shortest_moves(grid_map, cells[:, None], goals[:, None], np.arange(4)[None])  # (P, 4)
        return cls(cells, goals, table[cells, goals], shortest)

    def __len__(self) -> int:
        return len(self.cells)


@dataclass(frozen=True)
class StageDiagnosis:
    stage: int
    pairs: int
    greedy_shortest: float
    reached: float
    mean_ratio: float | None
    coverage: float | None = None
    shortest_coverage: float | None = None
    upper_bound_shortest: float | None = None
    upper_bound_reached: float | None = None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def _blocked(grid_map: GridMap) -> np.ndarray:
    """(num_cells, 4) bool: the moves that go nowhere (into a wall or off the map)."""
    table = tabulate(grid_map)
    return (table.next_cell == np.arange(len(table.next_cell))[:, None]) | table.leaves


def greedy_policy_table(
    net: SubgoalNet | SubgoalCellNet,
    grid_map: GridMap,
    *,
    stage: int = 0,
    num_stages: int = 1,
    mask_walls: bool = False,
) -> np.ndarray:
    """(num_cells, num_cells) int64: the network's greedy action at every cell towards every goal, in batches
    (``mask_walls`` as `SubgoalController`: never a move into a wall or off the map)."""
    num_cells = grid_map.width * grid_map.height
    xy = grid_map.positions_of(np.arange(num_cells))
    cells, goals = np.repeat(np.arange(num_cells), num_cells), np.tile(np.arange(num_cells), num_cells)
    out = np.empty(len(cells), dtype=np.int64)
    blocked = _blocked(grid_map) if mask_walls else None
    for begin in range(0, len(cells), 65_536):
        part = slice(begin, begin + 65_536)
        stages = np.full(len(cells[part]), stage) if num_stages > 1 else None
        features = goal_features(
            xy[cells[part]],
            xy[goals[part]],
            grid_map.width,
            grid_map.height,
            stages=stages,
            num_stages=num_stages,
            cells=takes_cells(net),
            keys=keys_for(net, len(cells[part])),
        )
        with torch.inference_mode():
            logits = net(torch.from_numpy(features))[0].numpy().copy()
        if blocked is not None:
            logits[blocked[cells[part]]] = -np.inf
        out[part] = logits.argmax(-1)
    return out.reshape(num_cells, num_cells)


def steer_all(
    policy: np.ndarray, grid_map: GridMap, pairs: Pairs, *, budget: int = DEFAULT_BUDGET
) -> tuple[np.ndarray, np.ndarray]:
    """Every pair steered at once by the greedy ``policy`` table: whether each reached its goal within
    ``budget`` steps without leaving the grid, and its steps."""
    table = tabulate(grid_map)
    pos, steps = pairs.cells.copy(), np.zeros(len(pairs), dtype=np.int64)
    alive = np.ones(len(pairs), dtype=bool)
    for _ in range(budget):
        moving = alive & (pos != pairs.goals)
        if not moving.any():
            break
        action = policy[pos[moving], pairs.goals[moving]]
        alive[np.flatnonzero(moving)[table.leaves[pos[moving], action]]] = False
        pos[moving] = table.next_cell[pos[moving], action]
        steps[moving] += 1
    return alive & (pos == pairs.goals), steps


def _shortest_share(policy: np.ndarray, pairs: Pairs) -> float:
    """The share of pairs whose greedy move in ``policy`` (C, C) is BFS-shortest."""
    actions = policy[pairs.cells, pairs.goals]
    return float(pairs.shortest[np.arange(len(pairs)), actions].mean())


def ds_coverage(subgoal_pairs: np.ndarray, pairs: Pairs) -> tuple[float, float]:
    """Of the pairs, the share D_s holds a sample of, and the share it holds a BFS-shortest sample of, from
    one stage's (C, C) `SubgoalLearner.pair_coverage` flags."""
    flags = subgoal_pairs[pairs.cells, pairs.goals]
    return float((flags & HELD > 0).mean()), float((flags & SHORTEST > 0).mean())


def supervised_upper_bound(
    grid_map: GridMap,
    *,
    hidden: int,
    stage: int = 0,
    num_stages: int = 1,
    epochs: int = 150,
    seed: int = 0,
    budget: int = DEFAULT_BUDGET,
    torch_threads: int = 1,
    cell_net: bool = False,
) -> tuple[float, float, SubgoalNet | SubgoalCellNet]:
    """A sub-goal network of the same inputs and size trained on the BFS-shortest moves of every pair (soft
    labels over the shortest moves; Adam 3e-3, batches of 512): its ``greedy_shortest`` and ``reached`` shares,
    and the network (a `SubgoalCellNet` with ``cell_net``). Seeded from ``seed`` on
    streams of its own, leaving the global generators as they were; torch runs ``torch_threads`` threads (one is
    the fastest for networks this small)."""
    torch.set_num_threads(torch_threads)
    pairs = Pairs.of(grid_map)
    xy = grid_map.positions_of(np.arange(grid_map.width * grid_map.height))
    stages = np.full(len(pairs), stage) if num_stages > 1 else None
    net: SubgoalNet | SubgoalCellNet
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(derive_seed(seed, f"upper-bound/{stage}"))
        if cell_net:
            net = SubgoalCellNet(grid_map.width, grid_map.height, hidden, num_stages)
        else:
            net = SubgoalNet(goal_feature_dim(num_stages), hidden)
    features = torch.from_numpy(
        goal_features(
            xy[pairs.cells],
            xy[pairs.goals],
            grid_map.width,
            grid_map.height,
            stages=stages,
            num_stages=num_stages,
            cells=cell_net,
        )
    )
    labels = torch.from_numpy(pairs.shortest / pairs.shortest.sum(1, keepdims=True)).float()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(derive_seed(seed, f"upper-bound/{stage}/batches"))
        optimizer = torch.optim.Adam(net.parameters(), lr=3e-3)
        for _ in range(epochs):
            order = torch.randperm(len(features))
            for begin in range(0, len(order), 512):
                batch = order[begin : begin + 512]
                loss = -(labels[batch] * torch.log_softmax(net(features[batch])[0], -1)).sum(-1).mean()
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
    policy = greedy_policy_table(net, grid_map, stage=stage, num_stages=num_stages)
    reached, _ = steer_all(policy, grid_map, pairs, budget=budget)
    return _shortest_share(policy, pairs), float(reached.mean()), net


def diagnose(
    net: SubgoalNet | SubgoalCellNet,
    grid_maps: Sequence[GridMap],
    *,
    subgoal_pairs: np.ndarray | None = None,
    upper_bound_epochs: int = 0,
    mask_walls: bool = False,
    budget: int = DEFAULT_BUDGET,
) -> list[StageDiagnosis]:
    """The diagnosis of a sub-goal network on each stage's map (one map: the grid): its greedy moves and
    steering, D_s's coverage (with ``subgoal_pairs``, (stages, C, C) from `SubgoalLearner.pair_coverage`), and
    the supervised upper bound for the same inputs and size (with ``upper_bound_epochs`` > 0)."""
    num_stages = len(grid_maps)
    hidden = next(net.parameters()).shape[-1 if isinstance(net, SubgoalCellNet) else 0]  # the first layer's width
    out = []
    for stage, grid_map in enumerate(grid_maps):
        pairs = Pairs.of(grid_map)
        policy = greedy_policy_table(net, grid_map, stage=stage, num_stages=num_stages, mask_walls=mask_walls)
        reached, steps = steer_all(policy, grid_map, pairs, budget=budget)
        ratio = float((steps[reached] / pairs.distances[reached]).mean()) if reached.any() else None
        coverage = shortest = None
        if subgoal_pairs is not None:
            coverage, shortest = ds_coverage(subgoal_pairs[stage], pairs)
        bound_shortest = bound_reached = None
        if upper_bound_epochs:
            bound_shortest, bound_reached, _ = supervised_upper_bound(
                grid_map,
                hidden=hidden,
                stage=stage,
                num_stages=num_stages,
                epochs=upper_bound_epochs,
                budget=budget,
                cell_net=isinstance(net, SubgoalCellNet),
            )
        out.append(
            StageDiagnosis(
                stage=stage,
                pairs=len(pairs),
                greedy_shortest=_shortest_share(policy, pairs),
                reached=float(reached.mean()),
                mean_ratio=ratio,
                coverage=coverage,
                shortest_coverage=shortest,
                upper_bound_shortest=bound_shortest,
                upper_bound_reached=bound_reached,
            )
        )
    return out
