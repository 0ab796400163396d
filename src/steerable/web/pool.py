"""Steering in worker processes, queued fairly: what ``POST /api/steer`` runs on.

A request is cut into chunks of one scenario each (`split_request`), and the chunks of every request waiting
are taken round robin (`FairQueue`): a worker that finishes a chunk takes the next request's, so a request
of 200 scenarios holds a small one back by at most one scenario a worker, not by its whole length. Each
worker is a process of its own (spawned: no state shared by fork), with its runs, maps and worlds loaded on
first use and kept (`steerable.web.served.Runs`, `Maps`, `Worlds`); the server's event loop only parses, queues
and answers, and one thread a worker hands it chunks over a pipe.

Limits, each named in the answer: a request waits only if fewer than ``max_waiting`` do (else `QueueFullError`,
503 with Retry-After), and must be done within ``time_budget`` seconds (else `OverBudgetError`, 422; a worker
still on one of its chunks then is replaced, so nothing runs on for a request already answered). A worker that
dies in the middle of a chunk (killed, out of memory) fails that request alone (`WorkerDiedError`, 503); a new
worker takes its place and the queue goes on.
"""

from __future__ import annotations

import asyncio
import contextlib
import multiprocessing
import os
import threading
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from steerable.errors import InputError


class QueueFullError(Exception):
    """Too many requests waiting (503, with Retry-After)."""


class OverBudgetError(Exception):
    """A request not done within its time budget (422)."""


class WorkerDiedError(Exception):
    """The worker steering a request's chunk died (503)."""


class ChunkError(Exception):
    """A chunk's own answer was an error: ``status`` and one line."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def split_request(data: Any) -> list[Any]:
    """A steer body as bodies of one scenario each (the same settings, map and run), in order; a body whose
    scenarios are not a list of at least two is one chunk (the worker answers what is wrong with it), and so is
    a body of rollouts: each scenario's chance is seeded by its place in the file, which a chunk would lose."""
    if not isinstance(data, dict) or not isinstance(data.get("scenarios"), dict) or "rollouts" in data:
        return [data]
    listed = data["scenarios"].get("scenarios")
    if not isinstance(listed, list) or len(listed) < 2:
        return [data]
    return [{**data, "scenarios": {**data["scenarios"], "scenarios": [one]}} for one in listed]


def merge_reports(reports: list[Any]) -> dict[str, Any]:
    """The chunks' `EvalReport`s as the one report of the whole request (what ``evaluate --json`` writes); the
    answer of a request of one chunk only (rollouts, a policy) as it came."""
    from steerable.evaluation.results import EvalReport, EvalSummary

    first = reports[0]
    if isinstance(first, dict):  # rollouts, or a policy: one chunk each
        return dict(first)
    if len(reports) == 1:
        return dict(first.to_json())
    rows = [row for report in reports for row in report.scenarios]
    merged = EvalReport(rows, EvalSummary.of(rows), first.controller, first.order, first.source, first.meta)
    return merged.to_json()


@dataclass(eq=False)
class _Request:
    """A request in the queue: its chunks not yet taken, the answers so far, and its future."""

    chunks: deque[tuple[int, Any]]
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future[dict[str, Any]]
    deadline: float
    answers: dict[int, Any] = field(default_factory=dict)
    total: int = 0
    done: bool = False

    def settle(self, result: dict[str, Any] | None = None, error: BaseException | None = None) -> None:
        """Answer the request once (from any thread); later answers are dropped."""
        if self.done:
            return
        self.done = True

        def resolve() -> None:
            if self.future.done():  # the client went away and the request was cancelled
                return
            if error is not None:
                self.future.set_exception(error)
            else:
                self.future.set_result(result or {})

        self.loop.call_soon_threadsafe(resolve)


class FairQueue:
    """The requests waiting, each with its chunks: `take` gives one chunk of each request in turn."""

    def __init__(self, max_waiting: int) -> None:
        self.max_waiting = max_waiting
        self._waiting: deque[_Request] = deque()
        self._ready = threading.Condition()
        self._closed = False

    def put(self, request: _Request) -> None:
        with self._ready:
            if len(self._waiting) >= self.max_waiting:
                raise QueueFullError(f"{self.max_waiting} requests are waiting already: the queue is full")
            self._waiting.append(request)
            self._ready.notify()

    def take(self) -> tuple[_Request, int, Any] | None:
        """The next chunk (its request, its index, its body), waiting for one; None once closed."""
        with self._ready:
            while True:
                while self._waiting and (self._waiting[0].done or not self._waiting[0].chunks):
                    self._waiting.popleft()  # answered already (an error, the budget), or nothing left to hand out
                if self._waiting:
                    request = self._waiting.popleft()
                    index, body = request.chunks.popleft()
                    if request.chunks:
                        self._waiting.append(request)  # its next chunk after every other request's
                    return request, index, body
                if self._closed:
                    return None
                self._ready.wait()

    def close(self) -> None:
        with self._ready:
            self._closed = True
            self._ready.notify_all()


