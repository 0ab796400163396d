"""``steerable serve``: a JSON API over trained runs, and the page (``static/``) that steers them in a browser.

The API (the page and the tests both use it):

- ``GET /api/runs``: the runs under the served directory (one run, or every run below a folder of runs);
- ``GET /api/runs/{id}``: a run's map (or key-door stages), visit counts and metadata; a ``train maps`` run
  steers on any map, and comes with a generated one to start from;
- ``GET /api/maps/generate?kind=rooms|maze|obstacles&size=W[xH]&seed=S[&loops=P]``: a generated map's rows;
- ``GET /api/maps`` and ``GET /api/maps/{name}``: with ``steerable serve --maps DIR``, the maps in DIR (Moving AI
  ``.map`` files and our ASCII ones) by name and size, and one map's rows (``.`` free, ``#`` not);
- ``GET /api/scenarios`` and ``GET /api/scenarios/{name}``: the shipped scenario sets, as the files the CLI reads;
- ``POST /api/steer``: ``{"run": ID or null, "controller": "subgoal" | "policy" | "oracle", "order": ...,
  "scenarios": {a scenario file}, "map_name": a name from /api/maps (optional)}``; the answer is what
  ``steerable evaluate --json`` writes for the same scenarios (`steerable.experiments.steering.steer_scenarios`,
  the same code). With ``map_name`` the scenarios are steered on that map of the folder, which the server reads
  itself: a 1024 x 1024 map never travels in a request body.

Bad input is a 4xx with ``{"error": one line}``, never a 500: a malformed scenario or position off the map
(400), an unknown run (404, also for any id that resolves outside the served directory), a body over
`MAX_BODY` bytes (413).
"""

from __future__ import annotations

import json
import threading
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from steerable import __version__
from steerable.envs.maps import GridMap
from steerable.errors import InputError
from steerable.evaluation.scenarios import shipped_set_text, shipped_sets
from steerable.experiments.steering import steer_scenarios
from steerable.training.run_files import CONFIG_FILE
from steerable.training.run_kinds import open_run
from steerable.training.runs import SteerableRun

MAX_BODY = 256 * 1024
"""The largest request body accepted (a scenario file of thousands of scenarios fits)."""
STEER_KEYS = frozenset({"run", "controller", "order", "scenarios", "map_name"})
MAP_SUFFIXES = (".map", ".txt")
"""The files `Maps` lists: Moving AI maps and our ASCII rows."""


class Maps:
    """The maps of ``steerable serve --maps DIR``, by name (the file's stem); read on first use and kept."""

    def __init__(self, folder: Path | None) -> None:
        self.folder = folder.resolve() if folder is not None else None
        if self.folder is not None and not self.folder.is_dir():
            raise InputError(f"--maps {folder}: no such folder")
        self._files = (
            {p.stem: p for p in sorted(self.folder.iterdir()) if p.suffix in MAP_SUFFIXES and p.is_file()}
            if self.folder is not None
            else {}
        )
        self._read: dict[str, GridMap] = {}
        self._lock = threading.Lock()

    def names(self) -> list[str]:
        return sorted(self._files)

    def path_of(self, name: str) -> Path:
        """The file of a listed name; `LookupError` for any other (nothing a client types reaches elsewhere)."""
        if name not in self._files:
            listed = ", ".join(self.names()) or "none: serve with --maps DIR"
            raise LookupError(f"no map {name!r} here (maps: {listed})")
        return self._files[name]

    def get(self, name: str) -> GridMap:
        path = self.path_of(name)
        with self._lock:
            if name not in self._read:
                self._read[name] = GridMap.from_file(path)
            return self._read[name]

    def listing(self) -> list[dict[str, Any]]:
        """Each map's name and size, every map read (and kept) by the reader that steering uses, so that a
        map listed is a map that steers."""
        out: list[dict[str, Any]] = []
        for name in self.names():
            try:
                grid_map = self.get(name)
            except InputError as err:  # a broken file is listed with its reason, not hidden
                out.append({"name": name, "error": str(err)})
                continue
            out.append({"name": name, "width": grid_map.width, "height": grid_map.height})
        return out


class Runs:
    """The runs under ``root`` (itself a run, or a folder of runs), loaded once each and kept."""

    def __init__(self, root: Path) -> None:
        self.root = root.resolve()
        if not self.root.is_dir():
            raise InputError(f"{root}: no such run directory or folder of runs")
        self._loaded: dict[str, SteerableRun] = {}
        self._lock = threading.Lock()
        if not self.ids():
            raise InputError(f"{root}: holds no run (no {CONFIG_FILE} in it or below it)")

    def ids(self) -> list[str]:
        """Each run's id: its path relative to ``root``, or the folder's name when ``root`` is the run."""
        if (self.root / CONFIG_FILE).is_file():
            return [self.root.name or "run"]
        found = [p.parent for p in self.root.rglob(CONFIG_FILE) if "tb" not in p.relative_to(self.root).parts]
        return sorted(p.relative_to(self.root).as_posix() for p in found)

    def path_of(self, run_id: str) -> Path:
        """The run's folder; `LookupError` for an id that names no run under ``root`` (``..`` included)."""
        if run_id not in self.ids():  # only ids found under root: nothing a client types reaches elsewhere
            raise LookupError(f"no run {run_id!r} here (runs: {', '.join(self.ids())})")
        return self.root if (self.root / CONFIG_FILE).is_file() else (self.root / run_id).resolve()

    def get(self, run_id: str) -> SteerableRun:
        """The run, loaded on its first request (the folder is searched only then)."""
        with self._lock:
            if run_id not in self._loaded:
                self._loaded[run_id] = open_run(self.path_of(run_id))
            return self._loaded[run_id]


