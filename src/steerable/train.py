"""The training loops: the policy network (A2C + SIL + RND) with the inverse module, and the sub-goal network.

`train` reads top to bottom as the paper's Algorithm 1: simulate a batched rollout, store finished episodes in
D (SIL) and, edited in both directions, in D_s; optimise the policy network, the inverse module and (during or
after) the sub-goal network. It returns data (`TrainResult`); writing a run directory is `steerable.runs`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812

from steerable.config import TrainConfig
from steerable.editing import EditSettings, edit_episode
from steerable.envs.maps import GridMap
from steerable.envs.registry import GRID
from steerable.envs.vector import VectorGrid, tabulate
from steerable.nets import GOAL_FEATURE_DIM, RND, ActorCritic, InverseModule, RunningMeanStd, SubgoalNet, goal_features
from steerable.seeding import seed_everything
from steerable.sil import SILReplay, discounted_returns, sil_loss

ProgressFn = Callable[[dict[str, float]], None]


@dataclass
class Networks:
    """Every trained network of a run."""

    policy: ActorCritic
    rnd: RND
    inverse: InverseModule
    subgoal: SubgoalNet
    int_return_rms: RunningMeanStd = field(default_factory=RunningMeanStd)

    def modules(self) -> dict[str, torch.nn.Module]:
        return {
            "policy": self.policy,
            "rnd": self.rnd,
            "inverse": self.inverse,
            "subgoal": self.subgoal,
            "int_return_rms": self.int_return_rms,
        }


def build_networks(config: TrainConfig, grid_map: GridMap) -> Networks:
    """Fresh networks for ``config`` (initialised from torch's global generator: seed first)."""
    return Networks(
        policy=ActorCritic(2, config.hidden),
        rnd=RND(2, config.rnd_hidden, config.rnd_out),
        inverse=InverseModule(2, config.inverse_hidden, diff_scale=max(grid_map.width, grid_map.height) - 1),
        subgoal=SubgoalNet(GOAL_FEATURE_DIM, config.subgoal_hidden),
    )


@dataclass
class TrainResult:
    """What a training run produced: the networks, its metrics rows and a summary."""

    config: TrainConfig
    grid_map: GridMap
    nets: Networks
    metrics: list[dict[str, float]]
    summary: dict[str, Any]
    visits_all: np.ndarray
    """(H, W) visit counts of every training episode."""
    visits_subgoal: np.ndarray
    """(H, W) visit counts of the trajectories behind D_s."""


class TransitionBuffer:
    """A ring of real moving transitions ``(cell, next_cell, action)`` for the inverse module."""

    def __init__(self, capacity: int) -> None:
        self.data = np.zeros((capacity, 3), dtype=np.int64)
        self.size = self.cursor = 0

    def add(self, rows: np.ndarray) -> None:
        rows = rows[-len(self.data) :]
        slots = (self.cursor + np.arange(len(rows))) % len(self.data)
        self.data[slots] = rows
        self.cursor = int((self.cursor + len(rows)) % len(self.data))
        self.size = min(self.size + len(rows), len(self.data))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.data[rng.integers(self.size, size=n)]


def sample_actions(logits: torch.Tensor, rng: np.random.Generator) -> np.ndarray:
    """One action per row from softmax(logits), drawn with the numpy generator (so seeding stays in one place)."""
    probs = torch.softmax(logits, dim=-1).numpy().astype(np.float64)
    cdf = np.cumsum(probs, axis=1)
    draws = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((cdf < draws).sum(axis=1), probs.shape[1] - 1)


def nstep_returns(
    rewards: np.ndarray, dones: np.ndarray, values: np.ndarray, last_values: np.ndarray, gamma: float
) -> np.ndarray:
    """n-step returns (T, N) bootstrapped from ``last_values``; ``dones[t]`` cuts after step t."""
    returns = np.zeros_like(rewards)
    running = last_values
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running * (1.0 - dones[t])
        returns[t] = running
    return returns


class SubgoalLearner:
    """D_s and the sub-goal network's SIL updates."""

    def __init__(self, net: SubgoalNet, config: TrainConfig, grid_map: GridMap) -> None:
        self.net = net
        self.config = config
        self.width, self.height = grid_map.width, grid_map.height
        self.replay = SILReplay(config.subgoal_capacity, 2, alpha=config.subgoal_alpha, beta=config.sil_beta)
        self.optimizer = torch.optim.Adam(net.parameters(), lr=config.subgoal_learning_rate, fused=True)
        self.num_updates = 0

    def add(self, positions: np.ndarray, goals: np.ndarray, actions: np.ndarray, returns: np.ndarray) -> None:
        keys = np.stack([positions[:, 1] * self.width + positions[:, 0], goals[:, 1] * self.width + goals[:, 0]], 1)
        self.replay.add(keys, actions, returns)

    def update(self, rng: np.random.Generator) -> dict[str, float]:
        batch = self.replay.sample(self.config.subgoal_batch, rng)
        pos = np.stack([batch.keys[:, 0] % self.width, batch.keys[:, 0] // self.width], 1)
        goal = np.stack([batch.keys[:, 1] % self.width, batch.keys[:, 1] // self.width], 1)
        logits, values = self.net(torch.from_numpy(goal_features(pos, goal, self.width, self.height)))
        loss = sil_loss(
            logits,
            values,
            torch.from_numpy(batch.actions),
            torch.from_numpy(batch.returns),
            value_coef=self.config.subgoal_value_coef,
            weights=torch.from_numpy(batch.weights),
        )
        self.optimizer.zero_grad()
        loss.total.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.config.max_grad_norm * 10)
        self.optimizer.step()
        self.replay.update_priorities(batch.indices, loss.clipped_advantages.numpy())
        self.num_updates += 1
        return {
            "losses/subgoal_policy": float(loss.policy.detach()),
            "losses/subgoal_value": float(loss.value.detach()),
        }


def train(
    config: TrainConfig,
    grid_map: GridMap,
    *,
    progress: ProgressFn | None = None,
    nets: Networks | None = None,
) -> TrainResult:
    """Train the policy network for ``config.episodes`` episodes and the sub-goal network from D_s.

    ``progress`` is called after every update with episodes done, success rate and steps/s.
    """
    config.validate()
    rng = seed_everything(config.seed, torch_threads=config.torch_threads)
    nets = nets or build_networks(config, grid_map)
    venv = VectorGrid(grid_map, num_envs=config.num_envs, max_steps=config.max_steps, goal_reward=GRID.goal_reward)
    table = tabulate(grid_map)
    obs_of = torch.from_numpy(table.obs.copy())
    width, height = grid_map.width, grid_map.height
    num_envs, num_steps = config.num_envs, config.num_steps

    policy, rnd, inverse = nets.policy, nets.rnd, nets.inverse
    # One optimizer: the inverse module and RND's predictor have their own parameters, so summing their losses
    # into the A2C loss is the same as stepping them apart (Adam is per parameter), at one backward pass.
    params = [*policy.parameters(), *rnd.predictor.parameters(), *inverse.parameters()]
    optimizer = torch.optim.Adam(params, lr=config.learning_rate, eps=1e-5, fused=True)
    sil = SILReplay(config.sil_capacity, 1, alpha=config.sil_alpha, beta=config.sil_beta)
    subgoals = SubgoalLearner(nets.subgoal, config, grid_map)
    edit_settings = EditSettings(
        goals_per_step=config.goals_per_step,
        near_fraction=config.near_fraction,
        near_window=config.near_window,
        gamma=config.gamma,
        subgoal_reward=config.subgoal_reward,
        shaping=config.shaping,
    )
    inverse_train, inverse_holdout = TransitionBuffer(config.inverse_capacity), TransitionBuffer(10_000)
    kept: deque[tuple[np.ndarray, np.ndarray, bool]] = deque(
        maxlen=config.subgoal_last_episodes if config.subgoal_last_episodes else None
    )
    visits_all = np.zeros(width * height, dtype=np.int64)
    reward_filter = np.zeros(num_envs)
    edit_stats = {"reverse_steps": 0, "wrong_reverse": 0, "edited_episodes": 0}

    def edit_into_ds(positions: np.ndarray, actions: np.ndarray, left: bool) -> None:
        inverse_actions = None
        if config.editing == "bidirectional" and len(actions):
            obs = obs_of[positions[:, 1] * width + positions[:, 0]]
            with torch.no_grad():
                inverse_actions = inverse(obs[1:], obs[:-1]).argmax(-1).numpy()
        edit = edit_episode(
            positions,
            actions,
            left_grid=left,
            inverse_actions=inverse_actions,
            grid_map=grid_map,
            settings=edit_settings,
            rng=rng,
            drop_wrong_reverse=config.drop_wrong_reverse,
        )
        subgoals.add(*edit.samples)
        edit_stats["reverse_steps"] += edit.reverse_steps
        edit_stats["wrong_reverse"] += edit.wrong_reverse
        edit_stats["edited_episodes"] += 1

    def finish(cells: np.ndarray, actions: np.ndarray, rewards: np.ndarray, left: bool) -> None:
        visits_all[np.unique(cells)] += 1
        if config.use_sil and rewards.any():  # zero-return episodes teach SIL nothing once V >= 0
            sil.add(cells[:-1, None], actions, discounted_returns(rewards, config.gamma))
        moved = (cells[1:] != cells[:-1]).nonzero()[0]
        rows = np.stack([cells[moved], cells[moved + 1], actions[moved]], 1)
        holdout = rng.random(len(rows)) < config.inverse_holdout
        inverse_holdout.add(rows[holdout])
        inverse_train.add(rows[~holdout])
        if config.editing != "none":
            positions = np.stack([cells % width, cells // width], 1)
            if config.subgoal_schedule == "during" and not config.subgoal_last_episodes:
                edit_into_ds(positions, actions, left)
            else:
                kept.append((positions, actions, left))

    # RND's observation normaliser starts from random-policy observations.
    if config.use_rnd:
        warm_cells = rng.integers(width * height, size=config.obs_norm_warmup * num_steps * num_envs)
        rnd.obs_rms.update(obs_of[warm_cells])

    # Per-copy histories of the running episodes: cells[0 .. length], actions and rewards[0 .. length - 1].
    hist_cells = np.zeros((num_envs, config.max_steps + 1), dtype=np.int64)
    hist_actions = np.zeros((num_envs, config.max_steps), dtype=np.int64)
    hist_rewards = np.zeros((num_envs, config.max_steps), dtype=np.float32)
    lengths = np.zeros(num_envs, dtype=np.int64)
    hist_cells[:, 0] = venv.reset()
    env_index = np.arange(num_envs)
    recent_success: deque[float] = deque(maxlen=100)
    recent_length: deque[float] = deque(maxlen=100)
    metrics: list[dict[str, float]] = []
    num_episodes = global_step = update = 0
    inverse_accuracy = float("nan")
    started = time.perf_counter()
    buf_cells = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_next = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_actions = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_rewards = np.zeros((num_steps, num_envs), dtype=np.float32)
    buf_dones = np.zeros((num_steps, num_envs), dtype=np.float32)

    while num_episodes < config.episodes:
        # --- simulation stage
        for step in range(num_steps):
            cells = venv.cells.copy()
            with torch.inference_mode():
                logits, _, _ = policy(obs_of[cells])
            actions = sample_actions(logits, rng)
            out = venv.step(actions)
            buf_cells[step], buf_next[step], buf_actions[step] = cells, out.cells, actions
            rewards = out.rewards * config.reward_scale
            buf_rewards[step] = rewards
            done = out.terminated | out.truncated
            buf_dones[step] = done
            hist_actions[env_index, lengths] = actions
            hist_rewards[env_index, lengths] = rewards
            lengths += 1
            hist_cells[env_index, lengths] = out.cells
            for i in done.nonzero()[0]:
                if num_episodes < config.episodes:
                    n = lengths[i]
                    finish(
                        hist_cells[i, : n + 1].copy(),
                        hist_actions[i, :n].copy(),
                        hist_rewards[i, :n].copy(),
                        bool(out.left_grid[i]),
                    )
                    recent_success.append(float(out.rewards[i] > 0))
                    recent_length.append(float(n))
                    num_episodes += 1
                lengths[i] = 0
                hist_cells[i, 0] = venv.start_cell
        global_step += num_steps * num_envs

        # --- learning stage: A2C with extrinsic and intrinsic advantages
        obs = obs_of[buf_cells.reshape(-1)]
        next_obs = obs_of[buf_next.reshape(-1)]
        with torch.no_grad():
            _, last_ext, last_int = policy(obs_of[venv.cells])
            _, old_ext, old_int = policy(obs)
        ext_returns = nstep_returns(
            buf_rewards, buf_dones, old_ext.numpy().reshape(num_steps, num_envs), last_ext.numpy(), config.gamma
        )
        if config.use_rnd:
            with torch.no_grad():
                int_rewards = rnd(next_obs).numpy().reshape(num_steps, num_envs)
            filtered = np.empty_like(int_rewards, dtype=np.float64)
            for t in range(num_steps):  # RND's reward forward filter: normalise by the std of intrinsic returns
                reward_filter = reward_filter * config.int_gamma + int_rewards[t]
                filtered[t] = reward_filter
            nets.int_return_rms.update(torch.from_numpy(filtered.reshape(-1)))
            int_rewards = (int_rewards / np.sqrt(nets.int_return_rms.var.item() + 1e-8)).astype(np.float32)
            int_dones = buf_dones if config.int_episodic else np.zeros_like(buf_dones)
            int_returns = nstep_returns(
                int_rewards,
                int_dones,
                old_int.numpy().reshape(num_steps, num_envs),
                last_int.numpy(),
                config.int_gamma,
            )
        logits, v_ext, v_int = policy(obs)
        ext_ret_t = torch.from_numpy(ext_returns.reshape(-1))
        advantages = config.ext_coef * (ext_ret_t - old_ext)
        value_loss = 0.5 * (ext_ret_t - v_ext).pow(2).mean()
        rnd_loss = torch.zeros(())
        if config.use_rnd:
            int_ret_t = torch.from_numpy(int_returns.reshape(-1))
            advantages = advantages + config.int_coef * (int_ret_t - old_int)
            value_loss = value_loss + 0.5 * (int_ret_t - v_int).pow(2).mean()
            rnd_loss = rnd(next_obs).mean()
        log_probs = F.log_softmax(logits, dim=-1)
        chosen = log_probs.gather(-1, torch.from_numpy(buf_actions.reshape(-1, 1))).squeeze(-1)
        entropy = -(log_probs.exp() * log_probs).sum(-1).mean()
        pg_loss = -(chosen * advantages).mean()
        # --- the inverse module, online on real moving transitions
        inv_loss = torch.zeros(())
        if inverse_train.size:
            inv_rows = inverse_train.sample(config.inverse_batch, rng)
            inv_logits = inverse(obs_of[inv_rows[:, 0]], obs_of[inv_rows[:, 1]])
            inv_loss = F.cross_entropy(inv_logits, torch.from_numpy(inv_rows[:, 2]))
        loss = pg_loss + config.vf_coef * value_loss - config.ent_coef * entropy + rnd_loss + inv_loss
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), config.max_grad_norm)  # the A2C gradient alone
        optimizer.step()
        if config.use_rnd:
            rnd.obs_rms.update(next_obs)

        # --- SIL on D: several updates per A2C update; their batches are drawn together and their new
        # priorities written together (one pass over the sum tree each).
        sil_value = 0.0
        if config.use_sil and len(sil) >= config.sil_batch // 4:
            batches = sil.sample(config.sil_batch * config.sil_updates, rng)
            new_priorities = []
            for k in range(config.sil_updates):
                part = slice(k * config.sil_batch, (k + 1) * config.sil_batch)
                logits_b, values_b, _ = policy(obs_of[batches.keys[part, 0]])
                out_loss = sil_loss(
                    logits_b,
                    values_b,
                    torch.from_numpy(batches.actions[part]),
                    torch.from_numpy(batches.returns[part]),
                    value_coef=config.sil_value_coef,
                    weights=torch.from_numpy(batches.weights[part]),
                    max_advantage=1.0,
                )
                # The A2C optimizer: its second-moment estimates keep SIL's small value coefficient small (a
                # separate Adam would rescale SIL's steps to full size, and the value overshot every return).
                optimizer.zero_grad()
                out_loss.total.backward()
                torch.nn.utils.clip_grad_norm_(policy.parameters(), config.max_grad_norm)
                optimizer.step()
                new_priorities.append(out_loss.clipped_advantages.numpy())
            sil.update_priorities(batches.indices, np.concatenate(new_priorities))
            sil_value = float(out_loss.value.detach())

        # --- sub-goal network during policy training
        if config.subgoal_schedule == "during" and len(subgoals.replay) >= config.subgoal_batch:
            for _ in range(config.subgoal_updates_during):
                subgoals.update(rng)

        update += 1
        if update % config.log_every == 0 or num_episodes >= config.episodes:
            inverse_accuracy = holdout_accuracy(inverse, obs_of, inverse_holdout)
            elapsed = time.perf_counter() - started
            row = {
                "global_step": float(global_step),
                "episodes": float(num_episodes),
                "charts/success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
                "charts/episodic_length": float(np.mean(recent_length)) if recent_length else 0.0,
                "charts/sps": global_step / max(elapsed, 1e-9),
                "losses/policy": float(pg_loss.detach()),
                "losses/value": float(value_loss.detach()),
                "losses/entropy": float(entropy.detach()),
                "losses/rnd": float(rnd_loss.detach()),
                "losses/inverse": float(inv_loss.detach()),
                "losses/sil_value": sil_value,
                "charts/int_reward": float(int_rewards.mean()) if config.use_rnd else 0.0,
                "values/ext": float(old_ext.mean()),
                "values/int": float(old_int.mean()),
                "inverse/accuracy": inverse_accuracy,
            }
            metrics.append(row)
        if progress is not None:
            progress(
                {
                    "episodes": float(num_episodes),
                    "success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
                    "sps": global_step / max(time.perf_counter() - started, 1e-9),
                }
            )

    policy_seconds = time.perf_counter() - started
    # --- sub-goal network after (or finishing) policy training, from the episodes kept for D_s
    for positions, actions, left in kept:
        edit_into_ds(positions, actions, left)
    subgoal_started = time.perf_counter()
    if config.editing != "none" and len(subgoals.replay):
        for _ in range(config.subgoal_updates_after):
            subgoals.update(rng)

    visits_subgoal = np.zeros(width * height, dtype=np.int64)
    if config.editing != "none":
        if config.subgoal_schedule == "during" and not config.subgoal_last_episodes:
            visits_subgoal = visits_all.copy()
        for positions, _, _ in kept:
            visits_subgoal[np.unique(positions[:, 1] * width + positions[:, 0])] += 1
    greedy_path, reaches = greedy_rollout(policy, grid_map, max_steps=config.max_steps)
    summary = {
        "policy_reaches_target": reaches,
        "policy_greedy_steps": len(greedy_path) - 1,
        "episodes": num_episodes,
        "env_steps": global_step,
        "updates": update,
        "policy_seconds": policy_seconds,
        "subgoal_seconds": time.perf_counter() - subgoal_started,
        "train_seconds": time.perf_counter() - started,
        "env_steps_per_second": global_step / max(policy_seconds, 1e-9),
        "final_success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
        "inverse_accuracy": holdout_accuracy(inverse, obs_of, inverse_holdout),
        "inverse_holdout_size": inverse_holdout.size,
        "subgoal_samples": len(subgoals.replay),
        "subgoal_updates": subgoals.num_updates,
        **edit_stats,
    }
    return TrainResult(
        config,
        grid_map,
        nets,
        metrics,
        summary,
        visits_all.reshape(height, width),
        visits_subgoal.reshape(height, width),
    )


def holdout_accuracy(inverse: InverseModule, obs_of: torch.Tensor, holdout: TransitionBuffer) -> float:
    """Share of held-out real transitions whose action the inverse module names correctly (NaN if none)."""
    if not holdout.size:
        return float("nan")
    rows = holdout.data[: holdout.size]
    with torch.no_grad():
        predicted = inverse(obs_of[rows[:, 0]], obs_of[rows[:, 1]]).argmax(-1).numpy()
    return float((predicted == rows[:, 2]).mean())


def greedy_rollout(policy: ActorCritic, grid_map: GridMap, *, max_steps: int) -> tuple[list[tuple[int, int]], bool]:
    """The policy network's greedy path from the map's start; whether it reached the target."""
    assert grid_map.start is not None
    pos = grid_map.start
    path = [pos]
    for _ in range(max_steps):
        with torch.inference_mode():
            logits, _, _ = policy(torch.from_numpy(grid_map.normalise(pos))[None])
        pos, left = grid_map.step(pos, int(logits.argmax()))
        if left:
            return path, False
        path.append(pos)
        if pos == grid_map.target:
            return path, True
    return path, False
