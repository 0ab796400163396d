"""Benchmarks: training throughput and the raw limits beside it. Numbers go to a file, never into a test.

``steerable bench --out DIR`` writes ``DIR/bench.json`` and ``DIR/bench.md`` (the table `BENCHMARKS.md` holds).
"""

from __future__ import annotations

import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from steerable import __version__
from steerable.agent.networks import ActorCritic
from steerable.config import TrainConfig
from steerable.envs.registry import GRID, default_map
from steerable.envs.vector import VectorTask, grid_task
from steerable.experiments.parallel import machine_info
from steerable.seeding import seed_everything
from steerable.training.loop import train

STEER_THRESHOLD = 0.95
"""Time to steer: until this share of grid-26 succeeds."""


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
        "policy_seconds": float(s["policy_seconds"]),
        "edit_seconds": float(s["edit_seconds"]),
        "train_seconds": float(s["train_seconds"]),
        "env_steps_per_second": float(s["env_steps"]) / loop_seconds,
        "end_to_end_env_steps_per_second": float(s["env_steps"]) / float(s["train_seconds"]),
    }


def sb3_throughput(algo: str, *, num_envs: int, timesteps: int) -> float:
    """Env steps/s of Stable-Baselines3's ``algo`` (A2C or PPO, MlpPolicy, defaults) learning Grid-v0."""
    from stable_baselines3 import A2C, PPO
    from stable_baselines3.common.env_util import make_vec_env

    import steerable  # noqa: F401  (registers the envs)

    torch.set_num_threads(1)
    env = make_vec_env("steerable/Grid-v0", n_envs=num_envs, seed=0)
    model = {"a2c": A2C, "ppo": PPO}[algo]("MlpPolicy", env, seed=0, device="cpu", verbose=0)
    started = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    return model.num_timesteps / (time.perf_counter() - started)


class _Clock:
    """Wall time that leaves out the evaluations made along the way."""

    def __init__(self) -> None:
        self.started = time.perf_counter()
        self.paused = 0.0

    def training_seconds(self) -> float:
        return time.perf_counter() - self.started - self.paused


def _steer_check(controller: Any, scenario_set: Any, clock: _Clock) -> tuple[float, float | None]:
    """Success rate and mean steps/optimal on the scenario set; the time it takes is left out of the clock."""
    from steerable.evaluation.protocol import evaluate

    began = time.perf_counter()
    summary = evaluate(controller, scenario_set).summary
    clock.paused += time.perf_counter() - began
    return summary.success_rate, summary.mean_optimal_ratio


def time_to_steer_ours(*, threshold: float, cap_seconds: float, check_every: int) -> dict[str, Any]:
    """Train (sub-goal network interleaved) until it succeeds on ``threshold`` of grid-26, or the cap."""
    from steerable.evaluation.controllers import SubgoalController
    from steerable.evaluation.scenarios import load_scenarios

    grid26 = load_scenarios("grid-26")
    clock = _Clock()
    history: list[tuple[int, float, float, float | None]] = []

    def check(env_steps: int, nets: Any) -> bool:
        rate, ratio = _steer_check(SubgoalController(nets.subgoal, default_map()), grid26, clock)
        history.append((env_steps, clock.training_seconds(), rate, ratio))
        return rate >= threshold or clock.training_seconds() >= cap_seconds

    config = TrainConfig(subgoal_schedule="during", subgoal_updates_after=0, episodes=10**9)
    train(config, default_map(), callback=check, callback_every=check_every)
    return _steer_summary(history, threshold)


def _steer_summary(history: list[tuple[int, float, float, float | None]], threshold: float) -> dict[str, Any]:
    if not history:
        return {
            "reached": False,
            "env_steps": 0,
            "seconds": 0.0,
            "success_rate": 0.0,
            "mean_optimal_ratio": None,
            "checks": [],
        }
    reached = [h for h in history if h[2] >= threshold]
    first = reached[0] if reached else max(history, key=lambda h: h[2])
    return {
        "reached": bool(reached),
        "env_steps": first[0],
        "seconds": first[1],
        "success_rate": first[2],
        "mean_optimal_ratio": first[3],
        "checks": [
            {"env_steps": h[0], "seconds": h[1], "success_rate": h[2], "mean_optimal_ratio": h[3]} for h in history
        ],
    }


@dataclass
class SB3GoalController:
    """An SB3 model trained on GoalGrid-v0 as a controller of the evaluator (same protocol, same scenarios)."""

    model: Any
    grid_map: Any

    def act(self, position: tuple[int, int], goal: tuple[int, int]) -> int:
        here = self.grid_map.normalise(position)
        obs = {"observation": here, "achieved_goal": here.copy(), "desired_goal": self.grid_map.normalise(goal)}
        action, _ = self.model.predict(obs, deterministic=True)
        return int(action)


