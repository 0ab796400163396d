"""A sub-goal network learned from walks alone (the 'after' schedule), by the objective the config names."""

from __future__ import annotations

from collections.abc import Iterable

from steerable.agent.networks import InverseModule, SubgoalCellNet, SubgoalNet, build_subgoal_net
from steerable.config import TrainConfig
from steerable.envs.maps import GridMap
from steerable.envs.vector import Task, as_task
from steerable.seeding import derive_seed, seed_everything
from steerable.subgoals.learner import SubgoalLearner
from steerable.subgoals.paths import PathsSubgoalLearner
from steerable.subgoals.walks import Trajectory

AnySubgoalLearner = SubgoalLearner | PathsSubgoalLearner


def learn_subgoals(
    trajectories: Iterable[Trajectory],
    *,
    inverse: InverseModule,
    config: TrainConfig,
    task: Task | GridMap,
) -> AnySubgoalLearner:
    """A fresh sub-goal network trained from ``trajectories`` alone (the 'after' schedule): SIL on D_s (the
    paper's, ``subgoal_objective = "sil"``) or cross-entropy on the shortest paths of the walks' graph (ours,
    ``"paths"``, the default).

    Seeded from ``config.seed`` on a stream of its own, so variants (forward only, no shaping, other episodes)
    can be learned from one policy run and compared on equal terms.
    """
    task = as_task(task)
    rng = seed_everything(derive_seed(config.seed, "subgoal"), torch_threads=config.torch_threads)
    net = build_subgoal_net(config, task)
    learner: AnySubgoalLearner
    if isinstance(net, SubgoalCellNet):
        learner = PathsSubgoalLearner(net, config, task, inverse, rng)
    else:
        assert isinstance(net, SubgoalNet)
        learner = SubgoalLearner(net, config, task, inverse, rng)
    walks = list(trajectories)
    for begin in range(0, len(walks), 500):  # batches well below D_s's capacity: the FIFO's slots as walk by walk
        learner.add_walks(walks[begin : begin + 500])
    if len(learner.replay):
        for _ in range(config.subgoal_updates_after):
            learner.update()
    return learner
