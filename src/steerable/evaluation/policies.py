"""Steering by a policy, not a path (docs/protocol.md, Effects): per leg, the move of least expected cost from
wherever the agent stands (`steerable.planning.effects.leg_policy`), over what a run learned ground does.

`ExpectedCostController` is a `steerable.evaluation.controllers.Controller` that acts one step at a time: the policy
covers the cells the leg can need, so a slip lands where it already knows what to do; it solves again when it
lands off them, and when a move it thought open bumps (it learns the move closed, then replans). Over a model
with no slip, no hazard and no one-way cell its policy follows a least-cost path, as A* does.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import GridMap, Pos
from steerable.planning.effects import Effects, LegPolicy, leg_policy


@dataclass
class ExpectedCostController:
    """Acts by the least-expected-cost policy to each goal over ``effects`` (learned, or a world's truth for
    the yardstick), on ``grid_map``'s walls."""

    grid_map: GridMap
    effects: Effects
    shared: dict[Pos, LegPolicy] | None = field(default=None, repr=False)
    """Policies solved already over the same ``effects`` (rollouts share them); left the moment it learns a
    move closed."""
    _policies: dict[Pos, LegPolicy] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.effects.shape != (self.grid_map.height, self.grid_map.width):
            raise InputError(
                f"the model is {self.effects.shape[1]} x {self.effects.shape[0]}, the map {self.grid_map.width} x "
                f"{self.grid_map.height}"
            )
        if self.shared is not None:
            self._policies = self.shared

    @property
    def num_moves(self) -> int:
        return self.effects.moves

    def policy(self, position: Pos, goal: Pos) -> LegPolicy:
        """The leg's policy, solved again where ``position`` is off the cells it covers (on them with no move:
        the goal cannot be reached from there, and solving again would not change that)."""
        found = self._policies.get(goal)
        if found is None or not found.region[position[1], position[0]]:
            found = leg_policy(self.effects, position, goal)
            self._policies[goal] = found
        return found

    def act(self, position: Pos, goal: Pos) -> int:
        action = self.policy(position, goal).act(position)
        if action is None:
            raise InputError(f"{list(goal)} cannot be reached from {list(position)} over what was learned")
        return action

    def plan_ahead(self, position: Pos, goal: Pos) -> np.ndarray | None:
        return None  # where it goes next depends on where the move lands

    def bumped(self, position: Pos, action: int) -> None:
        """A move it thought open stayed put: closed from now on, and every policy solved again."""
        height, width = self.effects.shape
        closed = self.effects.closed if self.effects.closed is not None else np.zeros((8, height, width), bool)
        closed = closed.copy()
        closed[action, position[1], position[0]] = True
        self.effects = replace(self.effects, closed=closed)
        self._policies = {}  # its own from now on: the shared ones were solved over what it knew before
