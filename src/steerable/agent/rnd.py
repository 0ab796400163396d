"""Random network distillation (Burda et al., 2018): the intrinsic reward of the policy network's rollouts.

The bonus is the error of a predictor trained to match a frozen random network on the (normalised)
observation. As CleanRL's `ppo_rnd_envpool.py`: the observation normaliser is warmed up on random states, and
the bonus is divided by the running standard deviation of intrinsic returns (the reward forward filter).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from steerable.agent.networks import RND, RunningMeanStd
from steerable.agent.numpy_nets import NumpyMLP, distinct_rows, sum_rows


class Bonus(NamedTuple):
    rewards: np.ndarray
    """(T, N) float32: the normalised intrinsic rewards of the rollout's steps."""
    predictor_grads: list[np.ndarray]
    """Gradients of the predictor's loss (the mean squared error), in `NumpyMLP.params` order."""
    loss: float
    """The predictor's loss before this update (0 where not logged)."""


class IntrinsicReward:
    """RND's bonus for the states a rollout entered, and its predictor's gradient."""

    def __init__(
        self,
        rnd: RND,
        return_rms: RunningMeanStd,
        inputs: np.ndarray,
        *,
        num_envs: int,
        int_gamma: float,
        count_bonus: float = 0.0,
    ) -> None:
        self.rnd, self.return_rms, self.inputs = rnd, return_rms, inputs
        self.predictor, self.target = NumpyMLP(rnd.predictor), NumpyMLP(rnd.target)
        self.int_gamma = int_gamma
        self.reward_filter = np.zeros(num_envs)  # the running discounted intrinsic return of each env copy
        self.count_bonus = count_bonus
        self.counts = np.zeros(len(inputs), dtype=np.int64)  # entries of each state (with ``count_bonus`` on)

    def warm_up(self, num_samples: int, rng: np.random.Generator) -> None:
        """Start the observation normaliser from random states (a random policy's observations)."""
        self.rnd.obs_rms.update(self.inputs[rng.integers(len(self.inputs), size=num_samples)])

    def bonus(self, next_states: np.ndarray, *, logs: bool) -> Bonus:
        """Intrinsic rewards of the rollout's steps (T, N) from the states they entered; each distinct state's
        networks run once."""
        num_steps = len(next_states)
        flat_states = next_states.reshape(-1)
        n = len(flat_states)
        rows = distinct_rows(flat_states, len(self.inputs))
        mean = self.rnd.obs_rms.mean.numpy().astype(np.float32)
        std = np.sqrt(self.rnd.obs_rms.var.numpy() + 1e-8).astype(np.float32)
        x = np.clip((self.inputs[rows.states] - mean) / std, -5.0, 5.0).astype(np.float32, copy=False)
        prediction, cache = self.predictor.forward(x)
        error = prediction - self.target.forward(x)[0]
        novelty = (error**2).mean(-1)[rows.index]  # the predictor's error: the bonus, and its loss
        rewards = novelty.reshape(num_steps, -1)
        if self.count_bonus:  # a count bonus on the tabulated state, which no generalisation can wear down
            self.counts += np.bincount(flat_states, minlength=len(self.counts))
            rewards = rewards + self.count_bonus / np.sqrt(self.counts[next_states])
        filtered = np.empty_like(rewards, dtype=np.float64)
        for t in range(num_steps):  # the reward forward filter: normalise by the std of intrinsic returns
            self.reward_filter = self.reward_filter * self.int_gamma + rewards[t]
            filtered[t] = self.reward_filter
        self.return_rms.update(filtered.reshape(-1))
        rewards = (rewards / np.sqrt(self.return_rms.var.item() + 1e-8)).astype(np.float32)
        # d mean(error^2) / d prediction, summed over each state's samples
        per_state = sum_rows(rows.index, np.full(n, 2 / (n * error.shape[1])), len(rows.states))
        grads = list(self.predictor.backward(cache, error * per_state[:, None])[0])
        return Bonus(rewards, grads, float(novelty.mean()) if logs else 0.0)

    def update_normaliser(self, next_states: np.ndarray) -> None:
        """The observation normaliser takes in the rollout's states (after the update, as CleanRL)."""
        self.rnd.obs_rms.update(self.inputs[next_states.reshape(-1)])

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return {"reward_filter": np.asarray(self.reward_filter, dtype=np.float64), "counts": self.counts}, {}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.reward_filter = arrays["reward_filter"].copy()
        if "counts" in arrays:  # checkpoints from before the count bonus have none
            self.counts[...] = arrays["counts"]
