"""Grid maps: ASCII parsing, geometry and the one-step dynamics every env and planner shares (the rule of a
move itself is `steerable.maps.moves`).

Positions are ``(x, y)`` tuples: x is the column (0 at the left), y the row (0 at the top), as in Minigrid.
Map rows use ``.`` for a free cell, ``#`` for a wall, ``S`` for the start and ``G`` for the target.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property, lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from steerable.errors import InputError
from steerable.files import read_text_file
from steerable.maps.moves import DIAGONAL_COST as DIAGONAL_COST
from steerable.maps.moves import MOVES, MOVES_8, step_on
from steerable.maps.moves import move_cost as move_cost
from steerable.maps.movingai import is_movingai_map
from steerable.maps.movingai import parse_map as parse_movingai_map
from steerable.maps.wallset import Pos, WallSet

GRID_CHARS = frozenset(".#SG")


class Actions(IntEnum):
    """The four moves; values are the action indices of every env."""

    UP = 0
    DOWN = 1
    LEFT = 2
    RIGHT = 3


def moves_of(num_moves: int) -> tuple[Pos, ...]:
    """`MOVES` (4) or `MOVES_8` (8)."""
    if num_moves not in (4, 8):
        raise InputError(f"moves are 4 or 8, got {num_moves}")
    return MOVES if num_moves == 4 else MOVES_8


def parse_rows(rows: Sequence[str], *, allowed: Iterable[str] = GRID_CHARS) -> dict[str, list[Pos]]:
    """Read ASCII rows into the positions of every character, checking shape and alphabet.

    Raises `InputError` for ragged or empty rows and for characters outside ``allowed``.
    """
    allowed = frozenset(allowed)
    if isinstance(rows, str) or not isinstance(rows, Sequence) or not rows:
        raise InputError("a map is a non-empty list of equally long rows")
    if not isinstance(rows[0], str):
        raise InputError("map row 0 is not a string")
    width = len(rows[0])
    cells: dict[str, list[Pos]] = {}
    for y, row in enumerate(rows):
        if not isinstance(row, str):
            raise InputError(f"map row {y} is not a string")
        if len(row) != width or width == 0:
            raise InputError(f"map row {y} has {len(row)} cells, row 0 has {width}")
        for x, char in enumerate(row):
            if char not in allowed:
                raise InputError(f"map row {y} has {char!r} at column {x}; allowed: {''.join(sorted(allowed))}")
            cells.setdefault(char, []).append((x, y))
    return cells


@dataclass(frozen=True)
class GridMap:
    """A rectangular grid with walls and an optional start and target.

    Frozen and hashable, so planners can cache distances per map.
    """

    width: int
    height: int
    walls: AbstractSet[Pos] = frozenset()
    """A `frozenset`, or for a map read from a Moving AI file a `WallSet` (its mask: one byte a cell)."""
    start: Pos | None = None
    target: Pos | None = None

    def __eq__(self, other: object) -> bool:
        """Same size, walls and marks. The walls are compared by a digest of their mask, computed once per map:
        caches keyed by maps compare them on every hit, and two equal sets of 881,493 walls took 0.23 s."""
        if self is other:
            return True
        if not isinstance(other, GridMap):
            return NotImplemented
        same = (self.width, self.height, self.start, self.target) == (
            other.width,
            other.height,
            other.start,
            other.target,
        )
        return same and self.walls_digest == other.walls_digest

    def __hash__(self) -> int:
        return hash((self.width, self.height, self.walls_digest, self.start, self.target))

    @cached_property
    def walls_digest(self) -> bytes:
        """A 16-byte digest of the wall mask (BLAKE2b): what equality and hashing read of the walls."""
        return hashlib.blake2b(np.packbits(self.wall_mask).tobytes(), digest_size=16).digest()

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise InputError(f"a map needs at least one cell, got {self.width} x {self.height}")
        for label, pos in (("start", self.start), ("target", self.target)):
            if pos is not None and not self.is_free(pos):
                raise InputError(f"the {label} {list(pos)} is off the map or on a wall")

    @classmethod
    def open(cls, width: int, height: int, *, start: Pos | None = None, target: Pos | None = None) -> GridMap:
        """A map with no walls."""
        return cls(width, height, frozenset(), start, target)

    @classmethod
    def from_rows(cls, rows: Sequence[str]) -> GridMap:
        """Parse ASCII rows (``.`` ``#`` ``S`` ``G``); at most one ``S`` and one ``G``."""
        cells = parse_rows(rows)
        marks = {}
        for char, label in (("S", "start"), ("G", "target")):
            found = cells.get(char, [])
            if len(found) > 1:
                raise InputError(f"a map has at most one {char} ({label}), found {len(found)}")
            marks[label] = found[0] if found else None
        return cls(len(rows[0]), len(rows), frozenset(cells.get("#", [])), marks["start"], marks["target"])

    @classmethod
    def of(cls, source: str | Path | GridMap) -> GridMap:
        """``source`` itself, or the map in its file (`from_file`): a server that keeps its maps read passes
        them, a command line passes their files."""
        return source if isinstance(source, GridMap) else cls.from_file(source)

    @classmethod
    def from_file(cls, path: str | Path) -> GridMap:
        """Read a map from a text file: a Moving AI ``.map`` (it starts with ``type``; `steerable.maps.movingai`),
        else ASCII rows (blank lines at the ends are ignored)."""
        path = Path(path)
        text = read_text_file(path, "map file")
        if is_movingai_map(text):
            layout = parse_movingai_map(text, source=path)
            return cls(layout.width, layout.height, layout.walls)
        rows = [line.rstrip("\r") for line in text.strip("\n").split("\n")]
        try:
            return cls.from_rows(rows)
        except InputError as err:
            raise InputError(f"{path}: {err}") from None

    def to_rows(self, *, marks: bool = True) -> list[str]:
        """The map as ASCII rows; ``marks=False`` leaves out ``S`` and ``G``."""
        grid = np.where(self.wall_mask, ord("#"), ord(".")).astype(np.uint8)  # 1024 x 1024 in milliseconds
        if marks:
            for char, pos in (("S", self.start), ("G", self.target)):
                if pos is not None:
                    grid[pos[1], pos[0]] = ord(char)
        return [row.tobytes().decode("ascii") for row in grid]

    @cached_property
    def wall_mask(self) -> np.ndarray:
        """Boolean array of shape (height, width), True on walls."""
        if isinstance(self.walls, WallSet):
            return self.walls.mask
        mask = np.zeros((self.height, self.width), dtype=bool)
        if self.walls:
            xy = np.fromiter((c for pos in self.walls for c in pos), dtype=np.int64, count=2 * len(self.walls))
            mask[xy[1::2], xy[0::2]] = True
        return mask

    @cached_property
    def free_cells(self) -> list[Pos]:
        """Every cell that is not a wall, row by row."""
        return [(int(x), int(y)) for y, x in np.argwhere(~self.wall_mask)]

    def in_bounds(self, pos: Pos) -> bool:
        return 0 <= pos[0] < self.width and 0 <= pos[1] < self.height

    def is_free(self, pos: Pos) -> bool:
        """On the map and not a wall."""
        return self.in_bounds(pos) and pos not in self.walls

    def same_layout(self, other: GridMap) -> bool:
        """Same size and walls; start and target marks do not count."""
        return (self.width, self.height, self.walls_digest) == (other.width, other.height, other.walls_digest)

    def step(self, pos: Pos, action: int) -> tuple[Pos, bool]:
        """One move of `MOVES_8` (0-3 are the four of `MOVES`): returns ``(next_pos, left_grid)``, by the rule
        of `steerable.maps.moves.step_on`.

        A move off the grid returns the old position with ``left_grid=True``; a move into a wall stays put, and
        so does a diagonal that would cut a corner (a wall beside it).
        """
        dx, dy = MOVES_8[action]
        nx, ny, left = step_on.py_func(self.wall_mask, pos[0], pos[1], dx, dy)
        return (int(nx), int(ny)), bool(left)

    def cells_of(self, positions: np.ndarray) -> np.ndarray:
        """Cell numbers ``y * width + x`` of positions (N, 2): the index of the tabulated dynamics and of D_s."""
        positions = np.asarray(positions)
        return positions[..., 1] * self.width + positions[..., 0]

    def positions_of(self, cells: np.ndarray) -> np.ndarray:
        """Positions ``[x, y]`` (N, 2) of cell numbers, the inverse of `cells_of`."""
        cells = np.asarray(cells)
        positions = np.empty((*cells.shape, 2), dtype=cells.dtype)
        np.divmod(cells, self.width, out=(positions[..., 1], positions[..., 0]))
        return positions

    def normalise(self, pos: Pos) -> np.ndarray:
        """The observation of a position: float32 ``[x / (W - 1), y / (H - 1)]`` (0 on a 1-cell axis)."""
        return np.array(
            [pos[0] / max(self.width - 1, 1), pos[1] / max(self.height - 1, 1)],
            dtype=np.float32,
        )

    def describe(self) -> str:
        return f"{self.width}x{self.height} map with {len(self.walls)} walls"


def as_pos(value: object) -> Pos:
    """Coerce ``[x, y]`` (list, tuple or array of two integers) to a position tuple."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)) or len(value) != 2:
        raise InputError(f"a position is [x, y], got {value!r}")
    x, y = value[0], value[1]
    if isinstance(x, bool) or isinstance(y, bool) or not all(isinstance(v, (int, np.integer)) for v in (x, y)):
        raise InputError(f"a position is two integers [x, y], got {value!r}")
    return int(x), int(y)


class Transitions(NamedTuple):
    """The tabulated dynamics of a map; cells are numbered ``y * width + x``."""

    next_cell: np.ndarray
    """(num_cells, 4) int64: the cell after each action (the same cell for a wall bump or leaving)."""
    leaves: np.ndarray
    """(num_cells, 4) bool: the action leaves the grid."""
    obs: np.ndarray
    """(num_cells, 2) float32: the observation of each cell."""


@lru_cache(maxsize=64)
def tabulate(grid_map: GridMap) -> Transitions:
    """`Transitions` of ``grid_map``, from `GridMap.step` (cached per map, read-only)."""
    num_cells = grid_map.width * grid_map.height
    next_cell = np.zeros((num_cells, len(Actions)), dtype=np.int64)
    leaves = np.zeros((num_cells, len(Actions)), dtype=bool)
    obs = np.zeros((num_cells, 2), dtype=np.float32)
    for y in range(grid_map.height):
        for x in range(grid_map.width):
            cell = y * grid_map.width + x
            obs[cell] = grid_map.normalise((x, y))
            for action in Actions:
                (nx, ny), left = grid_map.step((x, y), action)
                next_cell[cell, action] = ny * grid_map.width + nx
                leaves[cell, action] = left
    freeze_arrays(next_cell, leaves, obs)
    return Transitions(next_cell, leaves, obs)


def freeze_arrays(*arrays: np.ndarray) -> None:
    """Make ``arrays`` read-only: tables shared by every caller (and cached) must not be written."""
    for array in arrays:
        array.setflags(write=False)
