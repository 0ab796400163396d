"""Counting and logging: episodes, env steps and updates, the last 100 episodes' outcomes, and the metrics rows
(CleanRL's slash-grouped names), with a progress line for whoever watches."""

from __future__ import annotations

import sys
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

ProgressFn = Callable[[dict[str, float]], None]

METRICS = (
    "global_step",
    "episodes",
    "charts/success_rate",
    "charts/episodic_length",
    "charts/last_stage",
    "charts/sps",
    "losses/policy",
    "losses/value",
    "losses/entropy",
    "losses/rnd",
    "losses/inverse",
    "losses/sil_value",
    "charts/int_reward",
    "values/ext",
    "values/int",
    "inverse/accuracy",
    "charts/coverage",
)
"""The metrics row's columns, in order."""


class TrainingLog:
    """The loop's counters, the outcomes of the last 100 episodes, and the metrics rows logged so far."""

    def __init__(self, *, episodes: int, log_every: int) -> None:
        self.episodes, self.log_every = episodes, log_every
        self.num_episodes = self.global_step = self.update = 0
        self.max_stage = self.cleared_episodes = 0
        self.first_cleared: int | None = None
        self.recent = {name: deque[float](maxlen=100) for name in ("success", "length", "stage")}
        self.metrics: list[dict[str, float]] = []
        self.started = time.perf_counter()

    @property
    def done(self) -> bool:
        return self.num_episodes >= self.episodes

    def episode(self, *, success: bool, length: int, stage: int) -> None:
        """An episode ended, with the last stage it reached."""
        for name, value in (("success", success), ("length", length), ("stage", stage)):
            self.recent[name].append(float(value))
        self.max_stage = max(self.max_stage, stage)
        if success:
            self.cleared_episodes += 1
            self.first_cleared = self.num_episodes if self.first_cleared is None else self.first_cleared
        self.num_episodes += 1

    def logs_now(self) -> bool:
        """Whether the update under way logs a row (losses are metrics only: computed on these updates alone)."""
        return (self.update + 1) % self.log_every == 0 or self.done

    def mean(self, name: str) -> float:
        return float(np.mean(self.recent[name])) if self.recent[name] else 0.0

    def steps_per_second(self) -> float:
        return self.global_step / max(self.elapsed(), 1e-9)

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def record(self, values: dict[str, float]) -> None:
        """A metrics row: the counters and recent outcomes, with ``values`` (losses and the like)."""
        row = {
            "global_step": float(self.global_step),
            "episodes": float(self.num_episodes),
            "charts/success_rate": self.mean("success"),
            "charts/episodic_length": self.mean("length"),
            "charts/last_stage": self.mean("stage"),
            "charts/sps": self.steps_per_second(),
            **values,
        }
        self.metrics.append({name: row[name] for name in METRICS})

    def progress(self) -> dict[str, float]:
        """What a progress bar shows."""
        return {
            "episodes": float(self.num_episodes),
            "success_rate": self.mean("success"),
            "sps": self.steps_per_second(),
            "max_stage": float(self.max_stage),
        }

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {f"recent/{name}": np.array(d, dtype=np.float64) for name, d in self.recent.items()}
        counters: list[int | None] = [self.num_episodes, self.global_step, self.update]
        counters += [self.max_stage, self.cleared_episodes, self.first_cleared]
        return arrays, {"counters": counters, "metrics": self.metrics, "elapsed": self.elapsed()}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        for name, d in self.recent.items():
            d.clear()
            d.extend(arrays[f"recent/{name}"].tolist())
        self.num_episodes, self.global_step, self.update, *rest = meta["counters"]
        self.max_stage, self.cleared_episodes, self.first_cleared = rest
        self.metrics[:] = meta["metrics"]
        self.started = time.perf_counter() - meta["elapsed"]


class ProgressBar:
    """A `ProgressFn` that draws a progress bar on a terminal (episodes, success rate, steps/s); silent in logs
    and pipes. Use it as a context manager: ``with ProgressBar(config.episodes, "train") as bar: train(...,
    progress=bar)``."""

    def __init__(self, total: int, label: str, *, shown: str = "success_rate", shown_as: str = "success") -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=label, unit="ep", disable=not sys.stderr.isatty(), leave=False)
        self.shown, self.shown_as = shown, shown_as

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.close()

    def __call__(self, info: dict[str, float]) -> None:
        self.bar.update(int(info["episodes"]) - self.bar.n)
        self.bar.set_postfix({self.shown_as: f"{info[self.shown]:.2f}", "sps": f"{info['sps']:.0f}"}, refresh=False)


def summary_line(summary: dict[str, Any], *, num_stages: int) -> str:
    """A run's summary in one line: its size and speed, the greedy policy on the training task, the inverse
    module's accuracy."""
    s = summary
    if num_stages == 1:
        outcome = f"policy reaches the target greedily: {'yes' if s['policy_reaches_target'] else 'no'}"
    else:
        outcome = (
            f"greedy policy clears {s['policy_greedy_stages_cleared']} of {num_stages} stages; "
            f"{s['episodes_cleared']} training episodes cleared all"
        )
    return (
        f"trained {s['episodes']} episodes ({s['env_steps']} env steps) in {s['train_seconds']:.1f} s, "
        f"{s['env_steps_per_second']:.0f} env steps/s; {outcome}; inverse module accuracy {s['inverse_accuracy']:.3f}"
    )
