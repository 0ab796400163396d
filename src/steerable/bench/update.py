"""The policy network's update in numpy (ours, hand-written gradients) against torch eager, ``torch.compile``
and ``torch.func``: the question a maintainer asks of `steerable.agent.numpy_nets`.

One rollout's update is what the training loop does after each rollout of ``num_steps x num_envs`` steps: one
A2C step (policy gradient, entropy, two value heads) and ``sil_updates`` SIL steps of ``sil_batch`` samples,
each followed by Adam with gradient clipping. Every implementation runs the same batches on a network of the
same size and initial weights. The numpy path is the loop's own code (`policy_gradient_grads`, `sil_grads`,
`PolicyOptimizer`), including its one-row-per-distinct-state shortcut; the torch paths run every sample, as a
torch user would write them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812

from steerable.agent.a2c import policy_gradient_grads
from steerable.agent.networks import RND, ActorCritic, InverseModule
from steerable.agent.numpy_nets import NumpyActorCritic, distinct_rows, sum_rows
from steerable.agent.optimizer import PolicyOptimizer
from steerable.agent.sil import sil_grads, sil_loss
from steerable.config import TrainConfig
from steerable.envs.registry import default_map
from steerable.maps.grid_map import tabulate
from steerable.seeding import seed_everything

IMPLEMENTATIONS = ("numpy", "torch_eager", "torch_compile", "torch_func")


class Batches(NamedTuple):
    """One rollout's update data: an A2C batch and ``sil_updates`` SIL batches, as states of the grid."""

    obs: np.ndarray  # (S, 2) the observation of every state
    a2c_states: np.ndarray
    actions: np.ndarray
    advantages: np.ndarray
    ext_returns: np.ndarray
    int_returns: np.ndarray
    sil_states: list[np.ndarray]
    sil_actions: list[np.ndarray]
    sil_returns: list[np.ndarray]
    sil_weights: list[np.ndarray]


def make_batches(config: TrainConfig, rng: np.random.Generator) -> Batches:
    obs = np.array(tabulate(default_map()).obs)  # a writable copy, for torch.from_numpy
    n, b, k = config.num_steps * config.num_envs, config.sil_batch, config.sil_updates

    def states(size: int) -> np.ndarray:
        return rng.integers(len(obs), size=size)

    return Batches(
        obs,
        states(n),
        rng.integers(4, size=n),
        rng.standard_normal(n).astype(np.float32),
        rng.random(n).astype(np.float32),
        rng.random(n).astype(np.float32),
        [states(b) for _ in range(k)],
        [rng.integers(4, size=b) for _ in range(k)],
        [rng.random(b).astype(np.float32) for _ in range(k)],
        [rng.random(b).astype(np.float32) for _ in range(k)],
    )


def _network(config: TrainConfig) -> ActorCritic:
    seed_everything(0)
    return ActorCritic(2, config.hidden)


class Update(NamedTuple):
    run: Callable[[], None]
    """One rollout's update."""
    net: ActorCritic
    """The network it updates."""


def numpy_update(config: TrainConfig, data: Batches) -> Update:
    """The training loop's own update: hand-written gradients and numpy Adam."""
    net = _network(config)
    optimizer = PolicyOptimizer(
        net,
        RND(2, config.rnd_hidden, config.rnd_out),
        InverseModule(2, config.inverse_hidden),
        learning_rate=config.learning_rate,
        max_grad_norm=config.max_grad_norm,
    )
    actor = NumpyActorCritic(net)
    n = len(data.a2c_states)

    def update() -> None:
        rows = distinct_rows(data.a2c_states, len(data.obs))
        logits, v_ext, v_int, cache = actor.forward(data.obs[rows.states])
        ext_error = data.ext_returns - v_ext[rows.index]
        int_error = data.int_returns - v_int[rows.index]
        g_ext = sum_rows(rows.index, -config.vf_coef * ext_error / n, len(rows.states))
        g_int = sum_rows(rows.index, -config.vf_coef * int_error / n, len(rows.states))
        g_logits, _, _ = policy_gradient_grads(
            logits, data.actions, data.advantages, ent_coef=config.ent_coef, index=rows.index, losses=False
        )
        optimizer.step_a2c(actor.backward(cache, g_logits, g_ext, g_int), None, None)
        for states, actions, returns, weights in zip(
            data.sil_states, data.sil_actions, data.sil_returns, data.sil_weights, strict=True
        ):
            rows = distinct_rows(states, len(data.obs))
            logits, values, _, cache = actor.forward(data.obs[rows.states])
            g_logits, g_values, _, _, _ = sil_grads(
                logits,
                values,
                actions,
                returns,
                value_coef=config.sil_value_coef,
                weights=weights,
                max_advantage=1.0,
                index=rows.index,
                losses=False,
            )
            optimizer.step_sil(actor.backward(cache, g_logits, g_values, None))

    return Update(update, net)


