"""The key-door domain's stages as data: a room's walls, start, key, penalty point and door, read from ASCII
blocks. What steering and evaluation need of the domain, without the env (`steerable.envs.keydoor`), so that
they load no Gymnasium."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from steerable.errors import InputError
from steerable.files import read_text_file
from steerable.maps.grid_map import GridMap, Pos, parse_rows

KEYDOOR_CHARS = frozenset(".#SKPD")


@dataclass(frozen=True)
class Stage:
    """One room: its walls and start (as a `GridMap`), the key, the penalty point and the door."""

    grid_map: GridMap
    key: Pos
    penalty: Pos
    door: Pos

    @property
    def start(self) -> Pos:
        assert self.grid_map.start is not None
        return self.grid_map.start


def parse_stages(text: str, *, source: str = "key-door map") -> tuple[Stage, ...]:
    """Stages from ASCII blocks separated by blank lines: ``#`` wall, ``S`` start, ``K`` key, ``P`` penalty,
    ``D`` door, ``.`` floor; exactly one of each mark per stage, every stage the same size."""
    blocks = [b.strip("\n").split("\n") for b in text.replace("\r", "").strip("\n").split("\n\n") if b.strip()]
    stages = []
    for k, rows in enumerate(blocks):
        where = f"{source}: stage {k + 1}"
        try:
            cells = parse_rows(rows, allowed=KEYDOOR_CHARS)
        except InputError as err:
            raise InputError(f"{where}: {err}") from None
        marks = {}
        for char in "SKPD":
            found = cells.get(char, [])
            if len(found) != 1:
                raise InputError(f"{where}: needs exactly one {char}, found {len(found)}")
            marks[char] = found[0]
        grid_map = GridMap(len(rows[0]), len(rows), frozenset(cells.get("#", [])), marks["S"], marks["D"])
        stages.append(Stage(grid_map, marks["K"], marks["P"], marks["D"]))
    if not stages:
        raise InputError(f"{source}: no stages")
    if len({(s.grid_map.width, s.grid_map.height) for s in stages}) > 1:
        raise InputError(f"{source}: every stage must have the same size")
    return tuple(stages)


def stage_rows(stage: Stage) -> list[str]:
    """The ASCII rows of a stage, as `parse_stages` reads them."""
    rows = [list(row) for row in stage.grid_map.to_rows(marks=False)]
    for char, (x, y) in (("S", stage.start), ("K", stage.key), ("P", stage.penalty), ("D", stage.door)):
        rows[y][x] = char
    return ["".join(row) for row in rows]


def stages_from_file(path: str | Path) -> tuple[Stage, ...]:
    """Stages from a text file of ASCII blocks separated by blank lines (see `parse_stages`)."""
    return parse_stages(read_text_file(path, "key-door stages file"), source=str(path))


def stages_or_default(path: str | Path | None) -> tuple[Stage, ...]:
    """The stages in ``path`` (a ``--map`` file), or the shipped four without one."""
    return stages_from_file(path) if path else default_stages()


def default_stages() -> tuple[Stage, ...]:
    """The four shipped stages (``steerable/data/maps/keydoor.txt``, pictured in docs/keydoor.png)."""
    text = (resources.files("steerable") / "data" / "maps" / "keydoor.txt").read_text("utf-8")
    return parse_stages(text, source="keydoor.txt")