def time_to_steer_dqn_her(*, threshold: float, cap_seconds: float, check_every: int) -> dict[str, Any]:
    """SB3 DQN + HER on GoalGrid-v0 (random starts and goals), checked on grid-26 through our evaluator."""
    from stable_baselines3 import DQN, HerReplayBuffer
    from stable_baselines3.common.callbacks import BaseCallback

    from steerable.envs.goal_grid import GoalGridEnv
    from steerable.evaluation.scenarios import load_scenarios

    torch.set_num_threads(1)
    grid26 = load_scenarios("grid-26")
    env = GoalGridEnv(random_start=True)
    model = DQN(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=1000,
        exploration_fraction=0.1,
        seed=0,
        device="cpu",
        verbose=0,
    )
    clock = _Clock()
    history: list[tuple[int, float, float, float | None]] = []

    class Check(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % check_every:
                return True
            rate, ratio = _steer_check(SB3GoalController(model, default_map()), grid26, clock)
            history.append((self.num_timesteps, clock.training_seconds(), rate, ratio))
            return not (rate >= threshold or clock.training_seconds() >= cap_seconds)

    # exploration_fraction is of this total: epsilon reaches its floor after 10% of it.
    model.learn(total_timesteps=int(cap_seconds * 2000), callback=Check())
    return (
        _steer_summary(history, threshold)
        if history
        else {"reached": False, "env_steps": 0, "seconds": 0.0, "success_rate": 0.0, "checks": []}
    )


def peak_memory_of_train(episodes: int) -> float:
    """Peak resident memory (MiB) of ``steerable train grid`` in a child process."""
    with tempfile.TemporaryDirectory() as folder:
        command = [
            sys.executable,
            "-m",
            "steerable.cli",
            "train",
            "grid",
            "--out",
            f"{folder}/run",
            "--episodes",
            str(episodes),
        ]
        subprocess.run(command, check=True, capture_output=True)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # Linux reports KiB


def machine() -> dict[str, Any]:
    return {
        **machine_info(),
        "processor": platform.processor() or platform.machine(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "steerable": __version__,
        "torch_threads": torch.get_num_threads(),
    }


ROUNDS = 5
"""Throughput is measured in this many rounds (3 with ``--quick``), ours and each peer in turn, and the medians
reported: this machine's speed drifts by 10-25% within minutes, and a drift between two single runs would show
up in their ratio."""


def throughput_rounds(
    config: TrainConfig, *, sb3_steps: int, ppo_steps: int, rounds: int = ROUNDS
) -> tuple[dict[str, list[float]], list[dict[str, float]]]:
    """Each round: our training run, then SB3 A2C, then SB3 PPO (the same work every round); env steps/s."""
    measured: dict[str, list[float]] = {"steerable": [], "steerable_end_to_end": [], "sb3_a2c": [], "sb3_ppo": []}
    runs = []
    for _ in range(rounds):
        ours = training_throughput(config)
        runs.append(ours)
        measured["steerable"].append(ours["env_steps_per_second"])
        measured["steerable_end_to_end"].append(ours["end_to_end_env_steps_per_second"])
        measured["sb3_a2c"].append(sb3_throughput("a2c", num_envs=config.num_envs, timesteps=sb3_steps))
        measured["sb3_ppo"].append(sb3_throughput("ppo", num_envs=config.num_envs, timesteps=ppo_steps))
    return measured, runs


def run_bench(*, quick: bool) -> dict[str, Any]:
    """Every measurement; ``quick`` shortens each (the same keys)."""
    config = TrainConfig()
    episodes = 3000 if quick else config.episodes
    seconds = 1.0 if quick else 3.0
    sb3_steps = 40_000 if quick else 200_000
    ppo_steps = 20_000 if quick else 100_000
    cap = 45.0 if quick else 300.0
    started = time.perf_counter()
    rounds, runs = throughput_rounds(
        config.replace(episodes=episodes), sb3_steps=sb3_steps, ppo_steps=ppo_steps, rounds=3 if quick else ROUNDS
    )
    median = {name: float(np.median(values)) for name, values in rounds.items()}
    results: dict[str, Any] = {
        "quick": quick,
        "machine": machine(),
        "throughput": {
            **median,
            "env_limit": env_limit(num_envs=config.num_envs, seconds=seconds),
            "forward_limit": forward_limit(num_envs=config.num_envs, hidden=config.hidden, seconds=seconds),
        },
        "throughput_rounds": rounds,
        "training": runs[int(np.argsort(rounds["steerable"])[len(runs) // 2])],  # the median round's run
        "time_to_steer": {
            "threshold": STEER_THRESHOLD,
            "cap_seconds": cap,
            "steerable": time_to_steer_ours(threshold=STEER_THRESHOLD, cap_seconds=cap, check_every=20),
            "sb3_dqn_her": time_to_steer_dqn_her(threshold=STEER_THRESHOLD, cap_seconds=cap, check_every=10_000),
        },
        "memory": {"peak_rss_mib_train_grid": peak_memory_of_train(episodes)},
    }
    t = results["throughput"]
    results["ratios"] = {
        "steerable_over_sb3_a2c": t["steerable"] / t["sb3_a2c"],
        "steerable_over_sb3_ppo": t["steerable"] / t["sb3_ppo"],
    }
    results["seconds"] = time.perf_counter() - started
    return results


def bench_markdown(results: dict[str, Any], *, command: str) -> str:
    m, t = results["machine"], results["throughput"]
    tr = results["training"]
    return "\n".join(
        [
            "# Benchmarks",
            "",
            f"Command: `{command}` ({'quick' if results['quick'] else 'full'}), "
            f"{results['seconds']:.0f} s. Machine: {m['cpus']} CPUs ({m['processor']}), Python {m['python']}, "
            f"torch {m['torch']} ({m['torch_threads']} thread), numpy {m['numpy']}, steerable {m['steerable']}.",
            "",
            "| measurement | value |",
            "|---|---|",
            f"| training throughput: policy network (A2C + SIL + RND), inverse module, editing into D_s | "
            f"{t['steerable']:,.0f} env steps/s |",
            f"| training throughput, end to end (with the sub-goal network's updates) | "
            f"{t['steerable_end_to_end']:,.0f} env steps/s |",
            f"| Stable-Baselines3 A2C, MlpPolicy, {TrainConfig().num_envs} envs | {t['sb3_a2c']:,.0f} env steps/s "
            f"(ours / A2C: {results['ratios']['steerable_over_sb3_a2c']:.2f}) |",
            f"| Stable-Baselines3 PPO, MlpPolicy, {TrainConfig().num_envs} envs | {t['sb3_ppo']:,.0f} env steps/s "
            f"(ours / PPO: {results['ratios']['steerable_over_sb3_ppo']:.2f}) |",
            *_round_rows(results),
            f"| batched env alone (limit) | {t['env_limit']:,.0f} env steps/s |",
            f"| policy forward pass alone, batch of {TrainConfig().num_envs} (limit) | "
            f"{t['forward_limit']:,.0f} samples/s |",
            f"| training run measured (the median round) | {tr['episodes']:,.0f} episodes, "
            f"{tr['env_steps']:,.0f} env steps: policy network {tr['policy_seconds']:.1f} s, editing "
            f"{tr['edit_seconds']:.1f} s, {tr['train_seconds']:.1f} s in all |",
            f"| peak resident memory of `steerable train grid` | "
            f"{results['memory']['peak_rss_mib_train_grid']:,.0f} MiB |",
            *_steer_rows(results["time_to_steer"]),
            "",
            "Throughput: env steps per second of training on `steerable/Grid-v0`, one torch thread each, the same "
            f"number of envs; the median of {_rounds(results)} rounds, ours and each peer in turn (PPO on half "
            "A2C's steps), as this machine's speed drifts within minutes. Time to steer: training wall time "
            "(evaluations left out) and env steps until grid-26 succeeds on the share above, checked through the "
            "same evaluator; SB3 DQN + HER trains on "
            "`steerable/GoalGrid-v0` with random starts and goals, ours on the training task with the sub-goal "
            'network learning alongside (`subgoal_schedule = "during"`).',
            "",
        ]
    )


def _round_rows(results: dict[str, Any]) -> list[str]:
    """Each round's ratios, so that the spread behind the medians shows."""
    rounds = results.get("throughput_rounds", {})
    rows = []
    for peer, label in (("sb3_a2c", "A2C"), ("sb3_ppo", "PPO")):
        if rounds.get("steerable") and rounds.get(peer):
            ratios = ", ".join(f"{a / b:.2f}" for a, b in zip(rounds["steerable"], rounds[peer], strict=True))
            rows.append(f"| ours / {label}, round by round | {ratios} |")
    return rows


def _rounds(results: dict[str, Any]) -> int:
    return len(results.get("throughput_rounds", {}).get("steerable", [])) or 1


def _steer_rows(tts: dict[str, Any]) -> list[str]:
    rows = []
    for key, label in (
        ("steerable", "steerable (sub-goal network, during training)"),
        ("sb3_dqn_her", "Stable-Baselines3 DQN + HER"),
    ):
        r = tts[key]
        ratio = "" if r["mean_optimal_ratio"] is None else f", steps/optimal {r['mean_optimal_ratio']:.3f}"
        if r["reached"]:
            verdict = f"{r['seconds']:.1f} s, {r['env_steps']:,} env steps{ratio}"
        else:
            verdict = (
                f"not reached within {tts['cap_seconds']:.0f} s (best check: {r['success_rate']:.2f} at "
                f"{r['env_steps']:,} env steps)"
            )
        rows.append(f"| time to steer {tts['threshold']:.0%} of grid-26: {label} | {verdict} |")
    return rows


def write_bench(results: dict[str, Any], out: str | Path, *, command: str) -> Path:
    from steerable.files import write_json_atomic, write_text_atomic

    out = Path(out)
    write_json_atomic(out / "bench.json", results)
    return write_text_atomic(out / "bench.md", bench_markdown(results, command=command))
