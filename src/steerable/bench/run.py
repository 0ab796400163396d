"""Benchmarks: training throughput and the raw limits beside it. Numbers go to a file, never into a test.

``steerable bench --out DIR`` writes ``DIR/bench.json`` and ``DIR/bench.md`` (the table `BENCHMARKS.md` holds).
The measurements live beside this entry point: throughput (`steerable.bench.throughput`), time to steer
(`steerable.bench.steer`), the policy network's update (`steerable.bench.update`), the machine
(`steerable.machine.machine`); the markdown is `steerable.bench.tables`'s.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from steerable.bench.steer import time_to_steer
from steerable.bench.tables import bench_markdown
from steerable.bench.throughput import (
    PEERS,
    ROUNDS,
    env_limit,
    forward_limit,
    throughput_rounds,
    work_per_step,
)
from steerable.bench.update import update_costs
from steerable.config import TrainConfig
from steerable.machine import machine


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
    training = runs[int(np.argsort(rounds["steerable"])[len(runs) // 2])]  # the median round's run
    loop = {"policy_seconds": training["policy_seconds"], "updates": training["updates"]}
    results: dict[str, Any] = {
        "quick": quick,
        "machine": machine(),
        "throughput": {
            **median,
            "env_limit": env_limit(num_envs=config.num_envs, seconds=seconds),
            "forward_limit": forward_limit(num_envs=config.num_envs, hidden=config.hidden, seconds=seconds),
        },
        "throughput_rounds": rounds,
        "training": training,
        "time_to_steer": time_to_steer(quick=quick),
        "updates": update_costs(config, seconds=seconds, loop=loop, rounds=3 if quick else ROUNDS),
        "memory": {"peak_rss_mib_train_grid": peak_memory_of_train(episodes)},
    }
    t = results["throughput"]
    results["ratios"] = {f"steerable_over_{peer}": t["steerable"] / t[peer] for peer in PEERS}
    results["work_per_step"] = work_per_step(config)
    results["seconds"] = time.perf_counter() - started
    return results


def write_bench(results: dict[str, Any], out: str | Path, *, command: str) -> Path:
    from steerable.files import write_json_atomic, write_text_atomic

    out = Path(out)
    write_json_atomic(out / "bench.json", results)
    return write_text_atomic(out / "bench.md", bench_markdown(results, command=command))
