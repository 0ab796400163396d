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
from steerable.experiments.update_bench import update_costs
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
    from steerable.evaluation.scenarios import load_scenarios, random_scenarios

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
    from steerable.evaluation.controllers import SubgoalController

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
class SB3GoalController:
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


def _loop_of(runs: list[dict[str, float]], rounds: dict[str, list[float]]) -> dict[str, float]:
    median = runs[int(np.argsort(rounds["steerable"])[len(runs) // 2])]
    return {"policy_seconds": median["policy_seconds"], "updates": median["updates"]}


def run_bench(*, quick: bool) -> dict[str, Any]:
    """Every measurement; ``quick`` shortens each (the same keys)."""
    config = TrainConfig()
    episodes = 3000 if quick else config.episodes
    seconds = 1.0 if quick else 3.0
    sb3_steps = 40_000 if quick else 200_000
    ppo_steps = 20_000 if quick else 100_000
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
        "time_to_steer": time_to_steer(quick=quick),
        "updates": update_costs(config, seconds=seconds, loop=_loop_of(runs, rounds), rounds=3 if quick else ROUNDS),
        "memory": {"peak_rss_mib_train_grid": peak_memory_of_train(episodes)},
    }
    t = results["throughput"]
    results["ratios"] = {f"steerable_over_{peer}": t["steerable"] / t[peer] for peer in PEERS}
    results["work_per_step"] = work_per_step(config)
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
            *_peer_rows(results),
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
            *_update_rows(results),
            "",
            "Throughput: env steps per second of training on `steerable/Grid-v0`, one torch thread each, the same "
            f"number of envs; the median of {_rounds(results)} rounds, ours and each peer in turn (PPO on half "
            "A2C's steps), as this machine's speed drifts within minutes. The rows on our tabulated env step SB3 "
            "through `steerable.envs.sb3.TaskVecEnv`, the same tables ours steps (tested move for move against "
            "the Python env): their ratio is the learning loops' alone. Time to steer: training wall time "
            "(evaluations left out) and env steps until each set succeeds on the share above, checked through the "
            f"same evaluator every {CHECK_EVERY:,} env steps, for both learners, over seeds 0 to "
            f"{len(results['time_to_steer']['steerable']['runs']) - 1}; the held-out set is `steerable scenarios "
            f"random --count {HELD_OUT['count']} --seed {HELD_OUT['seed']}` on the default grid. SB3 DQN + HER "
            "trains on `steerable/GoalGrid-v0` with random starts and goals, HER's reward design (-1 a step, 0 at "
            "the goal, leaving the grid -100) and our goal features (the position and the offset to the goal in "
            "cells), with the settings the search below found best; ours trains on the training task with the "
            'sub-goal network (the paper\'s SIL) learning alongside (`subgoal_schedule = "during"`).',
            *_search_rows(results["time_to_steer"]),
            *_update_note(results),
            "",
        ]
    )


UPDATE_LABELS = {
    "numpy": "numpy, hand-written gradients (ours)",
    "torch_eager": "torch eager",
    "torch_compile": "torch.compile",
    "torch_func": "torch.func (grad over functional_call)",
}


def _update_rows(results: dict[str, Any]) -> list[str]:
    updates = results.get("updates")
    if not updates:
        return []
    rows = []
    for name, entry in updates["implementations"].items():
        loop = (
            f"; the training loop with it: {entry['projected_loop_seconds']:.1f} s "
            f"({entry['loop_over_numpy']:.2f} x numpy's)"
            if "projected_loop_seconds" in entry
            else ""
        )
        rows.append(
            f"| policy network's update per rollout, {UPDATE_LABELS[name]} | "
            f"{1000 * entry['seconds_per_update']:.2f} ms ({entry['over_numpy']:.2f} x numpy){loop} |"
        )
    return rows


def _update_note(results: dict[str, Any]) -> list[str]:
    updates = results.get("updates")
    if not updates:
        return []
    loop = updates.get("loop", {})
    return [
        "",
        "The update rows: one rollout's update of the policy network (1 A2C step on 128 samples, 4 SIL steps of "
        "512, Adam with clipping after each) on the same batches and initial weights in each implementation "
        "(tests check that torch eager and torch.func move the weights as numpy does), the median of "
        f"{updates['rounds']} rounds once warm; torch.compile's first calls (compilation) took "
        f"{updates['implementations'].get('torch_compile', {}).get('warmup_seconds', float('nan')):.0f} s and are "
        "left out. The loop's time with each is projected from the measured run: its policy-network seconds "
        f"({loop.get('policy_seconds', float('nan')):.1f} s) plus its {loop.get('updates', 0):,.0f} updates times "
        "the difference per update. Numbers are `steerable.experiments.update_bench`'s. " + _update_verdict(updates),
    ]


