"""The web API under load (issue 15): steer latency one request at a time, then 200 requests at once, every
answer checked against the expected one. Writes results/bench/web.json (`make benchmarks` puts it in
BENCHMARKS.md).

Usage: python scripts/web_bench.py [RUN]   (default: trains `steerable train grid` into a temporary folder)
Needs the web and test extras (FastAPI, uvicorn, httpx).
"""

from __future__ import annotations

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
from steerable.experiments.machine import machine
from steerable.files import write_json_atomic

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "results" / "bench" / "web.json"
SEQUENTIAL, CONCURRENT = 200, 200
BODY = {
    "run": None,  # filled in by measure(): the served run's id, its folder's name
    "controller": "subgoal",
    "scenarios": {
        "order": "nearest",
        "scenarios": [{"name": "load", "start": [19, 19], "subgoals": [[3, 4], [15, 2], [8, 17]], "target": [0, 0]}],
    },
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def measure(run_dir: Path) -> dict[str, Any]:
    """Serve ``run_dir`` with `steerable serve` in a process of its own (as a user runs it), then measure."""
    BODY["run"] = run_dir.resolve().name
    port = _free_port()
    command = [sys.executable, "-m", "steerable.cli", "serve", str(run_dir), "--port", str(port)]
    server = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    for _ in range(200):
        try:
            httpx.get(f"http://127.0.0.1:{port}/api/runs", timeout=1)
            break
        except httpx.TransportError:
            time.sleep(0.1)
    url = f"http://127.0.0.1:{port}/api/steer"
    try:
        with httpx.Client(timeout=60) as client:
            expected = client.post(url, json=BODY).json()  # also the warm-up
            latencies = []
            for _ in range(SEQUENTIAL):
                began = time.perf_counter()
                answer = client.post(url, json=BODY)
                latencies.append(time.perf_counter() - began)
                assert answer.status_code == 200 and answer.json() == expected

        async def burst() -> tuple[list[float], int, float]:
            async with httpx.AsyncClient(timeout=120, limits=httpx.Limits(max_connections=CONCURRENT)) as client:

                async def one() -> tuple[float, bool]:
                    began = time.perf_counter()
                    answer = await client.post(url, json=BODY)
                    return time.perf_counter() - began, answer.status_code == 200 and answer.json() == expected

                began = time.perf_counter()
                results = await asyncio.gather(*(one() for _ in range(CONCURRENT)))
                return [r[0] for r in results], sum(r[1] for r in results), time.perf_counter() - began

        concurrent, correct, wall = asyncio.run(burst())
    finally:
        server.terminate()
        server.wait(timeout=10)
    scenario = expected["scenarios"][0]
    return {
        "machine": machine(),
        "request": BODY,
        "steps_per_request": scenario["steps"],
        "sequential": {
            "requests": SEQUENTIAL,
            "p50_ms": 1000 * float(np.percentile(latencies, 50)),
            "p99_ms": 1000 * float(np.percentile(latencies, 99)),
        },
        "concurrent": {
            "requests": CONCURRENT,
            "answered_correctly": int(correct),
            "p50_ms": 1000 * float(np.percentile(concurrent, 50)),
            "p99_ms": 1000 * float(np.percentile(concurrent, 99)),
            "wall_seconds": wall,
        },
    }


if __name__ == "__main__":
    if len(sys.argv) > 1:
        results = measure(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory() as folder:
            run = Path(folder) / "run"
            if main(["train", "grid", "--out", str(run)]) != 0:
                sys.exit("training failed")
            results = measure(run)
    write_json_atomic(OUT, results)
    print(json.dumps({k: results[k] for k in ("sequential", "concurrent")}, indent=2))
    print(f"wrote {OUT}")
