"""The cost of running a sweep on Ray rather than on the local process pool: the same sweep on
both backends, its wall time, and each trial's start-up cost (from submitting the sweep's jobs to the trial's
first line of work, in the worker). The two backends' numbers are checked to be the same seed for seed.
Writes results/bench/sweep.json (`make benchmarks` puts it in BENCHMARKS.md).

Usage: python scripts/sweep_bench.py   (needs the ray extra)
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from steerable.experiments.parallel import Runner
from steerable.experiments.sweep import parse_sweep_spec, run_sweep
from steerable.files import write_json_atomic
from steerable.machine import machine

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "bench" / "sweep.json"
SPEC = {
    "task": "grid",
    "seeds": 4,
    "scenarios": ["grid-26"],
    "base": {"episodes": 2000, "subgoal_updates_after": 1000},
    "grid": {"subgoal_objective": ["paths", "sil"]},
}
TIMINGS = ("train_seconds", "seconds", "started_at", "queued_seconds")


def _startup(results: dict) -> dict[str, float]:
    """Per trial, seconds from submission to its start, less the trials ahead of it in the queue: the first
    trial on each worker (the workers' own start-up), and every trial (mean)."""
    trials = sorted(results["trials"], key=lambda t: t["queued_seconds"])
    first = [t["queued_seconds"] for t in trials[:2]]
    return {
        "first_trials_seconds": float(np.mean(first)),
        "trial_seconds": float(np.mean([t["seconds"] for t in trials])),
    }


def measure() -> dict:
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # before ray is imported, which reads it
    import ray

    spec = parse_sweep_spec(SPEC, source="sweep_bench")
    out = {"machine": machine(), "spec": SPEC, "trials": len(spec.settings()) * len(spec.seeds), "backends": {}}
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        local = run_sweep(spec, Path(folder) / "local", runner=Runner(workers=2))
        out["backends"]["local"] = {"wall_seconds": time.perf_counter() - started, **_startup(local)}
        started = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _temp_dir=tempfile.mkdtemp(prefix="ray-"))
        init_seconds = time.perf_counter() - started
        try:
            on_ray = run_sweep(spec, Path(folder) / "ray", runner=Runner("ray", workers=2))
        finally:
            ray.shutdown()
        out["backends"]["ray"] = {
            "wall_seconds": time.perf_counter() - started,
            "init_seconds": init_seconds,
            **_startup(on_ray),
        }
        same = [{k: v for k, v in t.items() if k not in TIMINGS} for t in local["trials"]] == [
            {k: v for k, v in t.items() if k not in TIMINGS} for t in on_ray["trials"]
        ]
        out["same_numbers"] = same
    return out


if __name__ == "__main__":
    results = measure()
    write_json_atomic(OUT, results)
    print(json.dumps(results["backends"], indent=2), "same numbers:", results["same_numbers"])
