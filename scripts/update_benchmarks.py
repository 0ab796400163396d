"""Write BENCHMARKS.md from a bench.json (default: results/bench/bench.json, the latest full run)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from steerable.experiments.bench import bench_markdown

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "results" / "bench" / "bench.json"

HEADER = """Rerun on your machine: `pip install -e '.[bench]'` (the peers, Stable-Baselines3), then
`steerable bench --out DIR` (about 13 minutes; `--quick` about 2.5), then copy
`DIR/bench.json` to `results/bench/bench.json` and run `make benchmarks` to rewrite this file from it.

"""


def render(source: Path = SOURCE) -> str:
    results = json.loads(source.read_text())
    return bench_markdown(results, command="steerable bench --out DIR").replace("\n\n", "\n\n" + HEADER, 1)


if __name__ == "__main__":
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else SOURCE
    (ROOT / "BENCHMARKS.md").write_text(render(source))
    sys.stdout.write("updated BENCHMARKS.md\n")
