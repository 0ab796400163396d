"""Time to steer for `steerable bench`: wall time and env steps until ours and SB3's DQN + HER steer grid-26
and held-out scenarios through the same evaluator, over seeds; DQN + HER's settings from a small search."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from steerable.config import TrainConfig
from steerable.envs.registry import default_map
from steerable.evaluation.controllers import StepByStep
from steerable.methods.paper.train import train

STEER_THRESHOLD = 0.95
"""Time to steer: until this share of grid-26 succeeds."""


class _Clock:
    """Wall time that leaves out the evaluations made along the way."""

    def __init__(self) -> None:
        self.started = time.perf_counter()
        self.paused = 0.0

    def training_seconds(self) -> float:
        return time.perf_counter() - self.started - self.paused


HELD_OUT = {"count": 40, "seed": 1000}
"""The held-out grid scenarios time to steer is also checked on (`scenarios random --seed 1000`, never tuned on)."""
CHECK_EVERY = 10_240
"""Env steps between two checks of a learner, the same for every learner (80 of our updates)."""


def steer_sets() -> dict[str, Any]:
    from steerable.evaluation.random_scenarios import random_scenarios
    from steerable.evaluation.scenarios import load_scenarios

    return {
        "grid-26": load_scenarios("grid-26"),
        "held_out": random_scenarios(default_map(), count=HELD_OUT["count"], seed=HELD_OUT["seed"]),
    }


class SteerChecks:
    """The checks of one learner: each scenario set through the same evaluator every ``CHECK_EVERY`` env steps,
    the evaluations left out of the clock; done once every set reached ``threshold``, or at the cap."""

    def __init__(self, sets: dict[str, Any], *, threshold: float, cap_seconds: float) -> None:
        self.sets, self.threshold, self.cap_seconds = sets, threshold, cap_seconds
        self.clock = _Clock()
        self.history: list[dict[str, Any]] = []

    def check(self, controller: Any, env_steps: int) -> bool:
        """Evaluate ``controller`` on every set; True when the learner may stop."""
        from steerable.evaluation.protocol import evaluate

        began = time.perf_counter()
        rates = {}
        for name, scenario_set in self.sets.items():
            summary = evaluate(controller, scenario_set).summary
            rates[name] = {"success_rate": summary.success_rate, "mean_optimal_ratio": summary.mean_optimal_ratio}
        self.clock.paused += time.perf_counter() - began
        self.history.append({"env_steps": env_steps, "seconds": self.clock.training_seconds(), "sets": rates})
        reached = all(
            any(h["sets"][name]["success_rate"] >= self.threshold for h in self.history) for name in self.sets
        )
        return reached or self.clock.training_seconds() >= self.cap_seconds

    def summary(self) -> dict[str, Any]:
        """Per set: whether and when (env steps, seconds) it first reached the threshold, else its best check."""
        out: dict[str, Any] = {}
        for name in self.sets:
            checks = [(h["env_steps"], h["seconds"], h["sets"][name]) for h in self.history]
            hits = [c for c in checks if c[2]["success_rate"] >= self.threshold]
            first = hits[0] if hits else max(checks, key=lambda c: c[2]["success_rate"], default=None)
            out[name] = {
                "reached": bool(hits),
                "env_steps": first[0] if first else 0,
                "seconds": first[1] if first else 0.0,
                "success_rate": first[2]["success_rate"] if first else 0.0,
                "mean_optimal_ratio": first[2]["mean_optimal_ratio"] if first else None,
            }
        return {"sets": out, "checks": self.history}


def time_to_steer_ours(*, seed: int, threshold: float, cap_seconds: float, sets: dict[str, Any]) -> dict[str, Any]:
    """Train (the sub-goal network interleaved) until it steers every set at ``threshold``, or the cap."""
    from steerable.methods.paper.controllers import SubgoalController

    checks = SteerChecks(sets, threshold=threshold, cap_seconds=cap_seconds)
    config = TrainConfig(
        seed=seed, subgoal_schedule="during", subgoal_objective="sil", subgoal_updates_after=0, episodes=10**9
    )
    every = CHECK_EVERY // (config.num_steps * config.num_envs)

    def check(env_steps: int, nets: Any) -> bool:
        return checks.check(SubgoalController(nets.subgoal, default_map()), env_steps)

    train(config, default_map(), callback=check, callback_every=every)
    return checks.summary()


@dataclass
class SB3GoalController(StepByStep):
    """An SB3 model trained on GoalGrid-v0 as a controller of the evaluator (same protocol, same scenarios)."""

    model: Any
    grid_map: Any

    def act(self, position: tuple[int, int], goal: tuple[int, int]) -> int:
        here = self.grid_map.normalise(position)
        obs = {"observation": here, "achieved_goal": here.copy(), "desired_goal": self.grid_map.normalise(goal)}
        action, _ = self.model.predict(obs, deterministic=True)
        return int(action)


HER_SCHEDULE_STEPS = 400_000
"""DQN's exploration schedule is a fraction of this many env steps (about the steps 300 s allow here)."""
HER_BASE: dict[str, Any] = {
    # rl-baselines3-zoo's HER settings as the starting point: HER "future" with 4 goals, lr 1e-3, gamma 0.95-0.98,
    # big batches, two hidden layers of 256
    "learning_rate": 1e-3,
    "batch_size": 256,
    "buffer_size": 1_000_000,
    "gamma": 0.98,
    "learning_starts": 1000,
    "target_update_interval": 1000,
    "exploration_fraction": 0.2,
    "exploration_final_eps": 0.05,
    "train_freq": 1,
    "gradient_steps": 1,
    "net_arch": [256, 256],
}
HER_SEARCH: tuple[dict[str, Any], ...] = (
    {},
    {"learning_rate": 5e-4},
    {"learning_rate": 2e-3},
    {"target_update_interval": 250},
    {"target_update_interval": 4000},
    {"exploration_fraction": 0.05},
    {"exploration_fraction": 0.5},
    {"train_freq": 4},
    {"batch_size": 64},
    {"net_arch": [64, 64]},
)
"""The search: one setting changed at a time from `HER_BASE`, each run on seed 0 with the search's cap."""


