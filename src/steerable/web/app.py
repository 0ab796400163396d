"""``steerable serve``: a JSON API over trained runs, and the page (``static/``) that steers them in a browser.

The API (the page and the tests both use it):

- ``GET /api/runs``: the runs under the served directory (one run, or every run below a folder of runs);
- ``GET /api/runs/{id}``: a run's map (or key-door stages), visit counts, metadata and ``moves`` (4 or 8); a
  ``train maps`` run steers on any map, and comes with a generated one to start from; a ``train terrain`` run
  adds each cell's ``colours`` and ``learned_costs``;
- ``GET /api/maps/generate?kind=rooms|maze|obstacles&size=W[xH]&seed=S[&loops=P]``: a generated map's rows;
- ``GET /api/maps`` and ``GET /api/maps/{name}``: with ``steerable serve --maps DIR``, the maps in DIR (Moving AI
  ``.map`` files and our ASCII ones) by name and size, and one map's rows (``.`` free, ``#`` not);
- ``GET /api/worlds``: with ``steerable serve --worlds DIR``, the worlds in DIR (each ``*.json``) by name, with
  their kinds of ground;
- ``GET /api/scenarios`` and ``GET /api/scenarios/{name}``: the shipped scenario sets, as the files the CLI reads;
- ``POST /api/steer``: ``{"run": ID or null, "controller": "subgoal" | "policy" | "belief" | "costs" | "expected" |
  "oracle", "order": ..., "scenarios": {a scenario file}, "map_name": a name from /api/maps (optional),
  "world": a name from /api/worlds (optional), "moves": 4 | 8 (optional)}``; the answer is what ``steerable
  evaluate --json`` writes for the same scenarios (`steerable.evaluation.steering.steer_scenarios`, the same
  code). With ``map_name`` the scenarios are steered on that map of the folder, which the server reads
  itself: a 1024 x 1024 map never travels in a request body. With ``world`` (a terrain run) each row adds
  ``cost``, ``optimal_cost`` and ``optimal_ratio`` over the world's true costs, and the oracle plans over them.
  ``moves`` is the oracle's move set (default: the named run's), so that the optimum drawn beside an 8-move
  run's path moves as it does. A world, like a map, is named, never sent: no path a request holds is opened.
  With ``"rollouts": N`` (and ``"seed": S``; a terrain run and a world), each scenario is played N times with
  the world's chance, as ``steerable evaluate --rollouts`` plays it (``controller: "oracle"``: the optimal
  policy over the world's truth): ``{"rollouts": N, "scenarios": [rows], "meta": ...}``, each row with its
  ``success_share``, costs and ``rollouts`` (every play's path);
- ``POST /api/policy``: ``{"run": ID, "from": [x, y], "goal": [x, y]}``, a terrain run that learned what its
  ground does: the move its policy takes from ``from`` towards ``goal``, and from every cell around
  (`steerable.web.served.policy_report`): what the page draws as arrows.

Steering runs in worker processes (`steerable.web.pool`: a request cut into scenarios, queued round robin),
within `Limits`. Bad input is a 4xx with ``{"error": one line}``, never a 500: a malformed scenario or position
off the map (400), no token or a wrong one where the server has one (401), an unknown run, map or world
(404, also for any id or name that resolves outside the served folders, or a run folder deleted while served),
a body over `MAX_BODY` bytes or a request over a limit (413), a run that no longer reads or a request over its
time budget (422); a full queue, or a worker that died on the request, is a 503 with ``Retry-After``.
"""

from __future__ import annotations

import contextlib
import hmac
import json
import os
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from steerable.errors import InputError
from steerable.evaluation.scenarios import shipped_set_text, shipped_sets
from steerable.evaluation.steerable_run import SteerableRun, run_moves
from steerable.version import __version__
from steerable.web.pool import ChunkError, OverBudgetError, QueueFullError, SteerPool, WorkerDiedError
from steerable.web.served import Maps, Runs, RunUnreadableError, Worlds

MAX_BODY = 256 * 1024
"""The largest request body accepted (a scenario file of thousands of scenarios fits)."""


