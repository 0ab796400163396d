"""Self-imitation learning: the loss, its gradients, and SIL on D for the policy network (`SelfImitation`; the
replay memory itself is `steerable.agent.replay`).

SIL (Oh et al., 2018): ``L = -log pi(a|s) (R - V(s))+ + beta/2 ((R - V(s))+)^2``, with ``(.)+ = max(., 0)``;
only past decisions that did better than the current value estimate are imitated.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812

from steerable.agent.numpy_nets import NumpyActorCritic, distinct_rows, log_prob_grads, sum_rows
from steerable.agent.optimizer import PolicyOptimizer, SharedSubgoalSteps
from steerable.agent.replay import SILBatch, SILReplay
from steerable.config import TrainConfig


class SILLoss(NamedTuple):
    total: torch.Tensor
    policy: torch.Tensor
    value: torch.Tensor
    clipped_advantages: torch.Tensor
    """(B,) ``(R - V)+``, detached: the new priorities."""


def sil_loss(
    logits: torch.Tensor,
    values: torch.Tensor,
    actions: torch.Tensor,
    returns: torch.Tensor,
    *,
    value_coef: float,
    weights: torch.Tensor | None = None,
    max_advantage: float | None = None,
) -> SILLoss:
    """The SIL loss, averaged over the batch (importance-``weights`` optional).

    ``policy = -log pi(a|s) (R - V)+`` with the advantage detached; ``value = 1/2 ((R - V)+)^2``;
    ``total = policy + value_coef * value``. ``max_advantage`` clips ``(R - V)+`` from above, as in the
    reference implementation.
    """
    advantages = (returns - values).clamp(min=0.0)
    if max_advantage is not None:
        advantages = advantages.clamp(max=max_advantage)
    w = torch.ones_like(returns) if weights is None else weights
    log_probs = F.log_softmax(logits, dim=-1).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
    policy = -(log_probs * advantages.detach() * w).mean()
    value = 0.5 * (advantages.pow(2) * w).mean()
    return SILLoss(policy + value_coef * value, policy, value, advantages.detach())


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``R_t = sum_k gamma^(k - t) r_k`` over a finished episode (float32).

    The recursion ``R_t = r_t + gamma R_{t+1}`` in float64. Between nonzero rewards it is repeated
    multiplication by gamma, done as one cumulative product per stretch: the same roundings as step by step,
    without a Python step per step (episodes run to hundreds of steps, rewards are few).
    """
    out = np.zeros(len(rewards), dtype=np.float32)
    running, end = 0.0, len(rewards)  # R_end, and out[end:] is done
    for t in [*np.flatnonzero(rewards)[::-1].tolist(), -1]:
        if end - t > 1 and running:  # steps t + 1 .. end - 1 earn nothing: R = gamma R_next, from end - 1 down
            factors = np.full(end - t - 1, gamma)
            factors[0] *= running
            decayed = np.multiply.accumulate(factors)
            out[t + 1 : end] = decayed[::-1]
            running = float(decayed[-1])
        if t >= 0:
            running = float(rewards[t]) + gamma * running
            out[t] = running
        end = t
    return out


