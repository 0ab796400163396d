"""Sub-goal variants learned from one policy run, each diagnosed over every (cell, goal) pair of the map.

Usage: python scripts/subgoal_variants.py MAP '{"episodes": 10000}' '{"name": {"subgoal_objective": "td"}, ...}'
MAP is an ASCII map file (S and G mark the training start and target). The policy network trains once with the
first JSON's settings (editing off: its walks are kept, as `learn_subgoals` needs them); each variant is the
same settings with its changes, learned from those walks (sub-goal settings leave the policy run unchanged, so
each row equals a full `steerable train` with that config). Prints a Markdown row per variant: greedy moves
BFS-shortest, pairs reached and steps/optimal, the same with the wall mask, D_s coverage, and the seconds.
"""

from __future__ import annotations

import json
import sys
import time

from steerable import GridMap, TrainConfig, learn_subgoals, train
from steerable.evaluation.diagnostics import diagnose

HEADER = (
    "| variant | greedy move shortest | pairs reached | steps/optimal | masked: shortest | masked: reached "
    "| D_s holds | D_s holds a shortest move | seconds |\n|---|---|---|---|---|---|---|---|---|"
)

if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    grid_map = GridMap.from_file(sys.argv[1])
    base = TrainConfig(**json.loads(sys.argv[2]))
    started = time.perf_counter()
    run = train(base.replace(editing="none"), grid_map)
    print(f"policy run: {time.perf_counter() - started:.0f} s, {len(run.trajectories)} walks", file=sys.stderr)
    print(HEADER, flush=True)
    for name, changes in json.loads(sys.argv[3]).items():
        config = base.replace(**changes)
        started = time.perf_counter()
        learner = learn_subgoals(run.trajectories, inverse=run.nets.inverse, config=config, task=grid_map)
        seconds = time.perf_counter() - started
        (plain,) = diagnose(learner.net, [grid_map], subgoal_pairs=learner.pair_coverage())
        (masked,) = diagnose(learner.net, [grid_map], mask_walls=True)
        cells = [
            f"{plain.greedy_shortest:.1%}",
            f"{plain.reached:.1%}",
            f"{plain.mean_ratio:.3f}" if plain.mean_ratio is not None else "-",
            f"{masked.greedy_shortest:.1%}",
            f"{masked.reached:.1%}",
            f"{plain.coverage:.1%}",
            f"{plain.shortest_coverage:.1%}",
            f"{seconds:.0f}",
        ]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