def dqn_her_model(params: dict[str, Any], *, seed: int) -> Any:
    """SB3 DQN + HER on GoalGrid-v0 (random starts and goals, HER's reward design), seeing the same goal
    features as ours (the position and the offset to the goal in cells, `GoalOffsetExtractor`)."""
    from stable_baselines3 import DQN, HerReplayBuffer

    from steerable.envs.goal_grid import GoalGridEnv
    from steerable.envs.sb3 import GoalOffsetExtractor

    torch.set_num_threads(1)
    grid_map = default_map()
    env = GoalGridEnv(random_start=True, reward="her")
    params = dict(params)
    net_arch = params.pop("net_arch")
    return DQN(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        policy_kwargs={
            "features_extractor_class": GoalOffsetExtractor,
            "features_extractor_kwargs": {"scale": float(max(grid_map.width, grid_map.height) - 1)},
            "net_arch": net_arch,
        },
        seed=seed,
        device="cpu",
        verbose=0,
        **params,
    )


def time_to_steer_dqn_her(
    params: dict[str, Any], *, seed: int, threshold: float, cap_seconds: float, sets: dict[str, Any]
) -> dict[str, Any]:
    """`dqn_her_model` trained until it steers every set at ``threshold`` through our evaluator, or the cap."""
    from stable_baselines3.common.callbacks import BaseCallback

    model = dqn_her_model(params, seed=seed)
    checks = SteerChecks(sets, threshold=threshold, cap_seconds=cap_seconds)

    class Check(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % CHECK_EVERY:
                return True
            return not checks.check(SB3GoalController(model, default_map()), self.num_timesteps)

    model.learn(total_timesteps=HER_SCHEDULE_STEPS, callback=Check())
    return checks.summary()


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": float(np.median(values)), "min": float(min(values)), "max": float(max(values))}


def seeds_summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per set over the seeds: how many reached, and the median and range of seconds and env steps of those."""
    out = {}
    for name in runs[0]["sets"]:
        got = [r["sets"][name] for r in runs if r["sets"][name]["reached"]]
        out[name] = {
            "reached_seeds": len(got),
            "seeds": len(runs),
            "seconds": _spread([g["seconds"] for g in got]) if got else None,
            "env_steps": _spread([float(g["env_steps"]) for g in got]) if got else None,
            "best_success_rates": [r["sets"][name]["success_rate"] for r in runs],
        }
    return out


def time_to_steer(*, quick: bool) -> dict[str, Any]:
    """Ours and DQN + HER over seeds on both sets; DQN + HER's settings from a small search on grid-26."""
    seeds = 1 if quick else 3
    cap = 30.0 if quick else 300.0
    search_cap = 15.0 if quick else 60.0
    sets = steer_sets()
    search = []
    for change in HER_SEARCH[: 2 if quick else None]:
        params = {**HER_BASE, **change}
        result = time_to_steer_dqn_her(
            params, seed=0, threshold=STEER_THRESHOLD, cap_seconds=search_cap, sets={"grid-26": sets["grid-26"]}
        )
        search.append({"change": change, "grid-26": result["sets"]["grid-26"]})

    def score(entry: dict[str, Any]) -> tuple[float, float]:
        r = entry["grid-26"]  # reached first and soonest, else the best success
        return (0.0, r["seconds"]) if r["reached"] else (1.0, -r["success_rate"])

    best = {**HER_BASE, **min(search, key=score)["change"]}
    ours = [time_to_steer_ours(seed=k, threshold=STEER_THRESHOLD, cap_seconds=cap, sets=sets) for k in range(seeds)]
    theirs = [
        time_to_steer_dqn_her(best, seed=k, threshold=STEER_THRESHOLD, cap_seconds=cap, sets=sets) for k in range(seeds)
    ]
    return {
        "threshold": STEER_THRESHOLD,
        "cap_seconds": cap,
        "check_every": CHECK_EVERY,
        "held_out": HELD_OUT,
        "search": {"cap_seconds": search_cap, "base": HER_BASE, "runs": search, "best": best},
        "steerable": {"summary": seeds_summary(ours), "runs": [{"sets": r["sets"]} for r in ours]},
        "sb3_dqn_her": {"summary": seeds_summary(theirs), "runs": [{"sets": r["sets"]} for r in theirs]},
    }
