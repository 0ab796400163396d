"""The web API under load, on `steerable serve` in a process of its own (its steering workers
one a core), on 127.0.0.1 only. Writes results/bench/web.json (`make benchmarks` puts it in BENCHMARKS.md):

- steer latency one request at a time, then 500 one-scenario requests at once, every answer checked against
  the expected one;
- fairness: for a minute one client sends the largest request the limits allow (`Limits.max_scenarios`
  scenarios), again and again, while a second sends one-scenario requests every 50 ms: the second's p50 and p99;
- with ``--soak [SECONDS]`` (default 600): mixed requests (1, 5 and 50 scenarios, the run listing, the run's
  page data) for that long, bounded in count too; the server's resident memory (its process and its workers')
  after the first minute and at the end, and every answer that was not a 200.

Usage: python scripts/web_bench.py [RUN] [--soak [SECONDS]]   (default RUN: trains `steerable train grid`)
Needs the web and test extras (FastAPI, uvicorn, httpx).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from steerable.cli import main
from steerable.files import write_json_atomic
from steerable.machine import machine
from steerable.web.app import Limits

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "bench" / "web.json"
SEQUENTIAL, CONCURRENT = 200, 500
FAIR_SECONDS, SMALL_EVERY = 60.0, 0.05
SOAK_MAX_REQUESTS = 200_000
SCENARIO = {"name": "load", "start": [19, 19], "subgoals": [[3, 4], [15, 2], [8, 17]], "target": [0, 0]}


def body(run_id: str, count: int) -> dict[str, Any]:
    """A steer request of ``count`` copies of the 3-sub-goal scenario."""
    scenarios = [{**SCENARIO, "name": f"load-{i}"} for i in range(count)]
    return {"run": run_id, "controller": "subgoal", "scenarios": {"order": "nearest", "scenarios": scenarios}}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def resident_mb(pid: int) -> float:
    """Resident memory of process ``pid`` and of its children (the steering workers), in MB, from /proc."""
    total = 0.0
    pids = [pid]
    for task in Path(f"/proc/{pid}/task").iterdir():
        children = (task / "children").read_text().split() if (task / "children").exists() else []
        pids += [int(c) for c in children]
    for one in pids:
        try:
            for line in Path(f"/proc/{one}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1]) / 1024
        except FileNotFoundError:
            continue
    return total


def percentiles(values: list[float]) -> dict[str, float]:
    return {"p50_ms": 1000 * float(np.percentile(values, 50)), "p99_ms": 1000 * float(np.percentile(values, 99))}


async def fairness(url: str, run_id: str, expected_one: dict[str, Any]) -> dict[str, Any]:
    """One client's largest requests back to back, another's one-scenario requests every `SMALL_EVERY`."""
    largest = body(run_id, Limits().max_scenarios)
    stop = time.perf_counter() + FAIR_SECONDS
    big_seconds: list[float] = []
    small_seconds: list[float] = []
    wrong = 0
    async with httpx.AsyncClient(timeout=120) as big_client, httpx.AsyncClient(timeout=120) as small_client:

        async def big() -> None:
            nonlocal wrong
            while time.perf_counter() < stop:
                began = time.perf_counter()
                answer = await big_client.post(url, json=largest)
                big_seconds.append(time.perf_counter() - began)
                wrong += answer.status_code != 200

        async def small() -> None:
            nonlocal wrong
            await asyncio.sleep(1.0)  # the big client is under way
            while time.perf_counter() < stop:
                began = time.perf_counter()
                answer = await small_client.post(url, json=body(run_id, 1))
                small_seconds.append(time.perf_counter() - began)
                wrong += answer.status_code != 200 or answer.json() != expected_one
                await asyncio.sleep(SMALL_EVERY)

        await asyncio.gather(big(), small())
    return {
        "seconds": FAIR_SECONDS,
        "largest_scenarios": Limits().max_scenarios,
        "large_requests": len(big_seconds),
        "large_mean_seconds": float(np.mean(big_seconds)),
        "small_requests": len(small_seconds),
        "small": percentiles(small_seconds),
        "not_200_or_wrong": wrong,
    }


async def soak(url: str, base: str, run_id: str, pid: int, seconds: float) -> dict[str, Any]:
    """Mixed requests for ``seconds`` (at most `SOAK_MAX_REQUESTS`); memory after a minute and at the end."""
    rng = np.random.default_rng(0)
    stop = time.perf_counter() + seconds
    began = time.perf_counter()
    counts: dict[str, int] = {}
    errors: dict[str, int] = {}
    after_minute: float | None = None
    sizes = (1, 5, 50)
    async with httpx.AsyncClient(timeout=120) as client:

        async def one_client() -> None:
            nonlocal after_minute
            while time.perf_counter() < stop and sum(counts.values()) < SOAK_MAX_REQUESTS:
                kind = str(rng.choice(["steer-1", "steer-5", "steer-50", "runs", "run"], p=[0.5, 0.2, 0.1, 0.1, 0.1]))
                if kind.startswith("steer"):
                    answer = await client.post(url, json=body(run_id, sizes[("1", "5", "50").index(kind[6:])]))
                elif kind == "runs":
                    answer = await client.get(f"{base}api/runs")
                else:
                    answer = await client.get(f"{base}api/runs/{run_id}")
                counts[kind] = counts.get(kind, 0) + 1
                if answer.status_code != 200:
                    errors[str(answer.status_code)] = errors.get(str(answer.status_code), 0) + 1
                if after_minute is None and time.perf_counter() - began >= 60:
                    after_minute = resident_mb(pid)

        await asyncio.gather(*(one_client() for _ in range(4)))
    return {
        "seconds": time.perf_counter() - began,
        "requests": counts,
        "errors": errors,
        "resident_mb_after_a_minute": after_minute,
        "resident_mb_at_the_end": resident_mb(pid),
    }


def measure(run_dir: Path, soak_seconds: float | None) -> dict[str, Any]:
    """Serve ``run_dir`` with `steerable serve` in a process of its own (as a user runs it), then measure."""
    run_id = run_dir.resolve().name
    port = _free_port()
    command = [sys.executable, "-m", "steerable.cli", "serve", str(run_dir), "--port", str(port)]
    server = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    base = f"http://127.0.0.1:{port}/"
    url = f"{base}api/steer"
    for _ in range(600):
        try:
            httpx.get(f"{base}api/runs", timeout=1)
            break
        except httpx.TransportError:
            time.sleep(0.1)
    results: dict[str, Any] = {"machine": machine(), "request": body(run_id, 1)}
    try:
        with httpx.Client(timeout=60) as client:
            expected = client.post(url, json=body(run_id, 1)).json()  # also the warm-up
            latencies = []
            for _ in range(SEQUENTIAL):
                began = time.perf_counter()
                answer = client.post(url, json=body(run_id, 1))
                latencies.append(time.perf_counter() - began)
                assert answer.status_code == 200 and answer.json() == expected
        results["sequential"] = {"requests": SEQUENTIAL, **percentiles(latencies)}

        async def burst() -> tuple[list[float], int, float]:
            async with httpx.AsyncClient(timeout=120, limits=httpx.Limits(max_connections=CONCURRENT)) as client:

                async def one() -> tuple[float, bool]:
                    began = time.perf_counter()
                    answer = await client.post(url, json=body(run_id, 1))
                    return time.perf_counter() - began, answer.status_code == 200 and answer.json() == expected

                began = time.perf_counter()
                answers = await asyncio.gather(*(one() for _ in range(CONCURRENT)))
                return [a[0] for a in answers], sum(a[1] for a in answers), time.perf_counter() - began

        concurrent, correct, wall = asyncio.run(burst())
        results["concurrent"] = {
            "requests": CONCURRENT,
            "answered_correctly": int(correct),
            **percentiles(concurrent),
            "wall_seconds": wall,
        }
        print(json.dumps({k: results[k] for k in ("sequential", "concurrent")}), flush=True)
        results["fairness"] = asyncio.run(fairness(url, run_id, expected))
        print(json.dumps(results["fairness"]), flush=True)
        if soak_seconds:
            results["soak"] = asyncio.run(soak(url, base, run_id, server.pid, soak_seconds))
            print(json.dumps(results["soak"]), flush=True)
    finally:
        server.terminate()
        server.wait(timeout=60)
    results["workers"] = "one a core (the default)"
    results["steps_per_request"] = expected["scenarios"][0]["steps"]
    return results


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", nargs="?", type=Path)
    parser.add_argument("--soak", nargs="?", type=float, const=600.0, metavar="SECONDS")
    args = parser.parse_args()
    if args.run is not None:
        results = measure(args.run, args.soak)
    else:
        with tempfile.TemporaryDirectory() as folder:
            run = Path(folder) / "run"
            if main(["train", "grid", "--out", str(run)]) != 0:
                sys.exit("training failed")
            results = measure(run, args.soak)
    write_json_atomic(OUT, results)
    print(f"wrote {OUT}")
