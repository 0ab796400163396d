"""Controllers that are networks acting step by step: the paper's sub-goal network and policy network, on the
map they were trained on (torch). The planning controllers, the `Controller` protocol and the oracle are
`steerable.evaluation.controllers`, which needs no torch."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import torch

from steerable.agent.networks import ActorCritic, SubgoalCellNet, SubgoalNet, goal_features, keys_for, takes_cells
from steerable.evaluation.controllers import StepByStep
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.stages import Stage


@dataclass
class SubgoalController(StepByStep):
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
    has_key: bool = False
    """Key-door: the key is held (`KeyAware`; a keyed network reads it)."""

    def took_key(self, door: Pos) -> None:
        self.has_key = True

    def act(self, position: Pos, goal: Pos) -> int:
        features = goal_features(
            np.array([position]),
            np.array([goal]),
            self.grid_map.width,
            self.grid_map.height,
            stages=np.array([self.stage]),
            num_stages=self.num_stages,
            cells=takes_cells(self.net),
            keys=keys_for(self.net, 1, self.has_key),
        )
        with torch.inference_mode():
            logits = self.net(torch.from_numpy(features))[0][0]
        if self.mask_walls:
            blocked = [self.grid_map.step(position, a)[0] == position for a in range(len(logits))]
            if not all(blocked):
                logits = logits.masked_fill(torch.tensor(blocked), float("-inf"))
        return _choose(logits, self.greedy, self.rng)


@dataclass
class PolicyController(StepByStep):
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
