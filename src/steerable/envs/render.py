"""Pictures of a grid for ``render()``: an RGB array and an ANSI text frame."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from steerable.maps.grid_map import GridMap, Pos

CELL_PX = 16

COLOURS: Mapping[str, tuple[int, int, int]] = {
    ".": (245, 245, 245),
    "#": (60, 60, 60),
    "grid": (210, 210, 210),
    "goal": (60, 170, 80),
    "agent": (220, 50, 50),
    "key": (235, 190, 40),
    "penalty": (150, 60, 160),
    "door": (120, 80, 40),
}


def render_rgb(
    grid_map: GridMap,
    agent: Pos,
    *,
    goal: Pos | None = None,
    extra: Mapping[str, Iterable[Pos]] | None = None,
    cell_px: int = CELL_PX,
    ground: np.ndarray | None = None,
) -> np.ndarray:
    """An ``(H * cell_px, W * cell_px, 3)`` uint8 picture: walls dark, goal green, agent red.

    ``extra`` maps a colour name of `COLOURS` to cells to paint (key-door uses it for keys and doors);
    ``ground`` (H, W, 3) uint8 colours each cell (a terrain map's kinds), else all one light grey.
    """
    img = np.empty((grid_map.height, grid_map.width, 3), dtype=np.uint8)
    img[:] = COLOURS["."] if ground is None else ground
    img[grid_map.wall_mask] = COLOURS["#"]
    for name, cells in (extra or {}).items():
        for x, y in cells:
            img[y, x] = COLOURS[name]
    if goal is not None:
        img[goal[1], goal[0]] = COLOURS["goal"]
    img[agent[1], agent[0]] = COLOURS["agent"]
    img = img.repeat(cell_px, axis=0).repeat(cell_px, axis=1)
    # Thin grid lines so single cells stay countable.
    img[::cell_px, :] = COLOURS["grid"]
    img[:, ::cell_px] = COLOURS["grid"]
    return img


def render_ansi(
    grid_map: GridMap, agent: Pos, *, goal: Pos | None = None, marks: Mapping[Pos, str] | None = None
) -> str:
    """The map as text: ``A`` agent, ``G`` goal, ``#`` wall, ``.`` free; ``marks`` adds other letters."""
    rows = [list(row) for row in grid_map.to_rows(marks=False)]
    for (x, y), char in (marks or {}).items():
        rows[y][x] = char
    if goal is not None:
        rows[goal[1]][goal[0]] = "G"
    rows[agent[1]][agent[0]] = "A"
    return "\n".join("".join(row) for row in rows) + "\n"