def run_info(run_id: str, run: SteerableRun) -> dict[str, Any]:
    """What the page draws of a run: its map or stages, visit counts, and what it was trained with."""
    return {"id": run_id, **run.describe()}


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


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


def steer_request(runs: Runs, data: Any, maps: Maps | None = None) -> dict[str, Any]:
    """The answer to a ``POST /api/steer`` body: `steer_scenarios`'s report as JSON."""
    if not isinstance(data, dict):
        raise InputError("request body: a JSON object with 'scenarios' (and 'run', 'controller', 'order')")
    unknown = sorted(set(data) - STEER_KEYS)
    if unknown:
        raise InputError(f"request body: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(STEER_KEYS))})")
    controller = data.get("controller", "subgoal")  # steer_scenarios checks it, and the order
    run_id = data.get("run")
    if run_id is not None and not isinstance(run_id, str):
        raise InputError("run: a run id from /api/runs, or null for the oracle")
    order = data.get("order")
    scenarios = data.get("scenarios")
    if not isinstance(scenarios, dict):
        raise InputError("scenarios: a scenario file's JSON object (as `steerable evaluate --scenarios` reads)")
    map_name = data.get("map_name")
    map_file = None
    if map_name is not None:
        if not isinstance(map_name, str):
            raise InputError("map_name: a map's name from /api/maps")
        if "map" in scenarios:
            raise InputError("scenarios: give the map by map_name or in the scenarios, not both")
        map_file = (maps or Maps(None)).path_of(map_name)
    run = runs.get(run_id) if run_id is not None else None
    if map_file is not None and run is not None and run.kind != "maps":
        raise InputError(f"map_name: a {run.kind} run steers on its own map; a train-maps run steers on any")
    stages = None
    if controller == "oracle" and run is not None and map_file is None:  # BFS where the run steers
        layout = run.layout
        if isinstance(layout, GridMap):
            if scenarios.get("env", "grid") == "grid":  # key-door scenarios: the oracle on their own stages
                scenarios = {**scenarios, "map": list(layout.to_rows(marks=False))}
        elif layout is not None:
            stages = layout
        run = None
    if controller == "oracle":
        run = None
    report = steer_scenarios(
        scenarios, run=run, controller=controller, order=order, stages=stages, map_file=map_file, label="scenarios"
    )
    return report.to_json()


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

    @app.exception_handler(Exception)
    async def internal(request: Request, err: Exception) -> JSONResponse:
        return _error(500, f"internal error: {type(err).__name__}")


def create_app(root: str | Path, maps_dir: str | Path | None = None) -> FastAPI:
    """The API and page over the runs in ``root`` (and the maps in ``maps_dir``). Sets torch to one thread: the
    networks are small, and requests steered side by side in the server's threads otherwise contend for the
    cores."""
    import torch

    torch.set_num_threads(1)
    runs = Runs(Path(root))
    maps = Maps(Path(maps_dir) if maps_dir is not None else None)
    app = FastAPI(title="steerable", version=__version__, docs_url=None, redoc_url=None)
    static = resources.files("steerable") / "web" / "static"

    answer_errors_in_one_line(app)

    @app.get("/api/runs")
    def list_runs() -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for run_id in runs.ids():
            try:
                run = runs.get(run_id)
            except InputError as err:  # a broken run is listed with its reason, not hidden
                out.append({"id": run_id, "error": str(err)})
                continue
            out.append({"id": run_id, "task": run.kind, "map": run.where, "seed": run.seed})
        return out

    @app.get("/api/maps/generate")
    def generate(kind: str = "rooms", size: str = "16", seed: str = "0", loops: str = "0") -> dict[str, Any]:
        from steerable.envs.generate import generate_map, parse_size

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

    # Steering is CPU-bound Python: side by side the server's threads only fight for the GIL (200 requests at
    # once took 12.8 s in all that way, 3.0 s one after another; scripts/web_bench.py)
    one_at_a_time = threading.Lock()

    def steer_serially(data: Any) -> dict[str, Any]:
        with one_at_a_time:
            return steer_request(runs, data, maps)

    @app.post("/api/steer")
    async def steer(request: Request) -> dict[str, Any]:
        data = await _json_body(request)
        result: dict[str, Any] = await run_in_threadpool(steer_serially, data)
        return result

    @app.get("/favicon.ico")
    def no_icon() -> Response:
        return Response(status_code=204)

    @app.get("/")
    def page() -> FileResponse:
        return FileResponse(str(static / "index.html"))

    app.mount("/static", StaticFiles(directory=str(static)), name="static")
    return app