def _worker_main(  # pragma: no cover  (a subprocess)
    conn: Connection, root: str, maps_dir: str | None, worlds_dir: str | None = None, methods: Sequence[str] = ()
) -> None:
    """A worker: the methods its server registered registered again (``methods``, `registered`), then runs,
    maps and worlds loaded on first use, each chunk answered with its report or its error."""
    from steerable.maps.grid_map import GridMap
    from steerable.methods.registry import register_from
    from steerable.planning.bfs import regions
    from steerable.web.served import Maps, Runs, RunUnreadableError, Worlds, answer

    try:
        import torch

        torch.set_num_threads(1)  # the networks are small; the workers are the parallelism
    except ImportError:
        pass
    for where in methods:
        register_from(where)
    try:
        runs = Runs(Path(root))
        maps = Maps(Path(maps_dir) if maps_dir else None)
        worlds = Worlds(Path(worlds_dir) if worlds_dir else None)
    except InputError as err:  # the served folder changed since the server read it (its runs gone)
        conn.send(("failed", str(err)))
        return
    # numba's first load of its compiled code (0.15 s) is paid before the worker says it is ready, not by the
    # first chunk it steers (a fresh worker's first chunk measured 0.2 s; after this, 0.04 s)
    regions(GridMap.open(2, 2))
    conn.send(("ready", os.getpid()))
    while True:
        try:
            body = conn.recv()
        except (EOFError, OSError):
            return
        if body is None:
            return
        try:
            conn.send(("ok", answer(runs, body, maps, worlds)))
        except InputError as err:
            conn.send(("error", 400, str(err)))
        except RunUnreadableError as err:
            conn.send(("error", 422, str(err)))
        except LookupError as err:
            conn.send(("error", 404, str(err.args[0]) if err.args else "not found"))
        except Exception as err:  # one line, never a traceback to the client; the worker goes on
            conn.send(("error", 500, f"internal error: {type(err).__name__}"))


class _Worker:
    """One worker process and the parent's end of its pipe."""

    STARTUP_SECONDS = 120.0

    def __init__(self, context: Any, root: Path, maps_dir: Path | None, worlds_dir: Path | None = None) -> None:
        self.conn, child = context.Pipe()
        folders = (str(root), str(maps_dir) if maps_dir else None, str(worlds_dir) if worlds_dir else None)
        from steerable.methods.registry import registered

        args = (child, *folders, registered())
        self.process = context.Process(target=_worker_main, args=args, daemon=True)
        self.process.start()
        child.close()
        if not self.conn.poll(self.STARTUP_SECONDS):
            self.stop(busy=True)
            raise WorkerDiedError("a steering worker did not start")
        try:
            status, said = self.conn.recv()
        except (EOFError, OSError):
            status, said = "died", "it died as it started"
        if status != "ready":
            self.stop(busy=True)
            raise WorkerDiedError(f"no steering worker could start: {said}")
        self.pid = said

    def steer(self, body: Any, deadline: float) -> Any:
        """The worker's reply to ``body``; `WorkerDiedError` if it dies, `OverBudgetError` past ``deadline``."""
        try:
            self.conn.send(body)
            while not self.conn.poll(0.05):
                if not self.process.is_alive():
                    raise WorkerDiedError("the worker steering this request died")
                if time.monotonic() > deadline:
                    raise OverBudgetError("over budget")
            return self.conn.recv()
        except (EOFError, OSError, BrokenPipeError):
            raise WorkerDiedError("the worker steering this request died") from None

    def stop(self, *, busy: bool = False) -> None:
        """Ask it to end (or, ``busy`` on a chunk or never started, end it at once), and reap it."""
        if not busy:
            with contextlib.suppress(OSError, BrokenPipeError):
                self.conn.send(None)
            self.process.join(timeout=2)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=2)
        self.conn.close()


