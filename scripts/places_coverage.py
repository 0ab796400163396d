"""How much of a real map the paper's agent explores, beside the frontier explorer (measured before
changing the method): into results/places/coverage.json, rendered into docs/places-diagnosis.md.

For each Moving AI map: the start is the first cell (row by row) of the largest region, the training target
the cell farthest from it by BFS (a real map has neither; this is a training task, `train grid --start
--target`). `train grid` with its defaults (seed 0) but no memory editing (the policy alone explores; the sub-goal
network is not trained) trains for the given episodes; its metrics' coverage (the
share of the start's region some episode visited) is read against its env steps. The frontier explorer
(`steerable.agent.frontier`) explores from the same start. Also recorded: the farthest cell's BFS distance,
the episode step limit, and how many free cells lie on the map's edge (a move off it ends an episode).

``--max-steps N`` trains with another episode step limit (the default's is 200), ``--settings JSON`` with
other `TrainConfig` settings, ``--edge-bumps`` with a move off the map played as a bump rather than the end
of the episode (`edge_bumps`); ``--append`` adds the rows to those already in the file.

Usage: python scripts/places_coverage.py [--maps DIR] [--episodes N] [--max-steps N] [--settings JSON] [--append]
       [--out FILE] NAME...
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def edge_bumps(task: Any) -> Any:
    """The task with a move off the map played as a bump (the agent stays, the episode goes on), as a wall is:
    a variant measured here only (the paper's env ends the episode, and steering follows the env)."""
    cells = np.arange(task.num_states)[:, None]
    stay = np.where(task.leaves, cells, task.next_state)
    return replace(
        task, next_state=stay, entered=np.where(task.leaves, cells, task.entered), leaves=np.zeros_like(task.leaves)
    )


def measure(
    map_path: Path, episodes: int, max_steps: int | None = None, settings: dict | None = None, *, bump: bool = False
) -> dict:
    from steerable.agent.frontier import frontier_explore
    from steerable.config import TrainConfig
    from steerable.envs.vector import grid_task
    from steerable.maps.grid_map import GridMap
    from steerable.methods.paper.train import train
    from steerable.planning.bfs import bfs_distances, regions

    grid_map = GridMap.from_file(map_path)
    labels, sizes = regions(grid_map)
    region = int(np.argmax(sizes))
    ys, xs = np.nonzero(labels == region)
    start = (int(xs[0]), int(ys[0]))
    distances = bfs_distances(grid_map.wall_mask, start)
    far = np.unravel_index(int(np.argmax(distances)), distances.shape)
    target = (int(far[1]), int(far[0]))
    # editing "none": exploration is the policy's alone, and the sub-goal network's `paths` objective would
    # hold a cells x cells table (2.1 GB on maze-128-128-2), which exploring with memory replaces, not this page
    limit = {} if max_steps is None else {"max_steps": max_steps}
    config = TrainConfig(episodes=episodes, editing="none", **limit, **(settings or {}))
    began = time.perf_counter()
    task = grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, target), 30.0)
    result = train(config, edge_bumps(task) if bump else task)
    seconds = time.perf_counter() - began
    steps = [int(row["global_step"]) for row in result.metrics]
    ours = [float(row["charts/coverage"]) for row in result.metrics]
    found = frontier_explore(grid_map, start)
    reachable = int(sizes[region])
    times = np.sort(found.first_visit[found.first_visit >= 0])
    edge = np.concatenate(
        [grid_map.wall_mask[0], grid_map.wall_mask[-1], grid_map.wall_mask[:, 0], grid_map.wall_mask[:, -1]]
    )
    return {
        "map": map_path.stem,
        "size": [grid_map.width, grid_map.height],
        "reachable": reachable,
        "start": list(start),
        "target": list(target),
        "farthest": int(distances.max()),
        "max_steps": config.max_steps,
        "free_edge_cells": int((~edge).sum()),
        "episodes": episodes,
        "settings": {**(settings or {}), **({"edge": "bump"} if bump else {})},
        "train_seconds": seconds,
        "ours": {"steps": steps, "coverage": ours},
        "frontier": {
            "steps": found.steps,
            "coverage_at_ours": [float(np.searchsorted(times, s, side="right") / reachable) for s in steps],
            "steps_to": {str(share): int(times[int(np.ceil(share * reachable)) - 1]) for share in (0.5, 0.9, 0.95)},
        },
        "episode_mean_steps": steps[-1] / episodes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="+")
    parser.add_argument("--maps", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--episodes", type=int, default=3000)
    parser.add_argument("--max-steps", type=int)
    parser.add_argument("--append", action="store_true")
    parser.add_argument("--settings", type=json.loads, default={}, help="other TrainConfig settings, as JSON")
    parser.add_argument("--edge-bumps", action="store_true", help="a move off the map is a bump, not an end")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "places" / "coverage.json")
    args = parser.parse_args()
    from steerable.maps.movingai import benchmark_folder

    args.maps = benchmark_folder(args.maps)
    from steerable.machine import machine_info

    before = json.loads(args.out.read_text()) if args.append else {"commands": [], "maps": []}
    maps = before["maps"]
    command = f"python scripts/places_coverage.py --episodes {args.episodes}"
    command += (f" --max-steps {args.max_steps}" if args.max_steps else "") + (" --append" if args.append else "")
    command += f" --settings '{json.dumps(args.settings)}'" if args.settings else ""
    command += " --edge-bumps" if args.edge_bumps else ""
    commands = [*before["commands"], f"{command} {' '.join(args.names)}"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for name in args.names:  # the file is written after each map: a long run keeps what it measured
        maps.append(
            measure(args.maps / f"{name}.map", args.episodes, args.max_steps, args.settings, bump=args.edge_bumps)
        )
        print(name, json.dumps({k: v for k, v in maps[-1].items() if k not in ("ours", "frontier")}), flush=True)
        data = {"commands": commands, "maps": maps, "machine": machine_info()}
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
