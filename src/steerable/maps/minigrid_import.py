"""Minigrid layouts as ASCII maps (the ``minigrid`` extra): a test bed of floor plans the agent never trains on.

Walls and lava become ``#``; doors (open, closed or locked) become ``.``; every other object is a free cell.
Cells the agent cannot reach (outside MultiRoom's rooms) become ``#``, and the map is cropped to the bounding
box of the free cells. The agent's start is ``S`` and a goal square, when there is one, ``G``.
"""

from __future__ import annotations

from collections import deque

from steerable.errors import InputError, require_extra
from steerable.maps.grid_map import GridMap

BLOCKING = frozenset({"wall", "lava"})


def from_minigrid(env_id: str, seed: int) -> GridMap:
    """The layout of Minigrid env ``env_id`` after ``reset(seed=seed)``."""
    require_extra("minigrid", "minigrid", "steerable maps from-minigrid")
    import gymnasium as gym
    import minigrid  # noqa: F401  (registers the MiniGrid-* envs)

    try:
        env = gym.make(env_id)
    except gym.error.Error as err:
        raise InputError(f"unknown Minigrid env {env_id!r} ({(str(err).splitlines() or [''])[0][:80]})") from None
    try:
        env.reset(seed=seed)
        base = env.unwrapped
        grid = getattr(base, "grid", None)
        if grid is None or not hasattr(base, "agent_pos"):
            raise InputError(f"{env_id} is not a Minigrid env")
        width, height = grid.width, grid.height
        blocked, goal = set(), None
        for y in range(height):
            for x in range(width):
                cell = grid.get(x, y)
                if cell is not None and cell.type in BLOCKING:
                    blocked.add((x, y))
                elif cell is not None and cell.type == "goal":
                    goal = (x, y)
        start = (int(base.agent_pos[0]), int(base.agent_pos[1]))
    finally:
        env.close()
    reachable = _reachable(width, height, blocked, start)
    xs = [x for x, _ in reachable]
    ys = [y for _, y in reachable]
    x0, y0 = min(xs), min(ys)
    w, h = max(xs) - x0 + 1, max(ys) - y0 + 1
    walls = frozenset((x - x0, y - y0) for y in range(y0, y0 + h) for x in range(x0, x0 + w) if (x, y) not in reachable)
    shift = lambda p: None if p is None or p not in reachable else (p[0] - x0, p[1] - y0)  # noqa: E731
    return GridMap(w, h, walls, shift(start), shift(goal))


def _reachable(width: int, height: int, blocked: set[tuple[int, int]], start: tuple[int, int]) -> set[tuple[int, int]]:
    seen, queue = {start}, deque([start])
    while queue:
        x, y = queue.popleft()
        for nxt in ((x, y - 1), (x, y + 1), (x - 1, y), (x + 1, y)):
            if 0 <= nxt[0] < width and 0 <= nxt[1] < height and nxt not in blocked and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen
