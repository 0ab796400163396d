"""The "td" sub-goal objective (ours, beyond the paper): goal-conditioned Q-learning on the walks behind D_s.

Each walk gives its transitions ``(s, a, s')`` twice: forward as played, moves into walls kept (``s' = s``: a
bump costs a step and gets nowhere, which no Monte-Carlo hindsight return can teach), and reversed with the
inverse module's actions (a reversed step the env contradicts is dropped; a bump stays a bump). Goals are
relabelled when a batch is drawn: a later cell of the same walk, or (``td_random_goals``) any cell D_s holds
on the same stage. The reward is -1 a step and 0 on arrival, so Q(s, g, a) is minus the discounted steps to
g, and the target bootstraps from a target network: short walks stitch into long routes through doorways.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence

import numpy as np

from steerable.agent.networks import InverseModule, SubgoalQNet, goal_features
from steerable.agent.numpy_nets import Adam, NumpyInverse, NumpyMLP, flat, flatten_parameters
from steerable.config import TrainConfig
from steerable.envs.maps import GridMap
from steerable.envs.vector import Task, as_task, tabulate
from steerable.subgoals.editing import trim_off_grid
from steerable.subgoals.learner import mark_pairs, stage_visits
from steerable.subgoals.walks import Trajectory


class NumpyQ:
    """`SubgoalQNet` as numpy views of its parameters, moved into one flat array (`flatten_parameters`): the
    four embedding tables, the offset layer and the head, forward and backward by hand (as the policy
    network's updates: torch's per-operation overhead, not arithmetic, was the cost at these sizes)."""

    def __init__(self, net: SubgoalQNet) -> None:
        self.flat = flatten_parameters(list(net.parameters()))
        views = [p.data.numpy() for p in net.parameters()]
        self.tables = [views[0], views[2], views[1], views[3]]  # in feature order: s column, s row, g column, g row
        self.rest_weight, self.rest_bias = views[4], views[5]
        self.head = NumpyMLP(net.head)

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, list[np.ndarray]]]:
        """Q-values (B, 4) for `goal_features` (``cells``) rows, and the cache `backward` needs."""
        index = x[:, :4].astype(np.int64)
        rest = x[:, 4:]
        pre = rest @ self.rest_weight.T
        pre += self.rest_bias
        for k, table in enumerate(self.tables):
            pre += table[index[:, k]]
        q, cache = self.head.forward(np.maximum(pre, 0))
        return q, (x, pre, cache)

    def backward(self, cache: tuple[np.ndarray, np.ndarray, list[np.ndarray]], g_q: np.ndarray) -> np.ndarray:
        """The gradient of every parameter given d loss / d Q, flat in the order of ``self.flat``."""
        x, pre, head_cache = cache
        head_grads, g = self.head.backward(head_cache, g_q, need_input=True)
        g = g * (pre > 0)
        index = x[:, :4].astype(np.int64)
        table_grads = []
        for k, table in enumerate(self.tables):  # rows summed by index: a one-hot matrix times g
            picks = np.zeros((len(table), len(g)), dtype=np.float32)
            picks[index[:, k], np.arange(len(g))] = 1.0
            table_grads.append(picks @ g)
        s_col, s_row, g_col, g_row = table_grads
        return flat([s_col, g_col, s_row, g_row, g.T @ x[:, 4:], g.sum(0), *head_grads])


class TDSubgoalLearner:
    """The walks' transitions, hindsight goals drawn per batch, and the Q-network's updates (the same surface as
    `SubgoalLearner`: ``add_walks``, ``update``, ``visits``, ``stats``, ``pair_coverage``)."""

    def __init__(
        self,
        net: SubgoalQNet,
        config: TrainConfig,
        task: Task | GridMap,
        inverse: InverseModule,
        rng: np.random.Generator,
    ) -> None:
        self.net, self.config, self.rng = net, config, rng
        self.task = task = as_task(task)
        self.q = NumpyQ(net)
        self.target = NumpyQ(copy.deepcopy(net))
        self.adam = Adam([self.q.flat], lr=config.subgoal_learning_rate)
        self.inverse_view = NumpyInverse(inverse, task.cell_xy)
        self.width, self.height = task.grid_map.width, task.grid_map.height
        self.xy = task.grid_map.positions_of(np.arange(self.width * self.height))  # [x, y] of every cell
        self.next_cell = np.stack([tabulate(m).next_cell for m in task.maps])  # (stages, C, 4)
        self.walk_cells: list[np.ndarray] = []  # each walk's cells c_0 .. c_T
        self.walk_actions: list[np.ndarray] = []
        self.walk_stages: list[int] = []
        self.visit_counts = np.zeros((task.num_stages, self.height, self.width), dtype=np.int64)
        self.stats = {"edited_episodes": 0, "reverse_steps": 0, "wrong_reverse": 0, "subgoal_updates": 0}
        self.edit_seconds = 0.0
        self._table: dict[str, np.ndarray] | None = None  # the transitions as flat arrays, built on first use

    def __len__(self) -> int:
        return sum(len(a) for a in self.walk_actions)

    @property
    def replay(self) -> TDSubgoalLearner:
        """The transitions held (``len(learner.replay)``, as `SubgoalLearner`'s D_s)."""
        return self

    @property
    def visits(self) -> np.ndarray:
        return stage_visits(self.task, self.visit_counts)

    def add_walks(self, walks: Sequence[Trajectory]) -> None:
        """Each walk's transitions forward (bumps kept) and, with bi-directional editing, reversed."""
        started = time.perf_counter()
        grid_map = self.task.grid_map  # every stage's map numbers its cells alike
        for walk in walks:
            positions, actions = trim_off_grid(walk.positions, walk.actions, walk.left_grid)
            cells = grid_map.cells_of(positions)
            if not len(actions):
                continue
            self._add(cells, np.asarray(actions, dtype=np.int64), walk.stage)
            self.visit_counts[walk.stage].flat[np.unique(cells)] += 1  # each walk's distinct cells, once
            if self.config.editing == "bidirectional":
                self._add_reversed(cells, np.asarray(actions, dtype=np.int64), walk.stage)
            self.stats["edited_episodes"] += 1
        self._table = None
        self.edit_seconds += time.perf_counter() - started

    def _add(self, cells: np.ndarray, actions: np.ndarray, stage: int) -> None:
        self.walk_cells.append(cells)
        self.walk_actions.append(actions)
        self.walk_stages.append(stage)

    def _add_reversed(self, cells: np.ndarray, actions: np.ndarray, stage: int) -> None:
        """The walk backwards: the inverse module's action for each move, the forward action for a bump; the
        reversed walk is cut at its first step the env contradicts."""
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
            self._add(cells[::-1][: keep + 1], reverse[:keep], stage)

    def _transitions(self) -> dict[str, np.ndarray]:
        if self._table is None:
            lengths = np.array([len(a) for a in self.walk_actions])
            starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]])  # where each walk's cells begin
            walk = np.repeat(np.arange(len(lengths)), lengths)
            step = np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)
            flat_cells = np.concatenate(self.walk_cells)
            at = starts[walk] + step
            stages = np.asarray(self.walk_stages, dtype=np.int64)[walk]
            self._table = {
                "cells": flat_cells,
                "here": flat_cells[at],
                "there": flat_cells[at + 1],
                "actions": np.concatenate(self.walk_actions),
                "stage": stages,
                "left": lengths[walk] - step,  # steps from s' to the walk's end, plus one
                "at": at,
                "by_stage": np.argsort(stages, kind="stable"),
                "stage_start": np.searchsorted(np.sort(stages), np.arange(self.task.num_stages + 1)),
            }
        return self._table

    def update(self) -> dict[str, float]:
        """One Q-learning update on a batch of transitions with relabelled goals."""
        config, rng, table = self.config, self.rng, self._transitions()
        n, batch = len(table["here"]), config.subgoal_batch
        i = rng.integers(n, size=batch)
        future = table["at"][i] + 1 + (rng.random(batch) * table["left"][i]).astype(np.int64)
        goals = table["cells"][np.minimum(future, table["at"][i] + table["left"][i])]
        anywhere = rng.random(batch) < config.td_random_goals
        stage = table["stage"][i]
        begin, end = table["stage_start"][stage], table["stage_start"][stage + 1]
        other = table["by_stage"][begin + (rng.random(batch) * (end - begin)).astype(np.int64)]
        goals = np.where(anywhere, table["there"][other], goals)
        here, there = table["here"][i], table["there"][i]
        arrived = there == goals
        x, x_next = (
            goal_features(
                self.xy[cells],
                self.xy[goals],
                self.width,
                self.height,
                stages=stage,
                num_stages=self.task.num_stages,
                cells=True,
            )
            for cells in (here, there)
        )
        best_next = self.target.forward(x_next)[0].max(1)
        target = np.where(arrived, 0.0, -1.0 + config.td_gamma * best_next).astype(np.float32)
        q, cache = self.q.forward(x)
        rows, actions = np.arange(batch), table["actions"][i]
        error = q[rows, actions] - target
        g_q = np.zeros_like(q)
        g_q[rows, actions] = np.clip(error, -1.0, 1.0) / batch  # the mean Huber loss (smooth L1, beta 1)
        self.adam.step([self.q.backward(cache, g_q)])
        self.stats["subgoal_updates"] += 1
        if self.stats["subgoal_updates"] % config.td_target_every == 0:
            self.target.flat[...] = self.q.flat
        absolute = np.abs(error)
        return {"losses/subgoal_td": float(np.where(absolute < 1, 0.5 * error**2, absolute - 0.5).mean())}

    def pair_coverage(self) -> np.ndarray:
        """(stages, C, C) uint8 flags as `SubgoalLearner.pair_coverage`, over the hindsight pairs the walks can
        form (a cell and a later cell of the same walk); `SHORTEST` where that step's action is BFS-shortest."""
        num_cells = self.width * self.height
        out = np.zeros((self.task.num_stages, num_cells, num_cells), dtype=np.uint8)
        for cells, actions, stage in zip(self.walk_cells, self.walk_actions, self.walk_stages, strict=True):
            steps, later = np.triu_indices(len(cells), k=1)
            mark_pairs(out[stage], self.task.maps[stage], cells[steps], cells[later], actions[steps])
        return out
