"""The "paths" sub-goal objective (ours, beyond the paper): the shortest paths of what the walks saw, distilled.

Memory editing taken to its end. The paper edits each walk on its own (reversed, relabelled with hindsight
goals, shaped towards shorter paths). Here every transition the walks hold becomes one graph per stage: forward
as played, moves into walls kept (a bump stays on its cell: the walks found a wall), and reversed with the
inverse module's actions (a reversed walk is cut at its first step the env contradicts). A move no walk made is
assumed to go where it points, unless it points off the grid or into a cell a walk bumped against: unknown space
is free, as navigation under the free-space assumption has it (`assume_free`; ``paths_assume_free = False``
keeps the walks' moves alone). The graph's shortest paths join pieces of different walks through doorways,
which no single walk's hindsight return does. For every pair (s, g) the graph connects, the labels are the
moves from s that start one of its shortest paths to g; the sub-goal network (`SubgoalCellNet`) learns them by
cross-entropy. On key-door each stage is labelled twice: as the walks saw it, and holding the key, where the
cell that every walk which cleared the stage ended on (its door, as the walks found it) ends the stage, so the
graph's paths to any other goal go round it; the network reads which (``keyed``).

What the network learns is the walks' belief about the map, never the map itself (its BFS is not read): a wall
no walk bumped against is believed free, and the diagnostic's "a shortest move" column measures how often
that belief misleads.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from steerable.agent.networks import NUM_ACTIONS, InverseModule, SubgoalCellNet, goal_features
from steerable.agent.numpy_nets import Adam, NumpyCellNet, NumpyInverse, log_softmax
from steerable.config import TrainConfig
from steerable.envs.vector import Task, as_task
from steerable.maps.grid_map import MOVES, GridMap, tabulate
from steerable.subgoals.editing import trim_off_grid
from steerable.subgoals.learner import mark_pairs, stage_visits
from steerable.subgoals.walks import Trajectory

UNREACHED = np.iinfo(np.int32).max


def walk_graph(here: np.ndarray, actions: np.ndarray, there: np.ndarray, num_cells: int) -> np.ndarray:
    """(C, 4) the cell each move leads to from each cell as the walks saw it, -1 where no walk made that move
    (the env is deterministic: one sighting is the move)."""
    moves = np.full((num_cells, NUM_ACTIONS), -1, dtype=np.int64)
    moves[here, actions] = there
    return moves


def assume_free(moves: np.ndarray, width: int, height: int) -> np.ndarray:
    """The graph with every move the walks never made assumed to go where it points (unknown space is free, as
    navigation under the free-space assumption has it), unless it points off the grid or into a cell some walk
    bumped against (a known wall: the bump is kept as a move that stays)."""
    num_cells = width * height
    cells = np.arange(num_cells)
    x, y = cells % width, cells // width
    pointed = np.full((num_cells, NUM_ACTIONS), -1, dtype=np.int64)
    for action, (dx, dy) in enumerate(MOVES):
        inside = (x + dx >= 0) & (x + dx < width) & (y + dy >= 0) & (y + dy < height)
        pointed[inside, action] = ((y + dy) * width + (x + dx))[inside]
    bumped = (moves == cells[:, None]) & (pointed >= 0)
    walls = np.zeros(num_cells, dtype=bool)
    walls[pointed[bumped]] = True
    out = np.where(moves >= 0, moves, pointed)
    out[(moves < 0) & (pointed >= 0) & walls[np.maximum(pointed, 0)]] = -1
    out[walls] = -1
    return out


PATHS_MEMORY_LIMIT = 2 * 1024**3
"""Bytes the ``paths`` objective may hold in its cells x cells tables before `train` refuses the map."""


def paths_memory(num_cells: int, num_stages: int = 1) -> int:
    """Bytes the ``paths`` objective's cells x cells tables take: int32 distances and a uint8 pair table a
    stage."""
    return num_cells * num_cells * (4 + num_stages)


def graph_distances(moves: np.ndarray) -> np.ndarray:
    """(C, C) steps from each cell to each cell along the graph's moves (`UNREACHED` where none lead): BFS
    from every goal at once, a wave of boolean products over the cells the graph touches."""
    num_cells = len(moves)
    distances = np.full((num_cells, num_cells), UNREACHED, dtype=np.int32)
    touched = np.zeros(num_cells, dtype=bool)
    touched[(moves >= 0).any(1)] = True
    touched[moves[moves >= 0]] = True
    seen = np.flatnonzero(touched)
    if not len(seen):
        return distances
    local = np.full(num_cells, -1, dtype=np.int64)
    local[seen] = np.arange(len(seen))
    adjacency = np.zeros((len(seen), len(seen)), dtype=np.float32)
    rows, acts = np.nonzero(moves[seen] >= 0)
    adjacency[rows, local[moves[seen][rows, acts]]] = 1.0
    reached = np.eye(len(seen), dtype=bool)  # reached[s, g]: a path from s to g of at most `step` moves
    out = np.where(reached, 0, UNREACHED).astype(np.int32)
    for step in range(1, len(seen)):
        grown = reached | ((adjacency @ reached.astype(np.float32)) > 0)
        new = grown & ~reached
        if not new.any():
            break
        out[new] = step
        reached = grown
    distances[np.ix_(seen, seen)] = out
    return distances


def shortest_labels(moves: np.ndarray, distances: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The labelled pairs of one stage: cells (P,), goals (P,), and (P, 4) flags of the graph's moves from the
    cell that start a shortest path of the graph to the goal."""
    cells, goals = np.nonzero((distances < UNREACHED) & (distances > 0))
    ahead = distances[cells, goals] - 1
    labels = np.zeros((len(cells), NUM_ACTIONS), dtype=bool)
    for action in range(NUM_ACTIONS):
        after = moves[cells, action]
        made = after >= 0
        labels[made, action] = distances[after[made], goals[made]] == ahead[made]
    return cells, goals, labels


