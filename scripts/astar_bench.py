"""Our compiled A* (`steerable.planning.astar`) against pyastar2d (compiled C++ A*) on the same random queries:
per map, 4 and 8 moves, the per-query median and mean milliseconds, and the 4-move costs of both
side by side. Before timing, a fresh process measures numba's compile time (cold cache) and a second one its
start with the cache that the first wrote.

pyastar2d's ``allow_diagonal=True`` answers another problem: a diagonal costs 1, like a straight move, and it
cuts corners (it steps between two walls that touch at a corner). So its 8-move time is printed for scale
only, with the share of its paths that cut a corner; costs are compared for 4 moves only.

Usage: python scripts/astar_bench.py [MAP ...] [--maps DIR] [--queries 50] [--seed 0] [--json OUT]
   MAP: a Moving AI .map file, or ``rooms-1024`` / ``maze-1024`` (32 x 32 generated maps tiled to 1024 x 1024).
   Default: orz900d, Berlin_1_256 (from --maps DIR, or $STEERABLE_MAPS), rooms-1024 and maze-1024 (the bench extra).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyastar2d

from steerable.maps.generate import MAX_SIDE, generate_map
from steerable.planning.astar import astar_path, cost_field

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ("rooms-1024", "maze-1024")
REAL = ("orz900d.map", "Berlin_1_256.map")
"""Benched by default: two real maps of the folder ``--maps`` (or $STEERABLE_MAPS) names, and two generated."""
PASSABLE = frozenset(".GS")

COMPILE_SNIPPET = """
import time
started = time.perf_counter()
import numpy as np
from steerable.planning.astar import cost_field, astar_path
imported = time.perf_counter()
grid = np.ones((8, 8), dtype=bool)
astar_path(grid, (0, 0), (7, 7), moves=8)
cost_field(grid, (0, 0), moves=8)
print(imported - started, time.perf_counter() - imported)
"""


def read_movingai_map(path: Path) -> np.ndarray:
    """A Moving AI ``.map`` as a (height, width) bool array, True on ``.``, ``G`` and ``S``: by
    `steerable.maps.movingai` where it is there, else by a few lines here."""
    try:
        from steerable.maps.movingai import parse_map
    except ImportError:
        return read_map_here(path)
    layout = parse_map(path.read_text(), source=path)
    return ~layout.walls.mask


def read_map_here(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    height = int(lines[1].split()[1])
    width = int(lines[2].split()[1])
    rows = lines[4 : 4 + height]
    assert len(rows) == height and all(len(row) == width for row in rows), f"{path}: bad shape"
    return np.array([[char in PASSABLE for char in row] for row in rows], dtype=bool)


def tiled_map(kind: str, side: int, seed: int) -> np.ndarray:
    """``side`` x ``side`` cells of generated ``MAX_SIDE`` x ``MAX_SIDE`` maps, one seed a tile (generate_map
    stops at `MAX_SIDE`); tiles join wherever free cells meet across their borders."""
    tiles = side // MAX_SIDE
    rows = []
    for ty in range(tiles):
        row = [
            ~generate_map(kind, MAX_SIDE, MAX_SIDE, seed * tiles * tiles + ty * tiles + tx).wall_mask
            for tx in range(tiles)
        ]
        rows.append(np.concatenate(row, axis=1))
    return np.concatenate(rows, axis=0)


def load(spec: str, seed: int) -> tuple[str, np.ndarray]:
    if spec.endswith("-1024"):
        return spec, tiled_map(spec.removesuffix("-1024"), 1024, seed)
    path = Path(spec)
    return path.stem, read_movingai_map(path)


def draw_queries(passable: np.ndarray, num_queries: int, rng: np.random.Generator) -> list[tuple[int, ...]]:
    """Start and goal pairs (x, y, x, y) inside the joined region of a random free cell that holds at least
    half the free cells (so every query has a path)."""
    free_y, free_x = np.nonzero(passable)
    while True:
        k = rng.integers(len(free_x))
        region = np.isfinite(cost_field(passable, (int(free_x[k]), int(free_y[k])), moves=4))
        if region.sum() * 2 >= len(free_x):
            break
    region_y, region_x = np.nonzero(region)
    picks = rng.integers(len(region_x), size=(num_queries, 2))
    return [(int(region_x[a]), int(region_y[a]), int(region_x[b]), int(region_y[b])) for a, b in picks]


def cuts_corner(passable: np.ndarray, path_ij: np.ndarray) -> bool:
    """Whether a path of (row, col) cells makes a diagonal move beside a wall."""
    for (i0, j0), (i1, j1) in itertools.pairwise(path_ij):
        if i0 != i1 and j0 != j1 and not (passable[i0, j1] and passable[i1, j0]):
            return True
    return False


def octile_cost(path_ij: np.ndarray) -> float:
    steps = np.abs(np.diff(path_ij, axis=0)).sum(axis=1)
    return float(np.where(steps == 2, math.sqrt(2.0), 1.0).sum())


def compile_times() -> dict[str, float]:
    """Seconds to import and to make the first calls, in a fresh process with an empty numba cache (compile)
    and in a second process that finds the first one's cache."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "cached"):
            text = subprocess.run(
                [sys.executable, "-c", COMPILE_SNIPPET], env=env, check=True, capture_output=True, text=True
            ).stdout
            imported, first_calls = (float(value) for value in text.split())
            out[f"{label}_import_s"] = imported
            out[f"{label}_first_calls_s"] = first_calls
    return out


