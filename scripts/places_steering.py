"""Steering on a real map that the agent only knows from its walks: into
results/places/steering.json, rendered into docs/places-diagnosis.md.

For each Moving AI map, from the same start as `places_coverage.py` (the first cell of the largest region):

1. a walk explores it: the frontier explorer's (`steerable.agent.frontier`), whole, and cut where it had
   visited half the region (``--share``), so that part of the map stays unknown; and ours, `train grid`
   exploring with memory (`MEMORY`), whose memory is the belief;
2. the walk writes a belief (`steerable.agent.belief.Belief`): the cells stood on, the walls bumped into;
3. a `train maps` run (4 moves; trained here unless ``--run``) steers held-out scenarios (1-3 sub-goals, a
   quarter round trips, `steerable scenarios random`'s draw) on the true map with its planner over the belief
   (`MapController` on `Belief.grid_map`: unknown cells taken for free, a bump believed from then on, the path
   planned again). Steps count bumps; the optimum is the oracle's on the true map.

Scenarios are drawn twice: inside the explored part (every cell of them stood on) and on the whole region
(most then have a cell the walk never reached). Beside ours, the known-map route the frontier explorer would
take: the same planner over the explored part only (`Belief.explored_map`), which cannot reach what it never
saw. The learned network's share here is the move model; over a belief map with 4 moves it says what the
belief says (checked: the rows' ``model_equals_belief``), so the table measures the belief and the replanning,
and says so.

Usage: python scripts/places_steering.py [--run RUN] [--maps DIR] [--scenarios N] [--share S] [--out FILE] NAME...
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MAPS = ("room-64-64-8", "maze-128-128-2", "den312d", "lak303d", "Berlin_1_256")


def walk_of_frontier(grid_map, start, max_steps=None):
    """The frontier explorer's exploration from ``start``, its walk recorded (cells and moves)."""
    from steerable.agent.frontier import frontier_explore

    return frontier_explore(grid_map, start, max_steps=max_steps, record=True)


MEMORY = {"explore_memory": True, "num_envs": 1, "max_steps": 4000, "episodes": 80, "editing": "none"}
"""Ours: `train grid` exploring with memory (the settings of docs/places-diagnosis.md's coverage rows), on
the map with no target, so that the whole budget explores."""


def explore_with_memory(grid_map, start):
    """The env steps of a `train grid` run exploring with memory from ``start``, and the belief its memory
    wrote (`Belief.of_transitions`)."""
    from steerable.agent.belief import Belief
    from steerable.config import TrainConfig
    from steerable.envs.vector import grid_task
    from steerable.maps.grid_map import GridMap
    from steerable.methods.paper.train import train

    task = grid_task(GridMap(grid_map.width, grid_map.height, grid_map.walls, start, None), 30.0)
    result = train(TrainConfig(**MEMORY), task)
    belief = Belief.of_transitions(grid_map.width, grid_map.height, result.transitions, start)
    return int(result.metrics[-1]["global_step"]), belief


def measure(map_path: Path, run, count: int, share: float) -> dict:

    from steerable.agent.belief import Belief
    from steerable.evaluation.controllers import MapController
    from steerable.evaluation.scenarios import ScenarioSet, map_budget
    from steerable.experiments.places import model_equals_belief, scenarios_in
    from steerable.experiments.places import steer_summary as steer
    from steerable.maps.grid_map import GridMap
    from steerable.planning.bfs import regions

    grid_map = GridMap.from_file(map_path)
    labels, sizes = regions(grid_map)
    region = int(np.argmax(sizes))
    in_region = labels == region
    ys, xs = np.nonzero(in_region)
    start = (int(xs[0]), int(ys[0]))
    whole = walk_of_frontier(grid_map, start)
    times = np.sort(whole.first_visit[whole.first_visit >= 0])
    cut = int(times[int(share * sizes[region]) - 1])  # the step at which the share was visited
    budget = map_budget(grid_map)
    anywhere = scenarios_in(grid_map, grid_map, count, seed=2000, keep=lambda c: bool(in_region[c[1], c[0]]))
    entry: dict = {"map": map_path.stem, "size": [grid_map.width, grid_map.height], "reachable": int(sizes[region])}
    entry["walks"] = {}
    half = walk_of_frontier(grid_map, start, cut)
    walks = {
        "frontier, whole": (whole.steps, Belief.of_walk(grid_map.width, grid_map.height, whole.path, whole.actions)),
        f"frontier, {round(100 * share)}%": (
            half.steps,
            Belief.of_walk(grid_map.width, grid_map.height, half.path, half.actions),
        ),
        "ours: memory": explore_with_memory(grid_map, start),
    }
    for label, (steps, belief) in walks.items():
        believed, visited = belief.grid_map(), belief.visited
        row: dict = {
            "steps": int(steps),
            "visited": float(visited[in_region].mean()),
            "walls_sensed": int(belief.sensed_walls.sum()),
            "model_equals_belief": model_equals_belief(run, belief),  # the learned part against the belief's moves
        }
        explored = scenarios_in(
            grid_map, belief.explored_map(), count, seed=1000, keep=lambda c, v=visited: bool(v[c[1], c[0]])
        )
        began = time.perf_counter()
        for name, drawn in (("explored", explored), ("anywhere", anywhere)):
            scenario_set = ScenarioSet(drawn.scenarios, grid_map, drawn.order, budget, source=name)
            seen = [s for s in drawn.scenarios if all(visited[c[1], c[0]] for c in (s.start, *s.subgoals, s.target))]
            known = steer(
                MapController(run.move_table, belief.explored_map()), replace(scenario_set, scenarios=tuple(seen))
            )
            # a scenario with a cell the walk never reached has no known-map route: a failure, not steered
            known["success"] *= len(seen) / max(1, len(drawn.scenarios))
            known["scenarios"] = len(drawn.scenarios)
            row[name] = {"ours": steer(MapController(run.move_table, believed), scenario_set), "known_map_route": known}
        row["seconds"] = time.perf_counter() - began
        entry["walks"][label] = row
    return entry


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", default=list(MAPS))
    parser.add_argument("--run", type=Path, help="a train-maps run with 4 moves (default: train one)")
    parser.add_argument("--maps", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--scenarios", type=int, default=100)
    parser.add_argument("--share", type=float, default=0.5)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "places" / "steering.json")
    args = parser.parse_args()
    from steerable.maps.movingai import benchmark_folder

    args.maps = benchmark_folder(args.maps)

    from steerable.cli import main as steerable
    from steerable.machine import machine_info
    from steerable.methods.registry import load_run

    run_dir = args.run
    if run_dir is None:
        run_dir = Path(tempfile.mkdtemp()) / "maps"
        if steerable(["train", "maps", "--out", str(run_dir), "--seed", "0"]) != 0:
            sys.exit("training failed")
    run = load_run(run_dir)
    rows = []
    for name in args.names:
        rows.append(measure(args.maps / f"{name}.map", run, args.scenarios, args.share))
        print(json.dumps(rows[-1]), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    data = {
        "command": "python scripts/places_steering.py",
        "scenarios": args.scenarios,
        "share": args.share,
        "maps": rows,
        "machine": machine_info(),
    }
    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