def run_info(run_id: str, run: SteerableRun) -> dict[str, Any]:
    """What the page draws of a run: its map or stages, visit counts, what it was trained with, and its move set
    (the oracle the page asks for moves as the run does)."""
    return {"id": run_id, "moves": run_moves(run), **run.describe()}


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


RETRY_AFTER = 1
"""Seconds a 503 asks a client to wait (``Retry-After``)."""


def _busy(message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=503, headers={"Retry-After": str(RETRY_AFTER)})


def require_token(app: FastAPI, token: str) -> None:
    """Every ``/api/`` call must carry ``Authorization: Bearer TOKEN``: 401 without it or with another."""
    if not token:
        raise InputError("--token: give a non-empty token")
    expected = f"Bearer {token}".encode()

    @app.middleware("http")
    async def check_token(request: Request, call_next: Any) -> Response:
        if request.url.path.startswith("/api/"):
            given = request.headers.get("authorization", "").encode()
            if not hmac.compare_digest(given, expected):
                message = "missing or wrong token: this server needs 'Authorization: Bearer TOKEN' on every API call"
                return JSONResponse({"error": message}, status_code=401, headers={"WWW-Authenticate": "Bearer"})
        response: Response = await call_next(request)
        return response


async def _json_body(request: Request) -> Any:
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > MAX_BODY:
        raise BodyTooLargeError
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_BODY:
            raise BodyTooLargeError
    try:
        return json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"request body: not valid JSON ({err})") from None


class BodyTooLargeError(Exception):
    """A request body over `MAX_BODY` bytes (answered 413)."""


def answer_errors_in_one_line(app: FastAPI) -> None:
    """Every error as ``{"error": one line}``: bad input 400, an unknown run or route 404, a wrong method 405, a
    body too large 413, anything else 500 naming only the exception's type."""

    @app.exception_handler(InputError)
    async def bad_input(request: Request, err: InputError) -> JSONResponse:
        return _error(400, str(err))

    @app.exception_handler(LookupError)
    async def unknown(request: Request, err: LookupError) -> JSONResponse:
        return _error(404, str(err.args[0]) if err.args else "not found")

    @app.exception_handler(BodyTooLargeError)
    async def too_large(request: Request, err: BodyTooLargeError) -> JSONResponse:
        return _error(413, f"request body over {MAX_BODY:,} bytes")

    @app.exception_handler(404)
    async def no_route(request: Request, err: Exception) -> JSONResponse:
        return _error(404, f"no such page or API route: {request.url.path}")

    @app.exception_handler(405)
    async def bad_method(request: Request, err: Exception) -> JSONResponse:
        return _error(405, f"{request.method} is not allowed on {request.url.path}")

    @app.exception_handler(OverLimitError)
    async def over_limit(request: Request, err: OverLimitError) -> JSONResponse:
        return _error(413, str(err))

    @app.exception_handler(OverBudgetError)
    async def over_budget(request: Request, err: OverBudgetError) -> JSONResponse:
        return _error(422, str(err))

    @app.exception_handler(RunUnreadableError)
    async def unreadable(request: Request, err: RunUnreadableError) -> JSONResponse:
        return _error(422, str(err))

    @app.exception_handler(QueueFullError)
    async def queue_full(request: Request, err: QueueFullError) -> JSONResponse:
        return _busy(f"the server is busy: {err}; try again in {RETRY_AFTER} s")

    @app.exception_handler(WorkerDiedError)
    async def worker_died(request: Request, err: WorkerDiedError) -> JSONResponse:
        return _busy(f"{err}; a new worker has taken its place: try again")

    @app.exception_handler(ChunkError)
    async def chunk_error(request: Request, err: ChunkError) -> JSONResponse:
        return _error(err.status, str(err))

    @app.exception_handler(Exception)
    async def internal(request: Request, err: Exception) -> JSONResponse:
        return _error(500, f"internal error: {type(err).__name__}")