class _TorchData(NamedTuple):
    a2c: list[torch.Tensor]
    """Inputs, actions, advantages, extrinsic and intrinsic returns."""
    sil: list[list[torch.Tensor]]
    """Per SIL step: inputs, actions, returns, weights."""


def _torch_data(data: Batches) -> _TorchData:
    obs = torch.from_numpy(data.obs)
    a2c = [
        obs[data.a2c_states],
        torch.from_numpy(data.actions),
        torch.from_numpy(data.advantages),
        torch.from_numpy(data.ext_returns),
        torch.from_numpy(data.int_returns),
    ]
    sil = [
        [obs[s], torch.from_numpy(a), torch.from_numpy(r), torch.from_numpy(w)]
        for s, a, r, w in zip(data.sil_states, data.sil_actions, data.sil_returns, data.sil_weights, strict=True)
    ]
    return _TorchData(a2c, sil)


def _a2c_loss(
    outputs: tuple[torch.Tensor, torch.Tensor, torch.Tensor], batch: list[torch.Tensor], config: TrainConfig
) -> torch.Tensor:
    logits, v_ext, v_int = outputs
    actions, advantages, ext_returns, int_returns = batch[1:]
    log_probs = F.log_softmax(logits, -1)
    entropy = -(log_probs.exp() * log_probs).sum(-1).mean()
    pg = -(log_probs.gather(-1, actions[:, None]).squeeze(-1) * advantages).mean()
    value = 0.5 * (ext_returns - v_ext).pow(2).mean() + 0.5 * (int_returns - v_int).pow(2).mean()
    return pg + config.vf_coef * value - config.ent_coef * entropy


def _sil_total(
    outputs: tuple[torch.Tensor, torch.Tensor, torch.Tensor], batch: list[torch.Tensor], config: TrainConfig
) -> torch.Tensor:
    logits, values, _ = outputs
    actions, returns, weights = batch[1:]
    return sil_loss(
        logits, values, actions, returns, value_coef=config.sil_value_coef, weights=weights, max_advantage=1.0
    ).total