def _update_verdict(updates: dict[str, Any]) -> str:
    """Whether a torch path comes within 20% of numpy's training loop (the bar for dropping the hand-written
    gradients)."""
    close = [
        UPDATE_LABELS[name]
        for name, entry in updates["implementations"].items()
        if name != "numpy" and entry.get("loop_over_numpy", float("inf")) <= 1.2
    ]
    if close:
        return f"Within 20% of numpy end to end: {', '.join(close)}; the hand-written passes could go."
    best = min(
        (e.get("loop_over_numpy", float("inf")), n) for n, e in updates["implementations"].items() if n != "numpy"
    )
    return (
        f"No torch path comes within 20% of numpy end to end (the closest, {UPDATE_LABELS[best[1]]}, makes the "
        f"loop {best[0]:.2f} x as long), so the hand-written passes stay."
    )


PEERS = {
    "sb3_a2c": "A2C, Python env (DummyVecEnv)",
    "sb3_ppo": "PPO, Python env (DummyVecEnv)",
    "sb3_a2c_table": "A2C, our tabulated env",
    "sb3_ppo_table": "PPO, our tabulated env",
}
"""The SB3 rows: key in the results, label."""


def _peer_rows(results: dict[str, Any]) -> list[str]:
    t, work = results["throughput"], results.get("work_per_step", {})
    num_envs = TrainConfig().num_envs
    rows = []
    if "steerable" in work:
        rows.append(f"| work per env step, ours | {work['steerable']} |")
    for peer, label in PEERS.items():
        if peer not in t:
            continue
        algo = label.split(",")[0]
        rows.append(
            f"| Stable-Baselines3 {label}, MlpPolicy, {num_envs} envs | {t[peer]:,.0f} env steps/s "
            f"(ours / {algo}: {results['ratios'][f'steerable_over_{peer}']:.2f}) |"
        )
    for algo in ("a2c", "ppo"):
        if f"sb3_{algo}" in work:
            rows.append(f"| work per env step, SB3 {algo.upper()} | {work[f'sb3_{algo}']} |")
    return rows


def _round_rows(results: dict[str, Any]) -> list[str]:
    """Each round's ratios, so that the spread behind the medians shows."""
    rounds = results.get("throughput_rounds", {})
    rows = []
    for peer, label in PEERS.items():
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
        ("sb3_dqn_her", "Stable-Baselines3 DQN + HER (the search's best settings)"),
    ):
        for name, entry in tts[key]["summary"].items():
            where = "grid-26" if name == "grid-26" else f"{tts['held_out']['count']} held-out scenarios"
            reached = f"{entry['reached_seeds']} of {entry['seeds']} seeds"
            if entry["seconds"] is None:
                best = ", ".join(f"{r:.2f}" for r in entry["best_success_rates"])
                verdict = f"{reached} within {tts['cap_seconds']:.0f} s (best check per seed: {best})"
            else:
                sec, steps = entry["seconds"], entry["env_steps"]
                verdict = (
                    f"{reached}; median {sec['median']:.1f} s ({sec['min']:.1f}-{sec['max']:.1f}), "
                    f"{steps['median']:,.0f} env steps ({steps['min']:,.0f}-{steps['max']:,.0f})"
                )
            rows.append(f"| time to steer {tts['threshold']:.0%} of {where}: {label} | {verdict} |")
    return rows


def _search_rows(tts: dict[str, Any]) -> list[str]:
    """The DQN + HER search, one row per setting tried."""
    search = tts.get("search")
    if not search:
        return []
    base = ", ".join(f"{k} {v}" for k, v in search["base"].items())
    rows = [
        "",
        f"DQN + HER search (seed 0, grid-26, cap {search['cap_seconds']:.0f} s each, checked every "
        f"{tts['check_every']:,} env steps, so a run stops at its first check past the cap; the best is the "
        f"soonest to 95%; base: {base}):",
        "",
        "| change from the base | grid-26 |",
        "|---|---|",
    ]
    for run in search["runs"]:
        change = ", ".join(f"{k} {v}" for k, v in run["change"].items()) or "(the base)"
        r = run["grid-26"]
        verdict = (
            f"{r['success_rate']:.2f} at {r['env_steps']:,} env steps, {r['seconds']:.1f} s"
            if r["reached"]
            else f"not reached (best {r['success_rate']:.2f} at {r['env_steps']:,} env steps)"
        )
        rows.append(f"| {change} | {verdict} |")
    return rows


def write_bench(results: dict[str, Any], out: str | Path, *, command: str) -> Path:
    from steerable.files import write_json_atomic, write_text_atomic

    out = Path(out)
    write_json_atomic(out / "bench.json", results)
    return write_text_atomic(out / "bench.md", bench_markdown(results, command=command))