@dataclass(frozen=True)
class Limits:
    """What one steer request may ask (each named in the answer that refuses it)."""

    max_scenarios: int = 200
    """Scenarios in one request (413 past it)."""
    max_cells: int = 2048 * 2048
    """Cells of the map a request steers on, in its body or by ``map_name`` (413 past it)."""
    max_rollouts: int = 100
    """Plays of each scenario a rollouts request may ask (413 past it)."""
    time_budget: float = 30.0
    """Seconds a request may take from its arrival, waiting included (422 past it)."""
    max_waiting: int = 1024
    """Requests waiting at once (503 with Retry-After past it)."""


def check_limits(data: Any, maps: Maps, limits: Limits) -> None:
    """Refuse a steer body over `Limits` (`OverLimitError`); what is malformed is the worker's to answer."""
    if not isinstance(data, dict) or not isinstance(data.get("scenarios"), dict):
        return
    rollouts = data.get("rollouts")
    if isinstance(rollouts, int) and rollouts > limits.max_rollouts:
        raise OverLimitError(f"{rollouts} rollouts a scenario: the limit is {limits.max_rollouts}")
    listed = data["scenarios"].get("scenarios")
    if isinstance(listed, list) and len(listed) > limits.max_scenarios:
        raise OverLimitError(
            f"{len(listed)} scenarios in one request: the limit is {limits.max_scenarios}; send them in parts"
        )
    rows = data["scenarios"].get("map")
    cells = (
        len(rows) * max(map(len, rows))
        if isinstance(rows, list) and rows and all(isinstance(r, str) for r in rows)
        else 0
    )
    name = data.get("map_name")
    if isinstance(name, str) and name in maps.names():
        grid_map = maps.get(name)
        cells = grid_map.width * grid_map.height
    if cells > limits.max_cells:
        raise OverLimitError(f"a map of {cells:,} cells: the limit is {limits.max_cells:,} cells a request")


class OverLimitError(Exception):
    """A steer request over one of `Limits` (413)."""


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def create_app(
    root: str | Path,
    maps_dir: str | Path | None = None,
    *,
    worlds_dir: str | Path | None = None,
    workers: int | None = None,
    token: str | None = None,
    limits: Limits = Limits(),
) -> FastAPI:
    """The API and page over the runs in ``root`` (and the maps in ``maps_dir``, the worlds in ``worlds_dir``,
    each by name). Steering runs in ``workers`` worker processes (default: one a core; `steerable.web.pool`,
    ``app.state.workers``), started with the app (or on the first steer request, where the app is not started)
    and stopped with it. With ``token``, every API call must carry ``Authorization: Bearer TOKEN`` (401
    otherwise). Sets torch to one thread here too: the runs' pages are read in this process."""
    import torch

    torch.set_num_threads(1)
    runs = Runs(Path(root))
    maps = Maps(Path(maps_dir) if maps_dir is not None else None)
    worlds = Worlds(Path(worlds_dir) if worlds_dir is not None else None)
    pool_workers = workers if workers is not None else (os.cpu_count() or 1)
    if pool_workers < 1:
        raise InputError(f"--workers must be 1 or more, got {pool_workers}")
    pool = LazyPool(runs, maps, worlds, workers=pool_workers, limits=limits)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        await run_in_threadpool(pool.get().wait_ready)  # the workers up before the first request
        yield
        pool.close()  # after uvicorn has drained the requests in flight

    app = FastAPI(title="steerable", version=__version__, docs_url=None, redoc_url=None, lifespan=lifespan)
    app.state.steer_pool = pool.get
    app.state.workers = pool_workers
    if token is not None:
        require_token(app, token)
    answer_errors_in_one_line(app)
    serve_runs_and_scenarios(app, runs)
    serve_maps_and_worlds(app, maps, worlds)
    serve_steering(app, pool, maps, limits)
    serve_page(app)
    return app


