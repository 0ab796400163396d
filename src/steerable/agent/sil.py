"""Self-imitation learning: the loss and its gradients (the replay memory D is `steerable.agent.replay`).

SIL (Oh et al., 2018): ``L = -log pi(a|s) (R - V(s))+ + beta/2 ((R - V(s))+)^2``, with ``(.)+ = max(., 0)``;
only past decisions that did better than the current value estimate are imitated.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812

from steerable.agent.numpy_nets import log_prob_grads, sum_rows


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