def torch_update(config: TrainConfig, data: Batches, *, mode: str) -> Update:
    """The same update in torch: ``mode`` eager, compile (``torch.compile`` of both losses with their forward
    passes, and of the optimizers' steps) or func (``torch.func.grad`` over ``functional_call``).

    As `PolicyOptimizer`: A2C steps the whole network, clipped together; SIL steps all but the intrinsic value
    head, which keeps its Adam moments apart (two Adams).
    """
    net = _network(config)
    params = list(net.parameters())
    main = [p for name, p in net.named_parameters() if not name.startswith("v_int")]
    main_opt = torch.optim.Adam(main, lr=config.learning_rate, eps=1e-5)
    int_opt = torch.optim.Adam(net.v_int.parameters(), lr=config.learning_rate, eps=1e-5)
    t = _torch_data(data)

    def a2c_loss(batch: list[torch.Tensor]) -> torch.Tensor:
        return _a2c_loss(net(batch[0]), batch, config)

    def sil_total(batch: list[torch.Tensor]) -> torch.Tensor:
        return _sil_total(net(batch[0]), batch, config)

    def step_a2c() -> None:
        main_opt.step()
        int_opt.step()

    def step_sil() -> None:
        main_opt.step()

    if mode == "compile":
        a2c_loss, sil_total = torch.compile(a2c_loss), torch.compile(sil_total)
        step_a2c, step_sil = torch.compile(step_a2c), torch.compile(step_sil)

    if mode == "func":
        from torch.func import functional_call, grad

        names = [name for name, _ in net.named_parameters()]

        def a2c_of(p: dict[str, torch.Tensor], batch: list[torch.Tensor]) -> torch.Tensor:
            return _a2c_loss(functional_call(net, p, (batch[0],)), batch, config)

        def sil_of(p: dict[str, torch.Tensor], batch: list[torch.Tensor]) -> torch.Tensor:
            return _sil_total(functional_call(net, p, (batch[0],)), batch, config)

        a2c_grad, sil_grad = grad(a2c_of), grad(sil_of)

        def apply(grads: dict[str, torch.Tensor], clip: Sequence[torch.Tensor]) -> None:
            for name, p in zip(names, params, strict=True):
                p.grad = grads[name]
            torch.nn.utils.clip_grad_norm_(clip, config.max_grad_norm)

        def func_update() -> None:
            detached = {name: p.detach() for name, p in zip(names, params, strict=True)}
            apply(a2c_grad(detached, t.a2c), params)
            step_a2c()
            for batch in t.sil:
                detached = {name: p.detach() for name, p in zip(names, params, strict=True)}
                apply(sil_grad(detached, batch), main)
                step_sil()

        return Update(func_update, net)

    def update() -> None:
        main_opt.zero_grad()
        int_opt.zero_grad()
        a2c_loss(t.a2c).backward()
        torch.nn.utils.clip_grad_norm_(params, config.max_grad_norm)
        step_a2c()
        for batch in t.sil:
            main_opt.zero_grad()
            sil_total(batch).backward()
            torch.nn.utils.clip_grad_norm_(main, config.max_grad_norm)
            step_sil()

    return Update(update, net)


def build_update(name: str, config: TrainConfig, data: Batches) -> Update:
    if name == "numpy":
        return numpy_update(config, data)
    return torch_update(config, data, mode=name.removeprefix("torch_"))


def time_update(update: Callable[[], None], *, seconds: float, warmup: int = 20) -> dict[str, float]:
    """Seconds per call once warm; the first ``warmup`` calls (compilation included) timed apart."""
    started = time.perf_counter()
    for _ in range(warmup):
        update()
    warm = time.perf_counter() - started
    calls, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        for _ in range(10):
            update()
        calls += 10
    return {"seconds_per_update": (time.perf_counter() - started) / calls, "warmup_seconds": warm}


def update_costs(
    config: TrainConfig,
    *,
    seconds: float,
    loop: dict[str, float] | None = None,
    rounds: int = 3,
    names: tuple[str, ...] = IMPLEMENTATIONS,
) -> dict[str, Any]:
    """Seconds per rollout's update of each implementation (the median of ``rounds``, implementations in turn);
    with ``loop`` (a measured training run: ``policy_seconds``, ``updates``), the loop's time projected with
    each implementation in place of numpy's."""
    torch.set_num_threads(config.torch_threads)
    data = make_batches(config, np.random.default_rng(0))
    updates = {name: build_update(name, config, data) for name in names}
    timings: dict[str, list[dict[str, float]]] = {name: [] for name in names}
    for _ in range(rounds):
        for name, update in updates.items():
            timings[name].append(time_update(update.run, seconds=seconds))
    out: dict[str, Any] = {"rounds": rounds, "implementations": {}}
    for name, rows in timings.items():
        out["implementations"][name] = {
            "seconds_per_update": float(np.median([r["seconds_per_update"] for r in rows])),
            "warmup_seconds": rows[0]["warmup_seconds"],
        }
    base = out["implementations"]["numpy"]["seconds_per_update"]
    for entry in out["implementations"].values():
        entry["over_numpy"] = entry["seconds_per_update"] / base
        if loop:
            projected = loop["policy_seconds"] + loop["updates"] * (entry["seconds_per_update"] - base)
            entry["projected_loop_seconds"] = projected
            entry["loop_over_numpy"] = projected / loop["policy_seconds"]
    if loop:
        out["loop"] = loop
    return out
