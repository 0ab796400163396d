"""Hashes of what training wrote, timings left out: to show that a change keeps the same numbers.

Usage: python scripts/fingerprint.py DIR > before.json   (DIR: run directories or reproductions, any depth)
Each safetensors file is hashed array by array, each metrics.jsonl row by row and each other JSON file
whole, with every key that holds a timing, peak memory, the machine or the command removed. Run the same
commands before and after a change, into the same DIR (the terrain and effects reproductions write the paths
of the maps they paint into their results), and compare the two outputs with diff.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

from safetensors.numpy import load_file

TIMING = ("second", "sps", "machine", "elapsed", "command", "wall", "ms_per", "_ms", "rss")
"""Keys that hold a measurement of the run (a time, a rate, memory) or where and how it ran: left out."""


def untimed(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items() if not any(t in k.lower() for t in TIMING)}
    if isinstance(value, list):
        return [untimed(v) for v in value]
    return value


def digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True).encode()).hexdigest()[:16]


def fingerprint(root: Path) -> dict[str, str]:
    out = {}
    for path in sorted(root.rglob("*")):
        name = str(path.relative_to(root))
        if path.suffix == ".safetensors":
            arrays = load_file(path)
            h = hashlib.sha256()
            for key in sorted(arrays):
                h.update(key.encode())
                h.update(arrays[key].tobytes())
            out[name] = h.hexdigest()[:16]
        elif path.name == "metrics.jsonl":
            out[name] = digest([untimed(json.loads(line)) for line in path.read_text().splitlines()])
        elif path.suffix == ".json" and "tb" not in path.parts:
            out[name] = digest(untimed(json.loads(path.read_text())))
    return out


if __name__ == "__main__":
    if len(sys.argv) != 2 or not Path(sys.argv[1]).is_dir():
        sys.exit(f"usage: {sys.argv[0]} DIR")
    json.dump(fingerprint(Path(sys.argv[1])), sys.stdout, indent=1, sort_keys=True)
    sys.stdout.write("\n")
