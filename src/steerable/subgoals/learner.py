"""The sub-goal network's learner: D_s, the memory editing that fills it, and the network's SIL updates.

A finished walk becomes D_s samples in `SubgoalLearner.add_walks`: edited forward, and backward with the
inverse module's actions (`steerable.subgoals.editing`), into ``(stage, cell, goal cell)`` keys with actions
and (shaped) returns. The network learns from D_s by SIL alone (`steerable.agent.sil.sil_grads`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from steerable.agent.networks import InverseModule, SubgoalNet, goal_features
from steerable.agent.numpy_nets import Adam, NumpyInverse, NumpyMLP, clip_by_global_norm, flat, flatten_parameters
from steerable.agent.replay import SILBatch, SILReplay
from steerable.agent.sil import sil_grads
from steerable.config import TrainConfig
from steerable.envs.vector import Task, as_task
from steerable.maps.grid_map import GridMap
from steerable.planning.bfs import shortest_moves
from steerable.subgoals.editing import EditSettings, Segments, edit_walks
from steerable.subgoals.walks import Trajectory

HELD, SHORTEST = 1, 2
"""`SubgoalLearner.pair_coverage` flags."""


def mark_pairs(flags: np.ndarray, grid_map: GridMap, cells: np.ndarray, goals: np.ndarray, actions: np.ndarray) -> None:
    """Flag each sample's (cell, goal) pair in ``flags`` (C, C): `HELD`, plus `SHORTEST` where its action is a
    BFS-shortest move (walls count)."""
    flags[cells, goals] |= HELD
    shortest = shortest_moves(grid_map, cells, goals, actions)
    flags[cells[shortest], goals[shortest]] |= SHORTEST


class SubgoalLearner:
    """D_s, the memory editing that fills it, and the sub-goal network's SIL updates.

    D_s holds ``(stage, cell, goal cell)`` keys: a sub-goal is a position on the stage the agent was on.
    """

    def __init__(
        self,
        net: SubgoalNet,
        config: TrainConfig,
        task: Task | GridMap,
        inverse: InverseModule,
        rng: np.random.Generator,
    ) -> None:
        self.net = net
        self.config = config
        self.task = task = as_task(task)
        self.rng = rng
        self.width, self.height = task.grid_map.width, task.grid_map.height
        self.inverse_view = NumpyInverse(inverse, task.cell_xy)
        self.replay = SILReplay(config.subgoal_capacity, 3, alpha=config.subgoal_alpha, beta=config.sil_beta)
        self.params = flatten_parameters([*net.pi.parameters(), *net.v.parameters()])
        self.pi, self.v = NumpyMLP(net.pi), NumpyMLP(net.v)
        self.adam = Adam([self.params], lr=config.subgoal_learning_rate)
        self.settings = EditSettings.of(config)
        self.visit_counts = np.zeros((task.num_stages, self.height, self.width), dtype=np.int64)
        self.stats = {"edited_episodes": 0, "reverse_steps": 0, "wrong_reverse": 0, "subgoal_updates": 0}
        self.edit_seconds = 0.0  # wall time spent editing walks into D_s

    @property
    def visits(self) -> np.ndarray:
        """Visit counts of the edited trajectories: (H, W), or (stages, H, W) on a task of several stages."""
        return stage_visits(self.task, self.visit_counts)

    def add_walks(self, walks: Sequence[Trajectory]) -> None:
        """Edit finished walks (forward, and backward with the inverse module's actions) into D_s.

        All at once (`edit_walks`): the inverse module runs once for all the walks and D_s takes their samples
        in one pass over its sum tree, neither of which changes while the walks are edited.
        """
        if not walks:
            return
        started = time.perf_counter()
        grid_map = self.task.grid_map  # every stage's map numbers its cells alike
        segments = Segments.of(
            [grid_map.cells_of(w.positions) for w in walks], [w.actions for w in walks], [w.stage for w in walks]
        )
        inverse_actions = None
        here, there = segments.step_cells()
        if self.config.editing == "bidirectional":
            inverse_actions = self.inverse_view.predict(segments.cells[there], segments.cells[here])  # f(s_t+1, s_t)
        step_costs = None
        if self.task.step_cost is not None:  # what each step cost, as the walk observed it (a terrain task)
            step_costs = self.task.step_cost[segments.cells[here], segments.actions]
        edit = edit_walks(
            segments,
            left_grid=np.array([w.left_grid for w in walks]),
            inverse_actions=inverse_actions,
            maps=self.task.maps,
            settings=self.settings,
            rng=self.rng,
            drop_wrong_reverse=self.config.drop_wrong_reverse,
            step_costs=step_costs,
        )
        samples = edit.samples
        self.replay.add(np.stack([samples.stages, samples.cells, samples.goals], 1), samples.actions, samples.returns)
        num_cells = grid_map.width * grid_map.height
        seen = np.zeros(len(walks) * num_cells, dtype=bool)  # each walk's distinct cells, once
        seen[segments.cell_walk() * num_cells + segments.cells] = True
        visited = np.flatnonzero(seen)
        on_stage = segments.stages[visited // num_cells] * num_cells + visited % num_cells
        self.visit_counts += np.bincount(on_stage, minlength=self.visit_counts.size).reshape(self.visit_counts.shape)
        self.stats["edited_episodes"] += len(walks)
        self.stats["reverse_steps"] += edit.reverse_steps
        self.stats["wrong_reverse"] += edit.wrong_reverse
        self.edit_seconds += time.perf_counter() - started

    def __len__(self) -> int:
        """The samples D_s holds."""
        return len(self.replay)

    def pair_coverage(self) -> np.ndarray:
        """(stages, C, C) uint8 over (cell, goal cell) pairs: `HELD` where D_s holds a sample of the pair, plus
        `SHORTEST` where one of them takes a BFS-shortest move (walls count)."""
        num_cells = self.width * self.height
        out = np.zeros((self.task.num_stages, num_cells, num_cells), dtype=np.uint8)
        keys, actions = self.replay.keys[: len(self.replay)], self.replay.actions[: len(self.replay)]
        for stage, grid_map in enumerate(self.task.maps):
            on_stage = keys[:, 0] == stage
            mark_pairs(out[stage], grid_map, keys[on_stage, 1], keys[on_stage, 2], actions[on_stage])
        return out

    def sample(self) -> tuple[np.ndarray, SILBatch]:
        """A batch of D_s and its goal features."""
        batch = self.replay.sample(self.config.subgoal_batch, self.rng)
        grid_map = self.task.grid_map
        pos, goal = grid_map.positions_of(batch.keys[:, 1]), grid_map.positions_of(batch.keys[:, 2])
        features = goal_features(
            pos, goal, self.width, self.height, stages=batch.keys[:, 0], num_stages=self.task.num_stages
        )
        return features, batch

    def update(self) -> dict[str, float]:
        """One SIL update of the sub-goal network on a batch of D_s (numpy, on the network's own tensors)."""
        features, batch = self.sample()
        logits, pi_cache = self.pi.forward(features)
        values, v_cache = self.v.forward(features)
        g_logits, g_values, clipped, policy_loss, value_loss = sil_grads(
            logits,
            values[:, 0],
            batch.actions,
            batch.returns,
            value_coef=self.config.subgoal_value_coef,
            weights=batch.weights,
        )
        grads = self.pi.backward(pi_cache, g_logits)[0] + self.v.backward(v_cache, g_values[:, None])[0]
        self.adam.step(clip_by_global_norm([flat(grads)], self.config.subgoal_max_grad_norm))
        self.replay.update_priorities(batch.indices, clipped)
        self.stats["subgoal_updates"] += 1
        return {"losses/subgoal_policy": policy_loss, "losses/subgoal_value": value_loss}


def stage_visits(task: Task, counts: np.ndarray) -> np.ndarray:
    """(stages, H, W) counts as (H, W) on a one-stage task (the grid), else unchanged."""
    return counts[0] if task.num_stages == 1 else counts
