"""Jobs in worker processes on this machine: the one place experiments fan out (Ray sweeps can replace it)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")


def machine_info() -> dict[str, Any]:
    """Where an experiment ran: CPU count, architecture, Python version (stored with its results)."""
    import os
    import platform

    return {"cpus": os.cpu_count(), "machine": platform.machine(), "python": platform.python_version()}


def run_jobs(
    fn: Callable[[Any], T],
    jobs: Sequence[tuple[int, Any]],
    *,
    workers: int = 2,
    on_done: Callable[[int, T], None] = lambda key, result: None,
) -> None:
    """Run ``fn(payload)`` for every ``(key, payload)`` in fresh worker processes, ``on_done(key, result)`` as
    each finishes (in the order they finish). ``fn`` must be importable and its payloads plain data."""
    if not jobs:
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("spawn")  # fresh interpreters: no torch state shared through fork
    with ProcessPoolExecutor(max_workers=max(1, min(workers, len(jobs))), mp_context=context) as pool:
        futures = {pool.submit(fn, payload): key for key, payload in jobs}
        for future in as_completed(futures):
            on_done(futures[future], future.result())
