"""Draw every picture under docs/ from today's code, and record what each was drawn from (``make figures``).

Matplotlib's output is not byte-stable across versions, so the check is on a picture's inputs, not its pixels:
``docs/figures.json`` holds, per picture, a hash of the maps, stages, scenario files and page files it shows.
tests/test_docs.py recomputes the hashes and fails, naming the command to run, when a picture is stale.

Usage: python scripts/figures.py           draw the pictures and write docs/figures.json
       python scripts/figures.py --record docs/web.png   only record the inputs of a picture made elsewhere
                                            (the page's screenshot, `make screenshot`)
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from collections.abc import Callable
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIDECAR = ROOT / "docs" / "figures.json"
DATA = resources.files("steerable") / "data"


def _text(*parts: str) -> bytes:
    return (DATA.joinpath(*parts)).read_bytes()


def _scenario_inputs(name: str) -> Callable[[], list[bytes]]:
    def inputs() -> list[bytes]:
        from steerable.evaluation.scenarios import load_scenarios

        data = json.loads(_text("scenarios", f"{name}.json"))
        if data.get("env") == "keydoor":
            the_map = _text("maps", "keydoor.txt")
        else:  # the map the set is steered on: its own, or the default grid
            the_map = "\n".join(load_scenarios(name).grid_map.to_rows()).encode()
        return [_text("scenarios", f"{name}.json"), the_map]

    return inputs


def _page_inputs() -> list[bytes]:
    static = resources.files("steerable") / "web" / "static"
    return [static.joinpath(name).read_bytes() for name in sorted(p.name for p in static.iterdir())]


def _draw_scenarios(name: str) -> Callable[[Path], None]:
    def draw(out: Path) -> None:
        command = [sys.executable, "-m", "steerable.cli", "scenarios", "draw", name, "--png", str(out), "--oracle"]
        subprocess.run(command, check=True, capture_output=True)

    return draw


def _draw_keydoor(out: Path) -> None:
    from steerable.evaluation.drawing import draw_keydoor_stages
    from steerable.maps.stages import default_stages

    draw_keydoor_stages(default_stages(), out)


SCENARIO_PICTURES = ("grid-26", "grid-20", "four-rooms", "keydoor")
FIGURES: dict[str, tuple[Callable[[], list[bytes]], Callable[[Path], None] | None]] = {
    **{f"docs/scenarios/{n}.png": (_scenario_inputs(n), _draw_scenarios(n)) for n in SCENARIO_PICTURES},
    "docs/keydoor.png": (lambda: [_text("maps", "keydoor.txt")], _draw_keydoor),
    "docs/web.png": (_page_inputs, None),  # the end-to-end test's screenshot: `make screenshot`
}
"""Each picture: what it is drawn from, and how `make figures` draws it (None: made by another command)."""


def input_hash(picture: str) -> str:
    inputs, _ = FIGURES[picture]
    digest = hashlib.sha256()
    for part in inputs():
        digest.update(hashlib.sha256(part).digest())
    return digest.hexdigest()


def recorded() -> dict[str, str]:
    return json.loads(SIDECAR.read_text()) if SIDECAR.exists() else {}


def record(pictures: list[str]) -> None:
    hashes = recorded()
    hashes.update({picture: input_hash(picture) for picture in pictures})
    SIDECAR.write_text(json.dumps(dict(sorted(hashes.items())), indent=2) + "\n")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--record"]:
        record(sys.argv[2:])
    else:
        drawn = []
        for picture, (_, draw) in FIGURES.items():
            if draw is not None:
                draw(ROOT / picture)
                drawn.append(picture)
        record(drawn)
    sys.stdout.write(f"updated {SIDECAR}\n")