def sil_grads(
    logits: np.ndarray,
    values: np.ndarray,
    actions: np.ndarray,
    returns: np.ndarray,
    *,
    value_coef: float,
    weights: np.ndarray | None = None,
    max_advantage: float | None = None,
    index: np.ndarray | None = None,
    losses: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """`sil_loss` by hand: d total / d logits (U, 4), d total / d values (U,), ``(R - V)+`` (B,), policy and value
    loss (NaN with ``losses=False``: the training loops compute them only on the updates they log).

    ``logits`` and ``values`` hold one row per sample, or with ``index`` (B,) one row per distinct state, each
    sample reading row ``index[i]`` (`steerable.agent.numpy_nets.distinct_rows`); the gradients are then per row,
    summed over its samples. The numpy training loops use it; a test checks it against `sil_loss` under torch's
    autograd.
    """
    n, num_rows = len(actions), len(logits)
    index = np.arange(n) if index is None else index
    diff = returns - values[index]
    advantages = np.maximum(diff, 0.0)
    if max_advantage is not None:
        np.minimum(advantages, max_advantage, out=advantages)
    weighted = advantages if weights is None else advantages * weights
    shifted = logits - logits.max(axis=-1, keepdims=True)
    exp = np.exp(shifted)
    total = exp.sum(axis=-1, keepdims=True)
    probs = exp / total
    policy = value = float("nan")
    if losses:
        chosen = shifted[index, actions] - np.log(total[:, 0])[index]  # log pi(a|s)
        policy = float(-(chosen * weighted).mean())
        value = float(0.5 * (advantages * weighted).mean())
    scale = weighted / n
    g_logits = log_prob_grads(probs, index, actions, scale)
    # The value's gradient flows where torch's clamps let it through, 0 <= R - V <= max_advantage (below 0 the
    # scale is 0 already).
    value_scale = scale if max_advantage is None else scale * (diff <= max_advantage)
    g_values = sum_rows(index, value_scale, num_rows) * np.float32(-value_coef)
    return g_logits.astype(np.float32, copy=False), g_values, advantages.astype(np.float32, copy=False), policy, value


class SelfImitation:
    """SIL on D: the policy network imitates its own past decisions that did better than its value estimate.

    D holds the states, actions and discounted returns of finished episodes that earned a reward (zero-return
    episodes teach SIL nothing once V >= 0). A rollout's episodes go into D together, and each A2C update is
    followed by ``sil_updates`` SIL updates of ``sil_batch`` samples.
    """

    def __init__(self, actor: NumpyActorCritic, policy_in: np.ndarray, config: TrainConfig) -> None:
        self.actor, self.policy_in, self.config = actor, policy_in, config
        self.replay = SILReplay(config.sil_capacity, 1, alpha=config.sil_alpha, beta=config.sil_beta)
        self.pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def store(self, states: np.ndarray, actions: np.ndarray, rewards: np.ndarray) -> None:
        """A finished episode, for D at the next `flush`."""
        if self.config.use_sil and rewards.any():
            self.pending.append((states, actions, discounted_returns(rewards, self.config.gamma)))

    def flush(self) -> None:
        """The stored episodes into D at once: one pass over the sum tree."""
        if self.pending:
            states, actions, returns = (np.concatenate(parts) for parts in zip(*self.pending, strict=True))
            self.replay.add(states[:, None], actions, returns)
            self.pending.clear()

    def update(self, optimizer: PolicyOptimizer, rng: np.random.Generator, *, logs: bool) -> float:
        """SIL's updates after an A2C update; the last one's value loss (0 where none ran, NaN where not logged).

        Their batches are drawn together and their new priorities written together (one pass over the sum tree
        each); each runs the network once per distinct state of its batch.
        """
        config = self.config
        value_loss = 0.0
        if not config.use_sil or len(self.replay) < config.sil_batch // 4:
            return value_loss
        batches = self.replay.sample(config.sil_batch * config.sil_updates, rng)
        new_priorities = []
        for k in range(config.sil_updates):
            part = slice(k * config.sil_batch, (k + 1) * config.sil_batch)
            rows = distinct_rows(batches.keys[part, 0], len(self.policy_in))
            logits, values, _, cache = self.actor.forward(self.policy_in[rows.states])
            g_logits, g_values, clipped, _, value_loss = sil_grads(
                logits,
                values,
                batches.actions[part],
                batches.returns[part],
                value_coef=config.sil_value_coef,
                weights=batches.weights[part],
                max_advantage=1.0,
                index=rows.index,
                losses=logs and k == config.sil_updates - 1,  # the last one's value loss is logged
            )
            optimizer.step_sil(self.actor.backward(cache, g_logits, g_values, None))
            new_priorities.append(clipped)
        self.replay.update_priorities(batches.indices, np.concatenate(new_priorities))
        return value_loss

    def imitate_subgoals(
        self, sample: Callable[[], tuple[np.ndarray, SILBatch]], optimizer: PolicyOptimizer | SharedSubgoalSteps
    ) -> None:
        """The shared ablation, which the paper finds "confused": the policy network also imitates the edited
        sub-goal samples of D_s (``sample`` gives a batch and its goal features), ``sil_updates`` times; with
        ``shared_matched`` at the sub-goal network's value coefficient, on ``optimizer``'s steps."""
        value_coef = self.config.subgoal_value_coef if self.config.shared_matched else self.config.sil_value_coef
        for _ in range(self.config.sil_updates):
            features, batch = sample()
            logits, values, _, cache = self.actor.forward(features)
            g_logits, g_values, _, _, _ = sil_grads(
                logits,
                values,
                batch.actions,
                batch.returns,
                value_coef=value_coef,
                weights=batch.weights,
                losses=False,
            )
            optimizer.step_sil(self.actor.backward(cache, g_logits, g_values, None))

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return self.replay.state()

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.replay.restore(arrays, meta)
