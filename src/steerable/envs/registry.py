"""Every env id of steerable and its defaults, in one table; ``register_envs`` runs on ``import steerable``, or
as soon as Gymnasium is imported after it (`steerable._register_with_gymnasium`)."""

from __future__ import annotations

from dataclasses import dataclass

from steerable.errors import InputError
from steerable.maps.grid_map import GridMap, Pos


@dataclass(frozen=True)
class GridDefaults:
    """The paper's simple 2D grid (docs/protocol.md, Environments)."""

    width: int = 20
    """Columns."""
    height: int = 20
    """Rows."""
    start: Pos = (19, 19)
    """Training start ``(x, y)``: the bottom-right corner."""
    target: Pos = (0, 0)
    """Training target ``(x, y)``: the top-left corner."""
    max_steps: int = 200
    """Steps per episode before truncation."""
    goal_reward: float = 30.0
    """Reward on reaching the target (all other rewards are 0)."""


GRID = GridDefaults()


def default_map() -> GridMap:
    """The default 20 x 20 open grid with start [19, 19] and target [0, 0]."""
    return GridMap.open(GRID.width, GRID.height, start=GRID.start, target=GRID.target)


@dataclass(frozen=True)
class TerrainDefaults:
    """``steerable/Terrain-v0`` made with no arguments: a small shipped map and world."""

    map_file: str = "terrain.map"
    """In ``steerable/data/maps``: 24 x 16, painted with every kind (`steerable.maps.terrain.paint_terrain`)."""
    world: str = "lakes"
    """In ``steerable/data/worlds``: ``lakes`` (ground 1, forest 2, swamp 3.2, rock 4.5, water 6; noise 0.15);
    ``roads`` ships beside it (forest 0.5, cheaper than ground)."""
    start: Pos = (0, 3)
    max_steps: int = 1000


TERRAIN = TerrainDefaults()


@dataclass(frozen=True)
class EnvEntry:
    id: str
    entry_point: str
    summary: str


ENVS: tuple[EnvEntry, ...] = (
    EnvEntry("steerable/Grid-v0", "steerable.envs.grid:GridEnv", "the paper's 2D grid, fixed start and target"),
    EnvEntry(
        "steerable/GoalGrid-v0",
        "steerable.envs.goal_grid:GoalGridEnv",
        "the same grid, goal-conditioned (Dict observations, random goal per episode)",
    ),
    EnvEntry(
        "steerable/KeyDoor-v0",
        "steerable.envs.keydoor:KeyDoorEnv",
        "the key-door domain: four walled stages, each cleared through its door with its key",
    ),
    EnvEntry(
        "steerable/Terrain-v0",
        "steerable.envs.terrain:TerrainEnv",
        "any map with kinds of ground, each step costing what a world says (terrain_map=, world=; default: a "
        "small shipped map in the shipped lakes world)",
    ),
)


def check_env_args(render_mode: str | None, max_steps: int, render_modes: list[str]) -> None:
    """The constructor checks every env shares: a known render mode and a positive episode length."""
    if render_mode is not None and render_mode not in render_modes:
        raise InputError(f"render_mode must be one of {render_modes}, got {render_mode!r}")
    if max_steps < 1:
        raise InputError(f"max_steps must be at least 1, got {max_steps}")


def register_envs() -> None:
    """Register every env of `ENVS` with Gymnasium (idempotent)."""
    import gymnasium as gym

    for entry in ENVS:
        if entry.id not in gym.registry:
            # Episodes are truncated by the envs themselves (``max_steps``), so no TimeLimit wrapper.
            gym.register(id=entry.id, entry_point=entry.entry_point)