FIRST_WEIGHT = 0.75
"""With ``paths_ties = "first"``: the share of a pair's target on its first shortest move; the rest is spread
over all of them, so that where the network misses the tie-break its argmax is still a shortest move."""


def soft_targets(labels: np.ndarray, *, first: bool) -> np.ndarray:
    """(P, 4) cross-entropy targets from shortest-move flags: uniform over them, or with ``first`` most of the
    mass on the first in action order (up, down, left, right: BFS's `next_action` tie-break)."""
    flags = labels.astype(np.float32)
    target = flags / flags.sum(1, keepdims=True)
    if first:
        leading = (labels & (np.cumsum(labels, axis=1) == 1)).astype(np.float32)
        target = (1 - FIRST_WEIGHT) * target + FIRST_WEIGHT * leading
    return target


class PathsSubgoalLearner:
    """The walks' transitions, their graph's shortest-path labels (built on the first update after new walks),
    and the sub-goal network's cross-entropy updates (the surface of `SubgoalLearner`: ``add_walks``,
    ``update``, ``visits``, ``stats``, ``pair_coverage``)."""

    def __init__(
        self,
        net: SubgoalCellNet,
        config: TrainConfig,
        task: Task | GridMap,
        inverse: InverseModule,
        rng: np.random.Generator,
    ) -> None:
        self.net, self.config, self.rng = net, config, rng
        self.task = task = as_task(task)
        self.view = NumpyCellNet(net)
        self.adam = Adam([self.view.flat], lr=config.paths_learning_rate)
        self.inverse_view = NumpyInverse(inverse, task.cell_xy)
        self.width, self.height = task.grid_map.width, task.grid_map.height
        self.xy = task.grid_map.positions_of(np.arange(self.width * self.height))  # [x, y] of every cell
        self.next_cell = np.stack([tabulate(m).next_cell for m in task.maps])  # (stages, C, 4)
        self.moves: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []  # (here, actions, there, stage)
        self.doors: list[set[int]] = [set() for _ in range(task.num_stages)]
        """Per stage, the cells walks that cleared it ended on: where holding the key ends the stage."""
        self.keyed = bool(getattr(net, "keyed", False))
        self.visit_counts = np.zeros((task.num_stages, self.height, self.width), dtype=np.int64)
        self.stats = {"edited_episodes": 0, "reverse_steps": 0, "wrong_reverse": 0, "subgoal_updates": 0}
        self.edit_seconds = 0.0
        self._paths: dict[str, np.ndarray] | None = None

    def __len__(self) -> int:
        """The transitions held."""
        return sum(len(m[1]) for m in self.moves)

    @property
    def visits(self) -> np.ndarray:
        return stage_visits(self.task, self.visit_counts)

    def add_walks(self, walks: Sequence[Trajectory]) -> None:
        """Each walk's transitions forward (bumps kept) and, with bi-directional editing, reversed."""
        started = time.perf_counter()
        grid_map = self.task.grid_map  # every stage's map numbers its cells alike
        for walk in walks:
            positions, actions = trim_off_grid(walk.positions, walk.actions, walk.left_grid)
            cells, moves = grid_map.cells_of(positions), np.asarray(actions, dtype=np.int64)
            self.visit_counts[walk.stage].flat[np.unique(cells)] += 1  # each walk's distinct cells, once
            self.stats["edited_episodes"] += 1
            if walk.cleared and len(cells):
                self.doors[walk.stage].add(int(cells[-1]))
            if not len(moves):
                continue
            self.moves.append((cells[:-1], moves, cells[1:], walk.stage))
            if self.config.editing == "bidirectional":
                self._add_reversed(cells, moves, walk.stage)
        self._paths = None
        self.edit_seconds += time.perf_counter() - started

    def _add_reversed(self, cells: np.ndarray, actions: np.ndarray, stage: int) -> None:
        """The walk backwards: the inverse module's action for each move, the forward action for a bump; cut at
        its first step the env contradicts."""
        here, there = cells[::-1][:-1], cells[::-1][1:]
        moved = here != there
        reverse = actions[::-1].copy()
        if moved.any():
            reverse[moved] = self.inverse_view.predict(here[moved], there[moved])
        wrong = self.next_cell[stage, here, reverse] != there
        self.stats["reverse_steps"] += int(moved.sum())
        self.stats["wrong_reverse"] += int(wrong.sum())
        keep = int(np.argmax(wrong)) if wrong.any() else len(reverse)
        if keep:
            self.moves.append((here[:keep], reverse[:keep], there[:keep], stage))

    def labels(self) -> dict[str, np.ndarray]:
        """Every labelled pair: ``cells``, ``goals``, ``stage``, ``key`` (P,) and ``labels`` (P, 4)
        (`shortest_labels`; ``key`` 1 for the pairs labelled holding the key, with a keyed network)."""
        if self._paths is None:
            started = time.perf_counter()
            num_cells = self.width * self.height
            parts: dict[str, list[np.ndarray]] = {"cells": [], "goals": [], "labels": [], "stage": [], "key": []}
            for stage in range(self.task.num_stages):
                held = [m for m in self.moves if m[3] == stage]
                if not held:
                    continue
                here, actions, there = (np.concatenate([m[k] for m in held]) for k in range(3))
                moves = walk_graph(here, actions, there, num_cells)
                if self.config.paths_assume_free:
                    moves = assume_free(moves, self.width, self.height)
                graphs = [moves]
                if self.keyed:  # holding the key, the door ends the stage: no move leads on from it
                    ends = moves.copy()
                    ends[sorted(self.doors[stage])] = -1
                    graphs.append(ends)
                for key, graph in enumerate(graphs):
                    cells, goals, labels = shortest_labels(graph, graph_distances(graph))
                    stages, keys = np.full(len(cells), stage), np.full(len(cells), key)
                    for name, part in zip(parts, (cells, goals, labels, stages, keys), strict=True):
                        parts[name].append(part)
            empty = {name: np.zeros(0, np.int64) for name in ("cells", "goals", "stage", "key")}
            self._paths = {
                name: np.concatenate(part) if part else empty.get(name, np.zeros((0, NUM_ACTIONS), bool))
                for name, part in parts.items()
            }
            self.stats["labelled_pairs"] = len(self._paths["cells"])
            self.edit_seconds += time.perf_counter() - started
        return self._paths

    def update(self) -> dict[str, float]:
        """One cross-entropy update on a batch of labelled pairs (soft labels over their shortest moves)."""
        paths = self.labels()
        if not len(paths["cells"]):
            return {}
        i = self.rng.integers(len(paths["cells"]), size=self.config.subgoal_batch)
        x = goal_features(
            self.xy[paths["cells"][i]],
            self.xy[paths["goals"][i]],
            self.width,
            self.height,
            stages=paths["stage"][i],
            num_stages=self.task.num_stages,
            cells=True,
            keys=paths["key"][i] if self.keyed else None,
        )
        logits, cache = self.view.forward(x)
        target = soft_targets(paths["labels"][i], first=self.config.paths_ties == "first")
        log_p = log_softmax(logits)
        self.adam.step([self.view.backward(cache, (np.exp(log_p) - target) / len(i))])
        self.stats["subgoal_updates"] += 1
        return {"losses/subgoal_paths": float(-(target * log_p).sum(1).mean())}

    def pair_coverage(self) -> np.ndarray:
        """(stages, C, C) uint8 flags as `SubgoalLearner.pair_coverage`, over the labelled pairs; `SHORTEST`
        where a labelled move is BFS-shortest."""
        paths, num_cells = self.labels(), self.width * self.height
        out = np.zeros((self.task.num_stages, num_cells, num_cells), dtype=np.uint8)
        for stage in range(self.task.num_stages):
            for action in range(NUM_ACTIONS):  # the pairs as the walks saw them (without the key)
                rows = (paths["stage"] == stage) & (paths["key"] == 0) & paths["labels"][:, action]
                actions = np.full(int(rows.sum()), action)
                mark_pairs(out[stage], self.task.maps[stage], paths["cells"][rows], paths["goals"][rows], actions)
        return out
