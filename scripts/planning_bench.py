"""A query's cost on the benchmark's real maps, one map per family: ours beside A*, pyastar2d, BFS and value
iteration (`steerable bench planning`), into results/bench/planning.json for BENCHMARKS.md.

Usage: python scripts/planning_bench.py [--run4 RUN] [--run8 RUN] [--maps DIR] [--queries N] [--out FILE]
Without a run it trains `steerable train maps` (its defaults, seed 0, with 4 moves and with the benchmark's 8)
into a temporary folder first. Each map is benched with both runs.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MAPS = {
    "game": "orz900d",
    "street": "Berlin_1_256",
    "maze": "maze-128-128-2",
    "room": "room-64-64-8",
    "random": "random512-10-0",
    "warehouse": "warehouse-20-40-10-2-2",
    "empty": "empty-48-48",
}
"""One map of each family: the largest game map, a city, a maze, rooms, random obstacles, a warehouse."""


def scen_of(maps: Path, name: str) -> Path:
    for candidate in (maps / f"{name}-random-1.scen", maps / f"{name}.map.scen"):
        if candidate.is_file():
            return candidate
    raise SystemExit(f"{maps}: no scenario file for {name}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run4", type=Path, help="a train-maps run with 4 moves (default: train one)")
    parser.add_argument("--run8", type=Path, help="a train-maps run with 8 moves (default: train one)")
    parser.add_argument("--maps", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--queries", type=int, default=100)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "planning.json")
    args = parser.parse_args()
    from steerable.maps.movingai import benchmark_folder

    args.maps = benchmark_folder(args.maps)

    from steerable.cli import main as steerable

    runs = {4: args.run4, 8: args.run8}
    for moves, run in runs.items():
        if run is None:
            runs[moves] = Path(tempfile.mkdtemp()) / f"maps{moves}"
            if steerable(["train", "maps", "--out", str(runs[moves]), "--seed", "0", "--moves", str(moves)]) != 0:
                sys.exit("training failed")
    maps: dict[str, dict[str, dict]] = {"4": {}, "8": {}}
    for family, name in MAPS.items():
        for moves, run in runs.items():
            out = Path(tempfile.mkdtemp()) / f"{name}.json"
            argv = ["bench", "planning", str(run), "--map", str(args.maps / f"{name}.map"), "--moves", str(moves)]
            argv += ["--scen", str(scen_of(args.maps, name)), "--queries", str(args.queries), "--json", str(out)]
            if steerable(argv) != 0:
                sys.exit(f"bench planning failed on {name}")
            data = json.loads(out.read_text())
            entry = {key: data[key] for key in ("map", "width", "height", "model_seconds", "value_iteration")}
            maps[str(moves)][family] = entry | {"name": name, "summary": data["summary"], "machine": data["machine"]}
    data = {"queries": args.queries, "command": "python scripts/planning_bench.py", "moves": maps}
    args.out.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