class SteerPool:
    """``workers`` worker processes steering the chunks of a `FairQueue` (see the module's doc)."""

    def __init__(
        self,
        root: Path,
        maps_dir: Path | None,
        *,
        workers: int,
        max_waiting: int = 1024,
        time_budget: float = 30.0,
        worlds_dir: Path | None = None,
    ) -> None:
        if workers < 1:
            raise InputError(f"--workers must be 1 or more, got {workers}")
        self.root, self.maps_dir, self.time_budget = root, maps_dir, time_budget
        self.worlds_dir = worlds_dir
        self.queue = FairQueue(max_waiting)
        self._context = multiprocessing.get_context("spawn")
        self._workers: dict[int, _Worker | None] = {}
        self._busy: dict[int, bool] = {}
        self._lock = threading.Lock()
        self._threads = [
            threading.Thread(target=self._serve_slot, args=(slot,), daemon=True, name=f"steer-{slot}")
            for slot in range(workers)
        ]
        self._started = threading.Semaphore(0)
        for thread in self._threads:
            thread.start()

    def wait_ready(self, timeout: float = 120.0) -> bool:
        """Wait until every worker has made its first start, or failed it (a server is ready to answer at once
        then: with no worker, each chunk is a 503 naming why)."""
        deadline = time.monotonic() + timeout
        for _ in self._threads:
            if not self._started.acquire(timeout=max(0.0, deadline - time.monotonic())):
                return False
        for _ in self._threads:
            self._started.release()
        return True

    def pids(self) -> list[int]:
        """The workers' process ids (those started)."""
        with self._lock:
            return [w.pid for w in self._workers.values() if w is not None]

    def busy_pids(self) -> list[int]:
        """The process ids of the workers on a chunk now."""
        with self._lock:
            return [w.pid for slot, w in self._workers.items() if w is not None and self._busy.get(slot)]

    async def steer(self, data: Any) -> dict[str, Any]:
        """The answer to a steer body (`merge_reports` of its chunks), or the first error of any chunk."""
        loop = asyncio.get_running_loop()
        chunks = split_request(data)
        request = _Request(
            deque(enumerate(chunks)), loop, loop.create_future(), time.monotonic() + self.time_budget, total=len(chunks)
        )
        self.queue.put(request)
        try:  # the workers answer by the deadline; the wait's own limit only guards against none starting
            return await asyncio.wait_for(request.future, timeout=self.time_budget + 10)
        except TimeoutError:
            raise self._over_budget(request) from None
        finally:
            request.done = True  # a client gone away: its chunks not yet taken are dropped

    def _start(self, slot: int) -> _Worker | WorkerDiedError:
        """A new worker in ``slot``, or why none started (each chunk tries again, so a mended folder serves)."""
        try:
            worker = _Worker(self._context, self.root, self.maps_dir, self.worlds_dir)
        except WorkerDiedError as err:
            return err
        except Exception as err:  # no process could be made (out of memory, or of processes)
            return WorkerDiedError(f"no steering worker could start: {type(err).__name__}: {err}")
        with self._lock:
            self._workers[slot] = worker
        return worker

    def _replace(self, slot: int, *, busy: bool = False) -> _Worker | WorkerDiedError:
        with self._lock:
            worker = self._workers.pop(slot, None)
        if worker is not None:
            worker.stop(busy=busy)
        return self._start(slot)

    def _serve_slot(self, slot: int) -> None:
        worker = self._start(slot)
        self._started.release()
        while True:
            item = self.queue.take()
            if item is None:
                return
            request, index, body = item
            if request.done:
                continue
            if time.monotonic() > request.deadline:
                request.settle(error=self._over_budget(request))
                continue
            if isinstance(worker, WorkerDiedError):
                worker = self._start(slot)
                if isinstance(worker, WorkerDiedError):
                    request.settle(error=worker)
                    continue
            with self._lock:
                self._busy[slot] = True
            try:
                reply = worker.steer(body, request.deadline)
            except WorkerDiedError as err:
                request.settle(error=err)
                worker = self._replace(slot)
                continue
            except OverBudgetError:
                request.settle(error=self._over_budget(request))
                worker = self._replace(slot, busy=True)  # it is still on the chunk: a fresh one takes its place
                continue
            finally:
                with self._lock:
                    self._busy[slot] = False
            if reply[0] == "error":
                request.settle(error=ChunkError(reply[1], reply[2]))
                continue
            request.answers[index] = reply[1]
            if len(request.answers) == request.total:
                try:
                    merged = merge_reports([request.answers[i] for i in range(request.total)])
                except Exception as err:
                    request.settle(error=ChunkError(500, f"internal error: {type(err).__name__}"))
                    continue
                request.settle(merged)

    def _over_budget(self, request: _Request) -> OverBudgetError:
        return OverBudgetError(
            f"the request took over its time budget of {self.time_budget:g} s "
            f"({len(request.answers)} of {request.total} scenarios steered); send fewer scenarios at a time"
        )

    def close(self) -> None:
        """Stop taking chunks and stop the workers."""
        self.queue.close()
        for thread in self._threads:
            thread.join(timeout=5)
        with self._lock:
            workers = list(self._workers.values())
            self._workers.clear()
        for worker in workers:
            if worker is not None:
                worker.stop()
