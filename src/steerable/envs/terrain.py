"""``steerable/Terrain-v0``: walk a map whose kinds of ground cost what a world says (docs/protocol.md, Terrain).

The env holds the world (`steerable.envs.world`), the truth: each step reports the cost it was observed to
take. What an agent sees of the map is its `TerrainMap` (which kind lies where, and each cell's colour), never
the world.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from steerable.envs.registry import TERRAIN, check_env_args
from steerable.envs.render import render_ansi, render_rgb
from steerable.envs.world import World, read_world
from steerable.errors import InputError
from steerable.maps.grid_map import Pos, as_pos, moves_of
from steerable.maps.terrain import TerrainMap, read_terrain
from steerable.planning.effects import Effects


def shipped_map_path(name: str) -> Path:
    """A map shipped in ``steerable/data/maps`` (the env's default, ``terrain.map``, among them)."""
    return Path(str(resources.files("steerable") / "data" / "maps" / name))


class TerrainEnv(gym.Env[np.ndarray, np.int64]):
    """Walk a terrain map; every step costs what the world says of the cell it enters, seen through noise.

    ## Description
    Any map with kinds of ground (a Moving AI ``.map``, ASCII rows or a PNG; `steerable.maps.terrain`) and any
    world (`steerable.envs.world`: a file, or a shipped world by name); with neither, the shipped 24 x 16 map
    in the ``lakes`` world, from [0, 3]. With a target, an episode ends on reaching it; without, it runs until
    truncation (``max_steps``, 1,000).

    ## Action Space
    ``Discrete(4)`` (up, down, left, right) or ``Discrete(8)`` (and the diagonals, `MOVES_8`).

    ## Observation
    float32 ``[x / (W - 1), y / (H - 1)]`` in [0, 1]; the map itself is ``env.terrain`` (what lies where, not
    what it costs).

    ## Rewards
    Minus the observed cost of the step: its length (1, or sqrt 2 for a diagonal) times the cost of the cell
    entered, times a factor uniform in [1 - noise, 1 + noise]. A move into a wall, across a corner or off the
    map stays put and costs 0 (``info["bumped"]``; the rule of a move, `steerable.maps.moves`). Where the
    world's kinds slip, kill or are one-way, a move follows `steerable.planning.effects` (a slip drawn from the
    env's own generator; a slip against a wall stays and pays a straight step's cost of the cell stood on; a
    one-way cell entered against its way is a bump).

    ## Termination
    Reaching the target, if there is one; entering a hazard (``info["hazard"]``, a failure). Truncation after
    ``max_steps`` steps.

    ## Info
    ``cost`` (the observed cost), ``position``, ``kind`` (the label of the cell stood on), ``bumped``,
    ``hazard``.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}  # noqa: RUF012  (Gymnasium's API)

    def __init__(
        self,
        *,
        terrain_map: TerrainMap | str | Path | None = None,
        world: World | str | Path | None = None,
        moves: int = 4,
        start: Pos | None = None,
        target: Pos | None = None,
        max_steps: int = TERRAIN.max_steps,
        render_mode: str | None = None,
    ) -> None:
        check_env_args(render_mode, max_steps, self.metadata["render_modes"])
        if terrain_map is None:
            terrain_map = shipped_map_path(TERRAIN.map_file)
            start = start if start is not None else TERRAIN.start
        world = world if world is not None else TERRAIN.world
        self._world = world if isinstance(world, World) else read_world(world)
        self.terrain = read_terrain(terrain_map, kinds=self._world.letters)  # every letter it names is a kind
        self._effects = self._world.cell_effects(self.terrain, moves)  # refuses a kind the world does not name
        self._moves = moves_of(moves)
        self.num_moves = moves
        start = as_pos(start) if start is not None else self.terrain.grid_map.start
        if start is None:
            raise InputError(
                "the terrain map needs a start: an S on its ASCII rows (where the world does not name S), or give "
                "one (--start X,Y)"
            )
        if target is not None:
            target = as_pos(target)
        for label, pos in (("start", start), ("target", target)):
            if pos is not None and not self.terrain.grid_map.is_free(pos):
                raise InputError(f"the {label} {list(pos)} is off the map or on a wall")
        self.start: Pos = start
        self.target: Pos | None = target
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(moves)
        self.observation_space = spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
        self.position: Pos = start
        self.num_steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.position = self.start
        if options and options.get("start") is not None:
            pos = as_pos(options["start"])
            if not self.terrain.grid_map.is_free(pos):
                raise InputError(f"the start {list(pos)} is off the map or on a wall")
            self.position = pos
        self.num_steps = 0
        return self.terrain.grid_map.normalise(self.position), self._info(0.0, bumped=False, hazard=False)

    def step(self, action: np.int64 | int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action = int(action)
        if not 0 <= action < self.num_moves:
            raise InputError(f"actions are 0 to {self.num_moves - 1}, got {action}")
        # a slip is drawn only where the cell can slip: a world without slip draws as it always did
        out, bumped = self._effects.sample(self.position, action, self.np_random)
        cost = 0.0
        if not bumped:
            factor = 1.0 + self._world.noise * (2.0 * self.np_random.random() - 1.0)
            cost = out.cost * factor
            self.position = out.landed
        self.num_steps += 1
        reached = self.target is not None and self.position == self.target
        terminated = reached or out.hazard
        truncated = not terminated and self.num_steps >= self.max_steps
        obs = self.terrain.grid_map.normalise(self.position)
        return obs, -cost, terminated, truncated, self._info(cost, bumped=bumped, hazard=out.hazard)

    @property
    def effects(self) -> Effects:
        """What every move of this env follows: the world's truth (`steerable.planning.effects`), for yardsticks
        (the optimal policy over the truth) and baselines that are handed it; never for the agent."""
        return self._effects

    def _info(self, cost: float, *, bumped: bool, hazard: bool) -> dict[str, Any]:
        return {
            "cost": cost,
            "position": self.position,
            "kind": self.terrain.label_at(self.position),
            "bumped": bumped,
            "hazard": hazard,
        }

    def render(self) -> np.ndarray | str | None:
        if self.render_mode == "rgb_array":
            return render_rgb(self.terrain.grid_map, self.position, goal=self.target, ground=self.terrain.colours)
        if self.render_mode == "ansi":
            return render_ansi(self.terrain.grid_map, self.position, goal=self.target)
        return None
