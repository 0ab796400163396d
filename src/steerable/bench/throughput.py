"""Throughput for `steerable bench`: our training loop against Stable-Baselines3's A2C and PPO in env steps/s,
measured in rounds, and the raw limits beside it (the batched env alone, the policy network's forward pass)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import torch

from steerable.agent.networks import ActorCritic
from steerable.config import TrainConfig
from steerable.envs.registry import GRID, default_map
from steerable.envs.vector import VectorTask, grid_task
from steerable.methods.paper.train import train
from steerable.seeding import seed_everything
from steerable.words import labels


def env_limit(*, num_envs: int, seconds: float) -> float:
    """Env steps/s of the batched grid alone, random actions drawn in advance."""
    venv = VectorTask(grid_task(default_map(), GRID.goal_reward), num_envs=num_envs, max_steps=GRID.max_steps)
    actions = np.random.default_rng(0).integers(4, size=(1000, num_envs))
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        for row in actions:
            venv.step(row)
        steps += actions.size
    return steps / (time.perf_counter() - started)


def forward_limit(*, num_envs: int, hidden: int, seconds: float) -> float:
    """Samples/s of the policy network's forward pass on a batch of ``num_envs`` observations."""
    seed_everything(0)
    net = ActorCritic(2, hidden)
    obs = torch.rand(num_envs, 2)
    calls, started = 0, time.perf_counter()
    with torch.inference_mode():
        while time.perf_counter() - started < seconds:
            for _ in range(200):
                net(obs)
            calls += 200
    return calls * num_envs / (time.perf_counter() - started)


def training_throughput(config: TrainConfig) -> dict[str, float]:
    """Our whole training loop on the default grid, in env steps/s: the policy network's (A2C + SIL + RND, the
    inverse module) together with editing every episode into D_s; and end to end, with the sub-goal network's
    updates too."""
    result = train(config, default_map())
    s = result.summary
    loop_seconds = float(s["policy_seconds"]) + float(s["edit_seconds"])
    return {
        "episodes": float(s["episodes"]),
        "env_steps": float(s["env_steps"]),
        "updates": float(s["updates"]),
        "policy_seconds": float(s["policy_seconds"]),
        "edit_seconds": float(s["edit_seconds"]),
        "train_seconds": float(s["train_seconds"]),
        "env_steps_per_second": float(s["env_steps"]) / loop_seconds,
        "end_to_end_env_steps_per_second": float(s["env_steps"]) / float(s["train_seconds"]),
    }


SB3_ENVS = ("python", "table")
"""What SB3 steps: the Python env through DummyVecEnv, or our tabulated batched env (`TaskVecEnv`)."""


def sb3_model(algo: str, *, num_envs: int, env: str = "python") -> Any:
    """Stable-Baselines3's ``algo`` (A2C or PPO, MlpPolicy, defaults) on Grid-v0, as ``env`` steps it."""
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.env_util import make_vec_env

    import steerable  # noqa: F401  (registers the envs)

    torch.set_num_threads(1)
    if env == "table":
        from steerable.envs.sb3 import TaskVecEnv

        venv: Any = TaskVecEnv(grid_task(default_map(), GRID.goal_reward), num_envs=num_envs, max_steps=GRID.max_steps)
    else:
        venv = make_vec_env("steerable/Grid-v0", n_envs=num_envs, seed=0)
    return {"a2c": A2C, "ppo": PPO}[algo]("MlpPolicy", venv, seed=0, device="cpu", verbose=0)


def sb3_throughput(algo: str, *, num_envs: int, timesteps: int, env: str = "python") -> float:
    """Env steps/s of `sb3_model` learning for ``timesteps``."""
    model = sb3_model(algo, num_envs=num_envs, env=env)
    started = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    return model.num_timesteps / (time.perf_counter() - started)


def work_per_step(config: TrainConfig) -> dict[str, str]:
    """What each learner does per rollout, beside its throughput: the work behind an env step."""
    rollout = config.num_steps * config.num_envs
    out = {
        "steerable": (
            f"per {rollout} env steps ({config.num_steps} x {config.num_envs} envs): 1 A2C step, "
            f"{config.sil_updates} SIL steps of {config.sil_batch}, 1 RND step, 1 inverse step of "
            f"{config.inverse_batch}, editing of finished episodes into D_s"
        )
    }
    for algo in ("a2c", "ppo"):
        model = sb3_model(algo, num_envs=config.num_envs, env="table")
        steps = model.n_steps * config.num_envs
        if algo == "a2c":
            out["sb3_a2c"] = f"per {steps} env steps ({model.n_steps} x {config.num_envs} envs): 1 gradient step"
        else:
            minibatches = model.n_epochs * -(-steps // model.batch_size)
            out["sb3_ppo"] = (
                f"per {steps:,} env steps ({model.n_steps} x {config.num_envs} envs): {model.n_epochs} epochs of "
                f"minibatches of {model.batch_size}, {minibatches:,} gradient steps"
            )
    return out


ROUNDS = 5
"""Throughput is measured in this many rounds (3 with ``--quick``), ours and each peer in turn, and the medians
reported: this machine's speed drifts by 10-25% within minutes, and a drift between two single runs would show
up in their ratio."""


def throughput_rounds(
    config: TrainConfig, *, sb3_steps: int, ppo_steps: int, rounds: int = ROUNDS
) -> tuple[dict[str, list[float]], list[dict[str, float]]]:
    """Each round: our training run, then SB3 A2C and PPO on the Python env and on our tabulated env (the same
    work every round); env steps/s."""
    measured: dict[str, list[float]] = {"steerable": [], "steerable_end_to_end": []}
    runs = []
    for _ in range(rounds):
        ours = training_throughput(config)
        runs.append(ours)
        measured["steerable"].append(ours["env_steps_per_second"])
        measured["steerable_end_to_end"].append(ours["end_to_end_env_steps_per_second"])
        for env in SB3_ENVS:
            for algo, steps in (("a2c", sb3_steps), ("ppo", ppo_steps)):
                rate = sb3_throughput(algo, num_envs=config.num_envs, timesteps=steps, env=env)
                measured.setdefault(_peer_key(algo, env), []).append(rate)
    return measured, runs


def _peer_key(algo: str, env: str) -> str:
    return f"sb3_{algo}" if env == "python" else f"sb3_{algo}_{env}"


PEERS = labels("bench")["peers"]
"""The SB3 rows: key in the results, label."""
