"""A sub-goal network learned from walks alone (the 'after' schedule), by the objective the config names."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol

import numpy as np

from steerable.agent.networks import InverseModule, SubgoalCellNet, SubgoalNet, build_subgoal_net
from steerable.config import TrainConfig
from steerable.envs.vector import Task, as_task
from steerable.maps.grid_map import GridMap
from steerable.seeding import derive_seed, seed_everything
from steerable.subgoals.learner import SubgoalLearner
from steerable.subgoals.paths import PathsSubgoalLearner
from steerable.subgoals.walks import Trajectory


class SubgoalLearning(Protocol):
    """What the training loop and the experiments ask of a sub-goal learner, the paper's (`SubgoalLearner`: SIL
    on D_s) or ours (`PathsSubgoalLearner`: the walks' shortest paths)."""

    @property
    def net(self) -> SubgoalNet | SubgoalCellNet:
        """The sub-goal network it trains."""
        ...

    stats: dict[str, int]
    """Counts of what editing did: edited episodes, reverse steps, wrong reverse actions, updates."""
    edit_seconds: float
    """Time spent editing walks into samples."""

    @property
    def visits(self) -> np.ndarray:
        """How often the walks it learned from visited each cell, (stages, H, W) or (H, W)."""
        ...

    def __len__(self) -> int:
        """The samples it holds: nothing to learn from while 0."""
        ...

    def add_walks(self, walks: Sequence[Trajectory]) -> None:
        """Edit ``walks`` into samples (forward, and backward with bi-directional editing)."""
        ...

    def update(self) -> dict[str, float]:
        """One update of the sub-goal network; its losses."""
        ...

    def pair_coverage(self) -> np.ndarray:
        """(stages, C, C): which (cell, goal) pairs its samples hold."""
        ...


def learn_subgoals(
    trajectories: Iterable[Trajectory],
    *,
    inverse: InverseModule,
    config: TrainConfig,
    task: Task | GridMap,
) -> SubgoalLearning:
    """A fresh sub-goal network trained from ``trajectories`` alone (the 'after' schedule): SIL on D_s (the
    paper's, ``subgoal_objective = "sil"``) or cross-entropy on the shortest paths of the walks' graph (ours,
    ``"paths"``, the default).

    Seeded from ``config.seed`` on a stream of its own, so variants (forward only, no shaping, other episodes)
    can be learned from one policy run and compared on equal terms.
    """
    task = as_task(task)
    rng = seed_everything(derive_seed(config.seed, "subgoal"), torch_threads=config.torch_threads)
    net = build_subgoal_net(config, task)
    learner: SubgoalLearning
    if isinstance(net, SubgoalCellNet):
        learner = PathsSubgoalLearner(net, config, task, inverse, rng)
    else:
        assert isinstance(net, SubgoalNet)
        learner = SubgoalLearner(net, config, task, inverse, rng)
    walks = list(trajectories)
    for begin in range(0, len(walks), 500):  # batches well below D_s's capacity: the FIFO's slots as walk by walk
        learner.add_walks(walks[begin : begin + 500])
    if len(learner):
        for _ in range(config.subgoal_updates_after):
            learner.update()
    return learner
