"""Simulation: the batched env's copies stepped by the policy network, a rollout of T steps at a time, each
episode handed on as it finishes; and the policy network's greedy walk on the training task."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import numpy as np
import torch

from steerable.agent.a2c import RolloutBatch
from steerable.agent.belief import BLOCKED, ENDED, UNTRIED, FrontierRoutes, remember
from steerable.agent.networks import ActorCritic
from steerable.envs.vector import Task, VectorTask
from steerable.subgoals.walks import Trajectory


class Episode(NamedTuple):
    """A finished episode of one env copy: T steps."""

    states: np.ndarray
    """(T,) int64: the state at each step's start."""
    entered: np.ndarray
    """(T,) int64: the cell each step entered."""
    actions: np.ndarray
    """(T,) int64."""
    rewards: np.ndarray
    """(T,) float32, scaled by ``reward_scale``."""
    left_grid: bool
    success: bool
    novel: bool = False
    """It tried a move the exploration's memory had not (`TrainConfig.explore_memory`)."""


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row from softmax(logits), drawn with the numpy generator (so seeding stays in one place)."""
    shifted = logits.astype(np.float64) - logits.max(axis=1, keepdims=True)
    probs = np.exp(shifted)
    cdf = np.cumsum(probs, axis=1)
    draws = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((cdf < draws).sum(axis=1), probs.shape[1] - 1)


class Rollout:
    """``num_envs`` copies of a tabulated task, stepped ``num_steps`` at a time, with the histories of their
    running episodes (states at each step's start, cells entered, actions and rewards).

    Actions are drawn from ``policy_logits`` (B, D) -> (B, 4) of ``policy_in`` (S, D), what the policy network
    sees of each state.
    """

    def __init__(
        self,
        task: Task,
        policy_logits: Callable[[np.ndarray], np.ndarray],
        policy_in: np.ndarray,
        *,
        num_envs: int,
        num_steps: int,
        max_steps: int,
        reward_scale: float,
        memory: bool = False,
    ) -> None:
        self.venv = VectorTask(task, num_envs=num_envs, max_steps=max_steps)
        self.known = np.full((task.num_states, 4), UNTRIED, dtype=np.int64) if memory else None
        """With ``memory``: what every move so far told the agent (`steerable.agent.belief.remember`), shared by
        the copies; each copy walks its route to the frontier, and again when it is done, and the policy acts
        where no route is left."""
        if self.known is not None:  # it knows where the map ends (its position comes scaled by the map's size)
            self.known[task.leaves] = BLOCKED
        self.frontier = FrontierRoutes(task.num_states)
        self.routes: list[list[int]] = [[] for _ in range(num_envs)]
        self.novel = np.zeros(num_envs, dtype=bool)
        """Per copy: its running episode tried a move the memory had not."""
        self.num_cells, self.start_state = task.num_cells, task.start_state
        self.first_visit = np.full(task.num_states, -1, dtype=np.int64)
        """The env steps (all copies' together) before each state was first stood on; -1 never."""
        self.env_steps = 0
        self.explored = False
        """With ``memory``: no move is left to try from the start (the copies share the memory, so nothing
        they can reach is left): exploration is done."""
        self.policy_logits, self.policy_in = policy_logits, policy_in
        self.num_steps, self.reward_scale = num_steps, reward_scale
        self.history: dict[str, np.ndarray] = {
            "states": np.zeros((num_envs, max_steps), dtype=np.int64),
            "entered": np.zeros((num_envs, max_steps), dtype=np.int64),
            "actions": np.zeros((num_envs, max_steps), dtype=np.int64),
            "rewards": np.zeros((num_envs, max_steps), dtype=np.float32),
        }
        self.lengths = np.zeros(num_envs, dtype=np.int64)
        shape = (num_steps, num_envs)
        self.batch = RolloutBatch(
            states=np.zeros(shape, dtype=np.int64),
            next_states=np.zeros(shape, dtype=np.int64),
            actions=np.zeros(shape, dtype=np.int64),
            rewards=np.zeros(shape, dtype=np.float32),
            dones=np.zeros(shape, dtype=np.float32),
            last_states=self.venv.reset(),
            planned=np.zeros(shape, dtype=bool) if memory else None,
        )
        self.first_visit[self.batch.last_states] = 0

    def collect(self, rng: np.random.Generator, *, budget: int) -> Iterator[Episode]:
        """Step every copy ``num_steps`` times with actions drawn from the policy, yielding each episode as it
        ends (at most ``budget``; later ones are dropped); `batch` then holds the rollout.

        An episode is yielded before the next step is taken, so whatever the caller draws from ``rng`` for it
        comes between the steps' draws, in the order it would in a loop written out.
        """
        batch, history, lengths = self.batch, self.history, self.lengths
        rows = np.arange(len(lengths))
        finished = 0
        for step in range(self.num_steps):
            states = self.venv.states  # `step` replaces it, never writes into it
            actions = sample_actions(self.policy_logits(self.policy_in[states]), rng)
            if self.known is not None and batch.planned is not None:
                batch.planned[step] = self._planned(states, actions)
            out = self.venv.step(actions)
            self.env_steps += len(states)
            if self.known is not None:
                self.novel |= self.known[states, actions] == UNTRIED
                same_group = out.states // self.num_cells == states // self.num_cells
                remember(self.known, states, actions, out.states, out.left_grid | (out.states == states), same_group)
                self.known[out.states[out.success]] = ENDED
            new = self.first_visit[out.states] < 0
            self.first_visit[out.states[new]] = self.env_steps
            batch.states[step], batch.next_states[step], batch.actions[step] = states, out.states, actions
            rewards = out.rewards * self.reward_scale
            batch.rewards[step] = rewards
            done = out.terminated | out.truncated
            batch.dones[step] = done
            for name, values in (("states", states), ("entered", out.entered), ("actions", actions)):
                history[name][rows, lengths] = values
            history["rewards"][rows, lengths] = rewards
            lengths += 1
            for i in done.nonzero()[0]:
                if finished < budget:
                    n = lengths[i]
                    yield Episode(
                        states=history["states"][i, :n].copy(),
                        entered=history["entered"][i, :n].copy(),
                        actions=history["actions"][i, :n].copy(),
                        rewards=history["rewards"][i, :n].copy(),
                        left_grid=bool(out.left_grid[i]),
                        success=bool(out.success[i]),
                        novel=bool(self.novel[i]),
                    )
                    finished += 1
                lengths[i] = 0
                self.novel[i] = False
                self.routes[i] = []
        self.batch = batch._replace(last_states=self.venv.states)

    def _planned(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Put each copy's next planned move into ``actions`` (planning a new route where the last is done);
        returns which copies moved by plan."""
        assert self.known is not None
        planned = np.zeros(len(states), dtype=bool)
        for i, state in enumerate(states):
            if not self.routes[i]:
                self.routes[i] = self.frontier.route_to_frontier(self.known, int(state))
                if not self.routes[i] and not self.explored:  # nothing left from here; from the start? (on
                    # key-door a copy past a door cannot go back to what is left before it)
                    self.explored = not self.frontier.route_to_frontier(self.known, self.start_state)
            if self.routes[i]:
                actions[i] = self.routes[i].pop(0)
                planned[i] = True
        return planned

    @property
    def steps_per_rollout(self) -> int:
        return self.batch.states.size

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays: dict[str, np.ndarray] = {f"history/{name}": h for name, h in self.history.items()}
        arrays.update({"lengths": self.lengths, "venv_num_steps": self.venv.num_steps, "venv_states": self.venv.states})
        arrays["first_visit"] = self.first_visit
        if self.known is not None:
            # the routes under way are not kept: a resumed copy lets its policy act
            arrays["known"], arrays["novel"] = self.known, self.novel
        return arrays, {"env_steps": self.env_steps}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        for name, h in self.history.items():
            h[...] = arrays[f"history/{name}"]
        self.lengths[...] = arrays["lengths"]
        self.venv.num_steps[...] = arrays["venv_num_steps"]
        self.venv.states = arrays["venv_states"].copy()
        self.env_steps = int(meta.get("env_steps", 0))
        self.first_visit[...] = arrays.get("first_visit", -1)
        if self.known is not None:
            self.known[...] = arrays["known"]
            self.novel[...] = arrays.get("novel", False)
            self.routes = [[] for _ in self.routes]


def split_stages(task: Task, episode: Episode) -> list[Trajectory]:
    """A finished episode as a `Trajectory` per stage: states ``s_0 .. s_{T-1}`` at each step's start, the cell
    each step entered and the actions. A stage's walk ends on its door (the cell entered), not on the next
    stage's start."""
    states, entered, actions = episode.states, episode.entered, episode.actions
    stages = task.stage_of(states)
    cuts = (np.flatnonzero(stages[1:] != stages[:-1]) + 1).tolist()
    bounds = list(zip([0, *cuts], [*cuts, len(states)], strict=True))
    out = []
    for k, (begin, end) in enumerate(bounds):
        cells = np.concatenate([task.cell_of(states[begin : begin + 1]), entered[begin:end]])
        positions = task.grid_map.positions_of(cells)
        last = k == len(bounds) - 1
        cleared = episode.success if last else True  # every walk but the last went on through its door
        out.append(Trajectory(positions, actions[begin:end], episode.left_grid and last, int(stages[begin]), cleared))
    return out


class TaskRollout(NamedTuple):
    states: list[int]
    """The states visited, from the start (before any move off the grid)."""
    steps: int
    success: bool
    stages_cleared: int


def greedy_task_rollout(policy: ActorCritic, policy_in: np.ndarray, task: Task, *, max_steps: int) -> TaskRollout:
    """The policy network's greedy walk on the training task, as the env plays it, from the start."""
    state, states = task.start_state, [task.start_state]
    for _ in range(max_steps):
        with torch.inference_mode():
            action = int(policy(torch.tensor(policy_in[state][None]))[0][0].argmax())
        if task.leaves[state, action]:
            break
        success = bool(task.success[state, action])
        state = int(task.next_state[state, action])
        states.append(state)
        if success:
            return TaskRollout(states, len(states) - 1, True, task.num_stages)
    return TaskRollout(states, len(states) - 1, False, int(task.stage_of(np.asarray(states)).max()))