def bench_map(name: str, passable: np.ndarray, num_queries: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    queries = draw_queries(passable, num_queries, rng)
    weights = np.where(passable, 1.0, np.inf).astype(np.float32)
    sx, sy, gx, gy = queries[0]
    for moves in (4, 8):  # warm-up: numba loads (or compiles) and the workspace's pages are touched once
        astar_path(passable, (sx, sy), (gx, gy), moves=moves)
        pyastar2d.astar_path(weights, (sy, sx), (gy, gx), allow_diagonal=moves == 8)
    times: dict[str, list[float]] = {"ours_4": [], "ours_8": [], "pyastar2d_4": [], "pyastar2d_8": []}
    expanded: dict[int, list[int]] = {4: [], 8: []}
    costs: dict[int, float] = {}
    agree_4 = cut = 0
    lengths, octile_ratio = [], []
    for sx, sy, gx, gy in queries:
        for moves in (4, 8):
            started = time.perf_counter()
            ours = astar_path(passable, (sx, sy), (gx, gy), moves=moves)
            times[f"ours_{moves}"].append((time.perf_counter() - started) * 1000.0)
            expanded[moves].append(ours.expanded)
            costs[moves] = ours.cost
            if moves == 4:
                lengths.append(len(ours.path))
        for moves in (4, 8):
            started = time.perf_counter()
            theirs = pyastar2d.astar_path(weights, (sy, sx), (gy, gx), allow_diagonal=moves == 8)
            times[f"pyastar2d_{moves}"].append((time.perf_counter() - started) * 1000.0)
            if moves == 4:
                agree_4 += theirs is not None and len(theirs) - 1 == costs[4]
            else:
                cut += cuts_corner(passable, theirs)
                octile_ratio.append(octile_cost(theirs) / costs[8] if costs[8] > 0 else 1.0)
    row = {
        "map": name,
        "size": [int(passable.shape[1]), int(passable.shape[0])],
        "free_cells": int(passable.sum()),
        "queries": len(queries),
        "mean_path_cells_4": float(np.mean(lengths)),
        "cost_agreement_4": agree_4 / len(queries),
        "pyastar2d_8_corner_cutting_share": cut / len(queries),
        "pyastar2d_8_octile_cost_over_ours_mean": float(np.mean(octile_ratio)),
    }
    for key, values in times.items():
        row[f"{key}_median_ms"] = float(np.median(values))
        row[f"{key}_mean_ms"] = float(np.mean(values))
    for moves, counts in expanded.items():
        row[f"ours_{moves}_expanded_mean"] = float(np.mean(counts))
    return row


def print_table(rows: list[dict], compiled: dict[str, float]) -> None:
    print(
        f"numba, fresh process, empty cache: import {compiled['cold_import_s']:.2f} s,"
        f" first calls {compiled['cold_first_calls_s']:.2f} s (compiling);"
        f" second process, cache written: import {compiled['cached_import_s']:.2f} s,"
        f" first calls {compiled['cached_first_calls_s']:.3f} s"
    )
    print(
        "| map | size | queries | moves | ours median / mean ms | pyastar2d median / mean ms"
        " | ours / pyastar2d (mean) | 4-move costs agree |"
    )
    print("|---" * 8 + "|")
    for row in rows:
        size = f"{row['size'][0]} x {row['size'][1]}"
        for moves in (4, 8):
            ours = f"{row[f'ours_{moves}_median_ms']:.2f} / {row[f'ours_{moves}_mean_ms']:.2f}"
            theirs = f"{row[f'pyastar2d_{moves}_median_ms']:.2f} / {row[f'pyastar2d_{moves}_mean_ms']:.2f}"
            ratio = row[f"ours_{moves}_mean_ms"] / row[f"pyastar2d_{moves}_mean_ms"]
            agree = f"{row['cost_agreement_4']:.0%}" if moves == 4 else "n/a (other rules)"
            print(f"| {row['map']} | {size} | {row['queries']} | {moves} | {ours} | {theirs} | {ratio:.2f} | {agree} |")
    for row in rows:
        print(
            f"{row['map']}: pyastar2d's 8-move paths cutting a corner {row['pyastar2d_8_corner_cutting_share']:.0%},"
            f" their octile cost / ours {row['pyastar2d_8_octile_cost_over_ours_mean']:.3f};"
            f" mean path {row['mean_path_cells_4']:.0f} cells (4 moves); ours expanded"
            f" {row['ours_4_expanded_mean']:.0f} (4) / {row['ours_8_expanded_mean']:.0f} (8)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", help="default: two real maps of --maps and two generated")
    parser.add_argument("--maps", dest="folder", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args()
    if not args.maps:
        from steerable.maps.movingai import benchmark_folder

        folder = benchmark_folder(args.folder)
        args.maps = [str(folder / name) for name in REAL] + list(GENERATED)
    compiled = compile_times()
    rows = []
    for spec in args.maps:
        name, passable = load(spec, args.seed)
        rows.append(bench_map(name, passable, args.queries, args.seed))
    print_table(rows, compiled)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"compile": compiled, "maps": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