class LazyPool:
    """The app's `SteerPool`, started on first use (the app's start, or the first steer request where the app is
    not started) and closed with the app."""

    def __init__(self, runs: Runs, maps: Maps, worlds: Worlds, *, workers: int, limits: Limits) -> None:
        self.runs, self.maps, self.worlds = runs, maps, worlds
        self.workers, self.limits = workers, limits
        self.pool: SteerPool | None = None
        self.lock = threading.Lock()

    def get(self) -> SteerPool:
        with self.lock:
            if self.pool is None:
                self.pool = SteerPool(
                    self.runs.root,
                    self.maps.folder,
                    workers=self.workers,
                    max_waiting=self.limits.max_waiting,
                    time_budget=self.limits.time_budget,
                    worlds_dir=self.worlds.folder,
                )
            return self.pool

    def close(self) -> None:
        with self.lock:
            if self.pool is not None:
                self.pool.close()
                self.pool = None


def serve_runs_and_scenarios(app: FastAPI, runs: Runs) -> None:
    """``GET /api/runs``, ``/api/runs/{id}``, ``/api/scenarios`` and ``/api/scenarios/{name}``."""

    @app.get("/api/runs")
    def list_runs() -> list[dict[str, Any]]:
        return runs.listing()

    @app.get("/api/runs/{run_id:path}")
    def get_run(run_id: str) -> dict[str, Any]:
        return run_info(run_id, runs.get(run_id))

    @app.get("/api/scenarios")
    def list_scenarios() -> list[dict[str, str]]:
        return [{"name": name, "env": env} for env in ("grid", "keydoor") for name in shipped_sets(env)]

    @app.get("/api/scenarios/{name}")
    def get_scenarios(name: str) -> Response:
        if name not in shipped_sets():
            raise LookupError(f"no shipped scenario set {name!r} (shipped: {', '.join(shipped_sets())})")
        return Response(shipped_set_text(name), media_type="application/json")


def serve_maps_and_worlds(app: FastAPI, maps: Maps, worlds: Worlds) -> None:
    """``GET /api/maps/generate``, ``/api/maps``, ``/api/maps/{name}`` and ``/api/worlds``."""

    @app.get("/api/maps/generate")
    def generate(kind: str = "rooms", size: str = "16", seed: str = "0", loops: str = "0") -> dict[str, Any]:
        from steerable.maps.generate import generate_map, parse_size

        width, height = parse_size(size)
        try:
            seed_value, loops_value = int(seed), float(loops)
        except ValueError:
            raise InputError(f"seed is a whole number and loops a share, got {seed!r} and {loops!r}") from None
        if seed_value < 0:
            raise InputError(f"seed must be 0 or more, got {seed_value}")
        grid_map = generate_map(kind, width, height, seed_value, loops=loops_value)
        return {"map": grid_map.to_rows(), "width": width, "height": height}

    @app.get("/api/maps")
    def list_maps() -> list[dict[str, Any]]:
        return maps.listing()

    @app.get("/api/maps/{name}")
    def get_map(name: str) -> dict[str, Any]:
        grid_map = maps.get(name)
        return {"name": name, "width": grid_map.width, "height": grid_map.height, "map": grid_map.to_rows()}

    @app.get("/api/worlds")
    def list_worlds() -> list[dict[str, Any]]:
        return worlds.listing()


def serve_steering(app: FastAPI, pool: LazyPool, maps: Maps, limits: Limits) -> None:
    """``POST /api/steer`` and ``POST /api/policy``, answered by the worker pool."""

    @app.post("/api/steer")
    async def steer(request: Request) -> dict[str, Any]:
        data = await _json_body(request)
        await run_in_threadpool(check_limits, data, maps, limits)  # it may read a map: not on the event loop
        return await pool.get().steer(data)

    @app.post("/api/policy")
    async def policy(request: Request) -> dict[str, Any]:
        data = await _json_body(request)
        return await pool.get().steer({"policy": data})


def serve_page(app: FastAPI) -> None:
    """The page (``/``) and its files (``/static``)."""
    static = resources.files("steerable") / "web" / "static"

    @app.get("/favicon.ico")
    def no_icon() -> Response:
        return Response(status_code=204)

    @app.get("/")
    def page() -> FileResponse:
        return FileResponse(str(static / "index.html"))

    app.mount("/static", StaticFiles(directory=str(static)), name="static")
