"""`steerable evaluate RUN --scen` timed as a whole, per query, on 1024 x 1024 maps, beside pyastar2d on the same
queries: into results/bench/evaluate.json for BENCHMARKS.md.

The maps are built here, not taken from the benchmark: one of random obstacles (20%, seed 0), and three made
of shared maps tiled to 1024 x 1024 (maze512-32-0 2 x 2, 32room_000 2 x 2, Berlin_1_256 4 x 4). Each gets 100
random queries (seed 1) between joined cells, their 8-move optimal lengths from our A* on the true walls, in
a `.scen` file. Each run (`train maps`, seed 0, 4 moves and 8) steers every file in a fresh process, timed
whole (start-up, reading the map and the file, the move model's pass, the queries, the yardstick, writing the
JSON), and again with ``--limit 1`` for the start-up alone; with each, the process's peak resident memory.
pyastar2d (the `bench` extra) plans the same queries in this process, its weights made once per map: 4
moves, and its 8 (a diagonal costs 1 and cuts corners: not the benchmark's rule, the nearest it has).

Usage: python scripts/evaluate_bench.py [--run4 RUN] [--run8 RUN] [--maps DIR] [--queries N] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIDE = 1024
TILES = {"maze": ("maze512-32-0", 2), "room": ("32room_000", 2), "street": ("Berlin_1_256", 4)}


def build_maps(shared: Path, out: Path, queries: int) -> dict[str, Path]:
    """Write the four maps and their query files into ``out``; returns each family's .scen path."""
    from steerable.maps.grid_map import GridMap
    from steerable.planning.astar import astar_path
    from steerable.planning.bfs import regions

    masks = {"random": np.random.default_rng(0).random((SIDE, SIDE)) < 0.2}
    for family, (name, times) in TILES.items():
        masks[family] = np.tile(GridMap.from_file(shared / f"{name}.map").wall_mask, (times, times))[:SIDE, :SIDE]
    scens = {}
    for family, walls in masks.items():
        name = f"{family}-{SIDE}"
        rows = ["".join("@" if w else "." for w in row) for row in walls]
        (out / f"{name}.map").write_text(f"type octile\nheight {SIDE}\nwidth {SIDE}\nmap\n" + "\n".join(rows) + "\n")
        labels, _ = regions(GridMap.from_file(out / f"{name}.map"))
        free = np.argwhere(~walls)
        rng = np.random.default_rng(1)
        lines = ["version 1"]
        while len(lines) <= queries:
            (ay, ax), (by, bx) = free[rng.integers(len(free), size=2)]
            if labels[ay, ax] != labels[by, bx]:
                continue
            cost = astar_path(~walls, (int(ax), int(ay)), (int(bx), int(by)), moves=8).cost
            lines.append(f"0\t{name}.map\t{SIDE}\t{SIDE}\t{ax}\t{ay}\t{bx}\t{by}\t{cost:.8f}")
        scens[family] = out / f"{name}.map.scen"
        scens[family].write_text("\n".join(lines) + "\n")
    return scens


GNU_TIME = Path("/usr/bin/time")
"""GNU time measures a process's peak resident memory (a child forked from this script would count the
script's own pages as its peak); without it, no peak is recorded."""


def timed_evaluate(run: Path, scen: Path, *, limit: int | None = None) -> tuple[float, float | None]:
    """Seconds of one `steerable evaluate RUN --scen FILE --json` process, start to end, and its peak resident
    memory in MB (None without GNU time)."""
    argv = [sys.executable, "-m", "steerable.cli", "evaluate", str(run), "--scen", str(scen)]
    out = Path(tempfile.gettempdir()) / f"{scen.stem}.evaluate.json"
    argv += ["--json", str(out)] + (["--limit", str(limit)] if limit else [])
    peak = Path(tempfile.gettempdir()) / "evaluate-bench.peak"
    if GNU_TIME.is_file():
        argv = [str(GNU_TIME), "-f", "%M", "-o", str(peak), *argv]
    began = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    seconds = time.perf_counter() - began
    return seconds, int(peak.read_text().split()[-1]) / 1024 if GNU_TIME.is_file() else None


def pyastar_ms(scen: Path, *, diagonal: bool) -> float:
    """Mean ms a query of pyastar2d on the file's queries (its weights made once per map, counted)."""
    from steerable.maps.grid_map import GridMap
    from steerable.maps.movingai import read_scen
    from steerable.planning.pyastar import pyastar_planner

    queries = read_scen(scen).queries
    began = time.perf_counter()
    plan = pyastar_planner(GridMap.from_file(scen.with_suffix("")), diagonal=diagonal)
    for q in queries:
        plan(q.start, q.goal)
    return 1000 * (time.perf_counter() - began) / len(queries)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run4", type=Path, help="a train-maps run with 4 moves (default: train one)")
    parser.add_argument("--run8", type=Path, help="a train-maps run with 8 moves (default: train one)")
    parser.add_argument("--maps", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--queries", type=int, default=100)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "evaluate.json")
    args = parser.parse_args()
    from steerable.maps.movingai import benchmark_folder

    args.maps = benchmark_folder(args.maps)

    from steerable.cli import main as steerable
    from steerable.machine import machine_info

    work = Path(tempfile.mkdtemp())
    runs = {4: args.run4, 8: args.run8}
    for moves, run in runs.items():
        if run is None:
            runs[moves] = work / f"run{moves}"
            if steerable(["train", "maps", "--out", str(runs[moves]), "--seed", "0", "--moves", str(moves)]) != 0:
                sys.exit("training failed")
    scens = build_maps(args.maps, work, args.queries)
    for scen in scens.values():  # numba compiles once per environment; a first process pays it, not timed
        timed_evaluate(runs[4], scen, limit=1)
        timed_evaluate(runs[8], scen, limit=1)
        break
    maps = {}
    for family, scen in scens.items():
        entry: dict[str, float | int] = {"queries": args.queries}
        for moves, run in runs.items():
            whole, entry[f"peak_mb_{moves}"] = timed_evaluate(run, scen)
            start_up, entry[f"start_up_peak_mb_{moves}"] = timed_evaluate(run, scen, limit=1)
            entry[f"whole_ms_{moves}"] = 1000 * whole / args.queries
            entry[f"start_up_s_{moves}"] = start_up
            entry[f"marginal_ms_{moves}"] = 1000 * (whole - start_up) / (args.queries - 1)
        entry["pyastar2d_ms_4"] = pyastar_ms(scen, diagonal=False)
        entry["pyastar2d_ms_8"] = pyastar_ms(scen, diagonal=True)
        maps[family] = entry
        print(family, json.dumps({k: round(v, 2) for k, v in entry.items()}), flush=True)
    # the process itself, on a map of almost nothing: what the rows' peaks hold beside the map
    tiny = args.maps / "empty-32-32-random-1.scen"
    baseline = (
        {str(moves): timed_evaluate(run, tiny, limit=5)[1] for moves, run in runs.items()} if tiny.is_file() else {}
    )
    data = {
        "command": "python scripts/evaluate_bench.py",
        "side": SIDE,
        "maps": maps,
        "baseline_peak_mb": baseline,
        "machine": machine_info(),
    }
    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
