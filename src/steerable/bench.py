"""Benchmarks: training throughput and the raw limits beside it. Numbers go to a file, never into a test.

``steerable bench --out DIR`` writes ``DIR/bench.json`` and ``DIR/bench.md`` (the table `BENCHMARKS.md` holds).
"""

from __future__ import annotations

import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from steerable import __version__
from steerable.config import TrainConfig
from steerable.envs.registry import default_map
from steerable.envs.vector import VectorGrid
from steerable.nets import ActorCritic
from steerable.seeding import seed_everything
from steerable.train import train


def env_limit(*, num_envs: int, seconds: float) -> float:
    """Env steps/s of the batched grid alone, random actions drawn in advance."""
    venv = VectorGrid(default_map(), num_envs=num_envs, max_steps=200, goal_reward=30.0)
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
    """Our whole training loop on the default grid: env steps/s of the policy phase and end to end."""
    result = train(config, default_map())
    s = result.summary
    return {
        "episodes": float(s["episodes"]),
        "env_steps": float(s["env_steps"]),
        "policy_seconds": float(s["policy_seconds"]),
        "train_seconds": float(s["train_seconds"]),
        "policy_env_steps_per_second": float(s["env_steps_per_second"]),
        "end_to_end_env_steps_per_second": float(s["env_steps"]) / float(s["train_seconds"]),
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
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "steerable": __version__,
        "torch_threads": torch.get_num_threads(),
    }


def run_bench(*, quick: bool) -> dict[str, Any]:
    """Every measurement; ``quick`` shortens each (the same keys)."""
    config = TrainConfig()
    episodes = 3000 if quick else config.episodes
    seconds = 1.0 if quick else 3.0
    started = time.perf_counter()
    ours = training_throughput(config.replace(episodes=episodes))
    results: dict[str, Any] = {
        "quick": quick,
        "machine": machine(),
        "throughput": {
            "steerable": ours["policy_env_steps_per_second"],
            "steerable_end_to_end": ours["end_to_end_env_steps_per_second"],
            "env_limit": env_limit(num_envs=config.num_envs, seconds=seconds),
            "forward_limit": forward_limit(num_envs=config.num_envs, hidden=config.hidden, seconds=seconds),
        },
        "training": ours,
        "memory": {"peak_rss_mib_train_grid": peak_memory_of_train(episodes)},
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
            f"| training throughput, policy phase (A2C + SIL + RND + inverse module + editing) | "
            f"{t['steerable']:,.0f} env steps/s |",
            f"| training throughput, end to end (with the sub-goal network's updates) | "
            f"{t['steerable_end_to_end']:,.0f} env steps/s |",
            f"| batched env alone (limit) | {t['env_limit']:,.0f} env steps/s |",
            f"| policy forward pass alone, batch of {TrainConfig().num_envs} (limit) | "
            f"{t['forward_limit']:,.0f} samples/s |",
            f"| training run measured | {tr['episodes']:,.0f} episodes, {tr['env_steps']:,.0f} env steps, "
            f"{tr['train_seconds']:.1f} s |",
            f"| peak resident memory of `steerable train grid` | "
            f"{results['memory']['peak_rss_mib_train_grid']:,.0f} MiB |",
            "",
        ]
    )


def write_bench(results: dict[str, Any], out: str | Path, *, command: str) -> Path:
    from steerable.files import write_json_atomic, write_text_atomic

    out = Path(out)
    write_json_atomic(out / "bench.json", results)
    return write_text_atomic(out / "bench.md", bench_markdown(results, command=command))
