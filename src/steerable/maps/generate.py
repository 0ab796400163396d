"""Maps as data: rooms joined by doorways, mazes with and without loops, scattered obstacles.

Every generator takes a size and a seed and returns a `GridMap` whose free cells are all connected; the same
seed gives the same map. Sizes run from `MIN_SIDE` to `MAX_SIDE` cells a side.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import GridMap
from steerable.seeding import derive_seed

MIN_SIDE, MAX_SIDE = 7, 32
KINDS = ("rooms", "maze", "obstacles")


def parse_size(text: str) -> tuple[int, int]:
    """``W`` or ``WxH`` to ``(width, height)``, each within ``MIN_SIDE..MAX_SIDE``."""
    parts = text.lower().split("x")
    try:
        if len(parts) not in (1, 2):
            raise ValueError
        width, height = int(parts[0]), int(parts[-1])
    except ValueError:
        raise InputError(f"a size is W or WxH (whole numbers), got {text!r}") from None
    check_size(width, height)
    return width, height


def check_size(width: int, height: int) -> None:
    for side, value in (("width", width), ("height", height)):
        if not MIN_SIDE <= value <= MAX_SIDE:
            raise InputError(f"a map's {side} is {MIN_SIDE} to {MAX_SIDE} cells, got {value}")


def generate_map(kind: str, width: int, height: int, seed: int, *, loops: float = 0.0) -> GridMap:
    """A ``width`` x ``height`` map of ``kind`` (one of `KINDS`) from ``seed``.

    ``loops`` (mazes only) is the share of the maze's remaining inner walls knocked out, each opening a loop.
    """
    if kind not in KINDS:
        raise InputError(f"unknown map kind {kind!r}; choose from {', '.join(KINDS)}")
    check_size(width, height)
    if not 0.0 <= loops <= 1.0:
        raise InputError(f"loops is a share from 0 to 1, got {loops}")
    if loops and kind != "maze":
        raise InputError("loops apply to mazes only")
    rng = np.random.default_rng(derive_seed(seed, f"maps/{kind}/{width}x{height}/{loops}"))
    walls = _GENERATORS[kind](width, height, rng, loops)
    walls = _keep_largest_component(walls)
    return GridMap(width, height, frozenset((int(x), int(y)) for y, x in zip(*np.nonzero(walls), strict=True)))


def _rooms(width: int, height: int, rng: np.random.Generator, _loops: float) -> np.ndarray:
    """Recursive division: split a room by a wall with one or two doorways until rooms are small."""
    walls = np.zeros((height, width), dtype=bool)
    doors = np.zeros_like(walls)
    min_room = 3

    def split(x0: int, y0: int, x1: int, y1: int) -> None:  # the room is [x0, x1) x [y0, y1)
        w, h = x1 - x0, y1 - y0
        can_v, can_h = w >= 2 * min_room + 1, h >= 2 * min_room + 1
        if not (can_v or can_h) or (w * h <= 36 and rng.random() < 0.5):
            return
        vertical = can_v and (not can_h or w > h or (w == h and rng.random() < 0.5))
        lo, hi = (x0, x1) if vertical else (y0, y1)
        choices = [
            c for c in range(lo + min_room, hi - min_room) if not _touches_door(doors, c, vertical, x0, y0, x1, y1)
        ]
        if not choices:
            return
        at = int(rng.choice(choices))
        span = range(y0, y1) if vertical else range(x0, x1)
        cells = [(at, s) if vertical else (s, at) for s in span]
        for x, y in cells:
            walls[y, x] = True
        for i in rng.choice(len(cells), size=min(len(cells), int(rng.integers(1, 3))), replace=False):
            x, y = cells[int(i)]
            walls[y, x], doors[y, x] = False, True
        if vertical:
            split(x0, y0, at, y1)
            split(at + 1, y0, x1, y1)
        else:
            split(x0, y0, x1, at)
            split(x0, at + 1, x1, y1)

    split(0, 0, width, height)
    return walls


def _touches_door(doors: np.ndarray, at: int, vertical: bool, x0: int, y0: int, x1: int, y1: int) -> bool:
    """Whether a wall at ``at`` would close a doorway of the room's own walls (the cells just outside it)."""
    height, width = doors.shape
    if vertical:
        return bool((y0 > 0 and doors[y0 - 1, at]) or (y1 < height and doors[y1, at]))
    return bool((x0 > 0 and doors[at, x0 - 1]) or (x1 < width and doors[at, x1]))


