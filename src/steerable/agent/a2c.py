"""A2C for the policy network, with extrinsic and intrinsic (RND) value heads and advantages.

One update per rollout of T steps of N env copies: n-step returns bootstrapped from the states the rollout
ended in, the policy gradient with an entropy bonus, and each value head's squared error. The network runs once
per distinct state of the batch and per-sample gradients are summed by state (`steerable.agent.numpy_nets`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from steerable.agent.numpy_nets import NumpyActorCritic, distinct_rows, log_prob_grads, log_softmax, sum_rows
from steerable.agent.rnd import IntrinsicReward
from steerable.config import TrainConfig


class RolloutBatch(NamedTuple):
    """What A2C learns from: T steps of N env copies, and the states they ended in."""

    states: np.ndarray
    """(T, N) int64: the state each step started in."""
    next_states: np.ndarray
    """(T, N) int64: the state each step entered (RND's input)."""
    actions: np.ndarray
    """(T, N) int64."""
    rewards: np.ndarray
    """(T, N) float32, scaled by ``reward_scale``."""
    dones: np.ndarray
    """(T, N) float32: 1 where the episode ended with the step."""
    last_states: np.ndarray
    """(N,) int64: the states after the last step, that the returns bootstrap from."""
    planned: np.ndarray | None = None
    """(T, N) bool: steps whose action a planner chose, not the policy (`TrainConfig.explore_memory`): the
    policy gradient leaves them out (they were not its samples); the values still learn from them."""


class A2CStep(NamedTuple):
    policy_grads: list[np.ndarray]
    """The policy network's gradients, in `NumpyActorCritic.params` order (the intrinsic head's only with RND)."""
    rnd_grads: list[np.ndarray] | None
    """RND's predictor's gradients (None with RND off)."""
    metrics: dict[str, float]
    """Losses and mean values (empty where not logged)."""


def nstep_returns(
    rewards: np.ndarray, dones: np.ndarray, values: np.ndarray, last_values: np.ndarray, gamma: float
) -> np.ndarray:
    """n-step returns (T, N) bootstrapped from ``last_values``; ``dones[t]`` cuts after step t."""
    keep = gamma * (1.0 - dones)  # gamma, or 0 after a done: the same products as gamma * running * (1 - done)
    returns = np.empty_like(rewards)
    running = last_values
    for t in range(len(rewards) - 1, -1, -1):
        running = returns[t] = rewards[t] + running * keep[t]
    return returns


def policy_gradient_grads(
    logits: np.ndarray,
    actions: np.ndarray,
    advantages: np.ndarray,
    *,
    ent_coef: float,
    index: np.ndarray | None = None,
    losses: bool = True,
) -> tuple[np.ndarray, float, float]:
    """d/d logits of ``-mean(log pi(a) A) - ent_coef * mean(H)``, with the policy loss and mean entropy H (NaN
    with ``losses=False``).

    ``logits`` holds one row per sample, or with ``index`` (B,) one row per distinct state (as `sil_grads`);
    the gradient is then per row, summed over its samples.
    """
    n, num_rows = len(actions), len(logits)
    index = np.arange(n) if index is None else index
    log_probs = log_softmax(logits)
    probs = np.exp(log_probs)
    entropy = -(probs * log_probs).sum(-1)
    share = sum_rows(index, np.ones(n), num_rows) / n  # each row's share of the samples
    grads = log_prob_grads(probs, index, actions, advantages / n)
    grads += ent_coef * probs * (log_probs + entropy[:, None]) * share[:, None]  # dH/dz_k = -p_k (log p_k + H)
    if not losses:
        return grads.astype(np.float32), float("nan"), float("nan")
    pg_loss = float(-(log_probs[index, actions] * advantages).mean())
    return grads.astype(np.float32), pg_loss, float((entropy * share).sum())


class A2C:
    """The policy network's A2C update on a rollout, with RND's bonus as a second advantage when it is on."""

    def __init__(
        self,
        actor: NumpyActorCritic,
        policy_in: np.ndarray,
        config: TrainConfig,
        intrinsic: IntrinsicReward | None,
    ) -> None:
        self.actor, self.policy_in, self.config, self.intrinsic = actor, policy_in, config, intrinsic

    def gradients(self, batch: RolloutBatch, *, logs: bool) -> A2CStep:
        """The gradients of one update (and, with ``logs``, its losses as metrics)."""
        config = self.config
        num_steps, num_envs = batch.states.shape
        states = batch.states.reshape(-1)
        n = len(states)
        rows = distinct_rows(np.concatenate([states, batch.last_states]), len(self.policy_in))
        logits, v_ext_rows, v_int_rows, cache = self.actor.forward(self.policy_in[rows.states])
        index = rows.index[:n]  # the rollout's samples; the rest are the states the returns bootstrap from
        v_ext, last_ext = v_ext_rows[index], v_ext_rows[rows.index[n:]]
        v_int, last_int = v_int_rows[index], v_int_rows[rows.index[n:]]
        num_rows = len(rows.states)
        ext_returns = nstep_returns(
            batch.rewards, batch.dones, v_ext.reshape(num_steps, num_envs), last_ext, config.gamma
        ).reshape(-1)
        ext_error = ext_returns - v_ext
        advantages = config.ext_coef * ext_error
        value_loss = 0.5 * float((ext_error**2).mean()) if logs else 0.0
        g_ext = sum_rows(index, -config.vf_coef * ext_error / n, num_rows)
        g_int, bonus = None, None
        if self.intrinsic is not None:
            bonus = self.intrinsic.bonus(batch.next_states, logs=logs)
            int_dones = batch.dones if config.int_episodic else np.zeros_like(batch.dones)
            int_returns = nstep_returns(
                bonus.rewards, int_dones, v_int.reshape(num_steps, num_envs), last_int, config.int_gamma
            ).reshape(-1)
            int_error = int_returns - v_int
            advantages = advantages + config.int_coef * int_error
            if logs:
                value_loss += 0.5 * float((int_error**2).mean())
            g_int = sum_rows(index, -config.vf_coef * int_error / n, num_rows)
        if batch.planned is not None:
            advantages = np.where(batch.planned.reshape(-1), 0.0, advantages)
        g_logits, pg_loss, entropy = policy_gradient_grads(
            logits,
            batch.actions.reshape(-1),
            advantages.astype(np.float32),
            ent_coef=config.ent_coef,
            index=index,
            losses=logs,
        )
        grads = self.actor.backward(cache, g_logits, g_ext, g_int)
        metrics = {}
        if logs:
            metrics = {
                "losses/policy": pg_loss,
                "losses/value": value_loss,
                "losses/entropy": entropy,
                "losses/rnd": bonus.loss if bonus is not None else 0.0,
                "charts/int_reward": float(bonus.rewards.mean()) if bonus is not None else 0.0,
                "values/ext": float(v_ext.mean()),
                "values/int": float(v_int.mean()),
            }
        return A2CStep(grads, bonus.predictor_grads if bonus is not None else None, metrics)
