"""A query over per-cell costs on 1024 x 1024 maps: our weighted A* beside pyastar2d with the same weights, by
`steerable bench planning --world`, into results/bench/weighted.json for BENCHMARKS.md.

Usage: python scripts/weighted_bench.py [--maps DIR] [--queries N] [--out FILE]

Each Moving AI map of at least 512 a side is tiled to 1024 x 1024 (`steerable.bench.weighted.tiled_passable`), its free
cells painted with kinds of ground (`steerable.maps.terrain.paint_terrain`, seed 1), and benched in three
worlds: the shipped ``lakes`` (costs 1 to 6) and ``roads`` (0.5 to 8: a kind cheaper than ground, so the
heuristic's scale below 1 is exercised), and ``smooth``, a cost grid in [1, 6] that changes cell by cell
(`steerable.bench.weighted.smooth_costs`); each with 4 moves (pyastar2d's rule is then ours, and every cost is checked)
and 8 (its diagonals cut corners and pay the cell's weight alone: times only).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
WORLDS = ("lakes", "roads", "smooth")


def main() -> None:
    from steerable.bench.weighted import MIN_SIDE, SIDE, smooth_costs, tiled_passable
    from steerable.envs.world import shipped_world_path
    from steerable.maps.grid_map import GridMap
    from steerable.maps.movingai import benchmark_folder
    from steerable.maps.terrain import paint_terrain, write_terrain
    from steerable.maps.wallset import WallSet

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", type=Path, help="the Moving AI maps (default: $STEERABLE_MAPS)")
    parser.add_argument("--queries", type=int, default=100)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "weighted.json")
    args = parser.parse_args()
    folder = benchmark_folder(args.maps)
    results: dict[str, dict[str, dict[str, object]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for path in sorted(folder.glob("*.map")):
            found = GridMap.from_file(path)
            if min(found.width, found.height) < MIN_SIDE:
                continue
            passable = tiled_passable(path)
            letters = paint_terrain(GridMap(SIDE, SIDE, walls=WallSet(~passable)), 1)
            map_file = write_terrain(work / f"{path.stem}-{SIDE}.map", letters)
            np.save(work / f"{path.stem}-smooth.npy", smooth_costs(passable.shape, 0))
            smooth = work / f"{path.stem}-smooth.json"
            smooth.write_text(json.dumps({"costs": f"{path.stem}-smooth.npy"}))
            worlds = {"lakes": shipped_world_path("lakes"), "roads": shipped_world_path("roads"), "smooth": smooth}
            for world in WORLDS:
                for moves in (4, 8):
                    out = work / f"{path.stem}-{world}-{moves}.json"
                    command = [
                        *(str(Path(sys.executable).parent / "steerable"), "bench", "planning"),
                        *("--map", str(map_file), "--world", str(worlds[world]), "--moves", str(moves)),
                        *("--queries", str(args.queries), "--seed", "1", "--json", str(out)),
                    ]
                    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
                    data = json.loads(out.read_text())
                    data.pop("queries")
                    results.setdefault(path.stem, {})[f"{world}/{moves}"] = data
                    print(path.stem, world, moves, f"{data['ratio_mean']:.2f} x", flush=True)
    command = "python scripts/weighted_bench.py"
    args.out.write_text(json.dumps({"command": command, "side": SIDE, "queries": args.queries, "maps": results}))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