def _maze(width: int, height: int, rng: np.random.Generator, loops: float) -> np.ndarray:
    """A depth-first maze on the even cells (corridors one cell wide); ``loops`` knocks out inner walls."""
    walls = np.ones((height, width), dtype=bool)
    cw, ch = (width + 1) // 2, (height + 1) // 2
    seen = np.zeros((ch, cw), dtype=bool)
    stack = [(int(rng.integers(cw)), int(rng.integers(ch)))]
    seen[stack[0][1], stack[0][0]] = True
    walls[2 * stack[0][1], 2 * stack[0][0]] = False
    while stack:
        cx, cy = stack[-1]
        options = [
            (cx + dx, cy + dy)
            for dx, dy in ((0, -1), (0, 1), (-1, 0), (1, 0))
            if 0 <= cx + dx < cw and 0 <= cy + dy < ch and not seen[cy + dy, cx + dx]
        ]
        if not options:
            stack.pop()
            continue
        nx, ny = options[int(rng.integers(len(options)))]
        seen[ny, nx] = True
        walls[2 * ny, 2 * nx] = False
        walls[cy + ny, cx + nx] = False  # the wall between the two cells
        stack.append((nx, ny))
    # An even side leaves a last odd column or row: dead-end stubs off the maze's cells, no loops.
    if width % 2 == 0:
        walls[0::2, width - 1] = False
    if height % 2 == 0:
        walls[height - 1, 0::2] = False
    if loops:
        inner = [
            (x, y)
            for y in range(height)
            for x in range(width)
            if walls[y, x] and (x % 2) != (y % 2) and x < 2 * cw - 1 and y < 2 * ch - 1 and _between_cells(walls, x, y)
        ]
        count = round(loops * len(inner))
        for i in rng.choice(len(inner), size=count, replace=False) if count else []:
            x, y = inner[int(i)]
            walls[y, x] = False
    return walls


def _between_cells(walls: np.ndarray, x: int, y: int) -> bool:
    height, width = walls.shape
    if x % 2:  # between (x - 1, y) and (x + 1, y)
        return x + 1 < width and not walls[y, x - 1] and not walls[y, x + 1]
    return y + 1 < height and not walls[y - 1, x] and not walls[y + 1, x]


def _obstacles(width: int, height: int, rng: np.random.Generator, _loops: float) -> np.ndarray:
    """Single cells and short bars scattered over about a quarter of the map."""
    walls = np.zeros((height, width), dtype=bool)
    target = rng.uniform(0.18, 0.3) * width * height
    while walls.sum() < target:
        x, y = int(rng.integers(width)), int(rng.integers(height))
        length = int(rng.integers(1, 4))
        if rng.random() < 0.5:
            walls[y, x : x + length] = True
        else:
            walls[y : y + length, x] = True
    return walls


def _keep_largest_component(walls: np.ndarray) -> np.ndarray:
    """Walls in every free cell outside the largest connected component: all free cells then connect."""
    height, width = walls.shape
    label = np.full(walls.shape, -1, dtype=np.int64)
    sizes: list[int] = []
    for y0, x0 in zip(*np.nonzero(~walls), strict=True):
        if label[y0, x0] >= 0:
            continue
        k, stack, size = len(sizes), [(int(x0), int(y0))], 0
        label[y0, x0] = k
        while stack:
            x, y = stack.pop()
            size += 1
            for nx, ny in ((x, y - 1), (x, y + 1), (x - 1, y), (x + 1, y)):
                if 0 <= nx < width and 0 <= ny < height and not walls[ny, nx] and label[ny, nx] < 0:
                    label[ny, nx] = k
                    stack.append((nx, ny))
        sizes.append(size)
    if not sizes:
        raise InputError("a generated map has no free cell")
    return label != int(np.argmax(sizes))


_GENERATORS: dict[str, Callable[[int, int, np.random.Generator, float], np.ndarray]] = {
    "rooms": _rooms,
    "maze": _maze,
    "obstacles": _obstacles,
}


FAMILIES: dict[str, tuple[str, float]] = {
    "rooms": ("rooms", 0.0),
    "maze": ("maze", 0.0),
    "maze-loops": ("maze", 0.2),
    "obstacles": ("obstacles", 0.0),
}
"""The families of map that training and the held-out tables name: a kind and its share of loops."""


def family_map(family: str, width: int, height: int, seed: int, *, stream: str = "") -> GridMap:
    """A map of ``family`` (see `FAMILIES`); ``stream`` keeps training maps apart from held-out ones."""
    if family not in FAMILIES:
        raise InputError(f"unknown map family {family!r}; choose from {', '.join(FAMILIES)}")
    kind, loops = FAMILIES[family]
    return generate_map(kind, width, height, derive_seed(seed, stream) if stream else seed, loops=loops)
