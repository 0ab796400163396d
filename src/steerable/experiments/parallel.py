"""The experiments' one runner: their settings (`Budget`, a row of each experiment's table), their jobs in
worker processes on this machine or as Ray tasks (`run_all`), the one place experiments fan out, and the
header of what each returns (`results_of`: the machine it ran on, its wall time)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from steerable.errors import InputError, require_extra
from steerable.machine import machine_info

T = TypeVar("T")

Log = Callable[[str], None]
"""Where an experiment says what it is doing: one line at a time."""


class Budget(dict[str, Any]):
    """How big a reproduction is: one row of an experiment's table of settings, its keys read as attributes.
    Plain data: it goes into ``results.json`` as it is and travels to worker processes."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def budget_of(table: dict[str, dict[str, Any]], *, quick: bool, **given: Any) -> Budget:
    """The ``"quick"`` or ``"full"`` row of ``table``, with each setting ``given`` (not None) in its place."""
    return Budget({**table["quick" if quick else "full"], **{k: v for k, v in given.items() if v is not None}})


def results_of(experiment: str, started: float, **data: Any) -> dict[str, Any]:
    """An experiment's ``results.json`` data: its name, where it ran (`machine_info`, unless ``data`` names its
    ``machine``), ``data``, and its wall time since ``started`` (`time.perf_counter`)."""
    import time

    return {"experiment": experiment, "machine": machine_info(), **data, "wall_seconds": time.perf_counter() - started}


SUMMARY_METRICS = ("success_rate", "subgoal_hit_rate", "mean_steps", "mean_optimal_ratio")
"""The numbers of an evaluation's summary that the reproductions keep per seed or trial."""


def over_runs(runs: Sequence[Mapping[str, Any]], keys: Iterable[str]) -> dict[str, list[Any]]:
    """Each of ``keys`` as a list over ``runs``, one value a seed or trial: the summaries' shape."""
    return {key: [run[key] for run in runs] for key in keys}


def runs_of(runs: Iterable[dict[str, Any]], order: str = "seed", **match: Any) -> list[dict[str, Any]]:
    """The runs whose values are those of ``match`` (all of them without it), sorted by ``order``."""
    return sorted((r for r in runs if all(r[k] == v for k, v in match.items())), key=lambda r: r[order])


BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Runner:
    """Where jobs run: ``local``, a pool of ``workers`` processes on this machine, or ``ray``, one Ray task of
    one CPU per job, on the cluster at ``address`` or on a Ray started here (with ``workers`` CPUs) and stopped
    when the jobs are done. Both give the same numbers: every job seeds itself."""

    backend: str = "local"
    workers: int = 2
    address: str | None = None

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise InputError(f"backend is local or ray, got {self.backend!r}")
        if self.workers < 1:
            raise InputError(f"workers must be 1 or more, got {self.workers}")
        if self.address and self.backend != "ray":
            raise InputError("--address names a Ray cluster: it needs --backend ray")

    @classmethod
    def of_flags(cls, backend: str, workers: int, address: str | None) -> Runner:
        """The runner of ``--backend``, ``--workers`` and ``--address``; Ray's extra is checked here."""
        runner = cls(backend, workers, address)
        if runner.backend == "ray":
            require_extra("ray", "ray", "--backend ray")
        return runner


def run_jobs(
    fn: Callable[[Any], T],
    jobs: Sequence[tuple[int, Any]],
    *,
    workers: int = 2,
    on_done: Callable[[int, T], None] = lambda key, result: None,
    runner: Runner | None = None,
    fresh_processes: bool = False,
) -> None:
    """Run ``fn(payload)`` for every ``(key, payload)`` on ``runner`` (default: ``workers`` fresh local worker
    processes), ``on_done(key, result)`` as each finishes (in the order they finish). ``fn`` must be importable
    and its payloads plain data. ``fresh_processes``: a local worker runs one job and is replaced, so that
    what a job measures of its process (its peak memory) is its own."""
    if not jobs:
        return
    runner = runner or Runner(workers=workers)
    if runner.backend == "ray":
        _run_on_ray(fn, jobs, runner, on_done)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("spawn")  # fresh interpreters: no torch state shared through fork
    failure: BaseException | None = None
    workers = max(1, min(runner.workers, len(jobs)))
    per_child = 1 if fresh_processes else None
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, max_tasks_per_child=per_child) as pool:
        futures = {pool.submit(fn, payload): key for key, payload in jobs}
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as err:  # the others still land (a sweep keeps them), then the first error is raised
                failure = failure or err
                continue
            on_done(futures[future], result)
    if failure is not None:
        raise failure


def run_all(
    fn: Callable[[Any], T],
    payloads: Sequence[Any],
    *,
    runner: Runner | None = None,
    workers: int = 2,
    log: Callable[[T], None] = lambda result: None,
    fresh_processes: bool = False,
) -> list[T]:
    """``fn(payload)`` for every payload on ``runner`` (`run_jobs`), the results in the payloads' order;
    ``log(result)`` as each lands."""
    done: dict[int, T] = {}

    def landed(key: int, result: T) -> None:
        done[key] = result
        log(result)

    jobs = list(enumerate(payloads))
    run_jobs(fn, jobs, workers=workers, on_done=landed, runner=runner, fresh_processes=fresh_processes)
    return [done[key] for key, _ in jobs]


def _run_on_ray(
    fn: Callable[[Any], T], jobs: Sequence[tuple[int, Any]], runner: Runner, on_done: Callable[[int, T], None]
) -> None:
    require_extra("ray", "ray", "--backend ray")
    import os

    if not runner.address:  # a local Ray of our own, without tokens (read when ray is imported); a cluster's
        os.environ.setdefault("RAY_AUTH_MODE", "disabled")  # own auth settings are left alone
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        start_ray(runner)
    try:
        task = ray.remote(num_cpus=1)(fn)
        pending = {task.remote(payload): key for key, payload in jobs}
        failure: BaseException | None = None
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                key = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as err:
                    cause = getattr(err, "cause", None)  # bad input in a task is one line here too
                    failure = failure or (InputError(str(cause)) if isinstance(cause, InputError) else err)
                    continue
                on_done(key, result)
        if failure is not None:
            raise failure
    finally:
        if started_here:
            ray.shutdown()


def start_ray(runner: Runner) -> None:
    """``ray.init`` for ``runner``: its cluster, or a local Ray of ``runner.workers`` CPUs on 127.0.0.1 in a
    temporary directory of its own, without the dashboard."""
    import tempfile

    import ray

    if runner.address:
        ray.init(address=runner.address, log_to_driver=False)
        return
    ray.init(
        num_cpus=runner.workers,
        include_dashboard=False,
        log_to_driver=False,
        _node_ip_address="127.0.0.1",  # without tokens, only this machine may reach it
        _temp_dir=tempfile.mkdtemp(prefix="steerable-ray-"),
    )
