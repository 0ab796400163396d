"""``steerable/KeyDoor-v0``: the paper's key-door domain, four walled stages played in order (the stages
themselves: `steerable.maps.stages`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from steerable.envs.registry import check_env_args
from steerable.envs.render import render_ansi, render_rgb
from steerable.errors import InputError
from steerable.maps.grid_map import Actions, Pos
from steerable.maps.stages import Stage, default_stages, parse_stages

KEY_REWARD = 10.0
PENALTY_REWARD = -10.0
DOOR_REWARD = 100.0


class KeyDoorEnv(gym.Env[np.ndarray, np.int64]):
    """Clear four rooms in order: fetch each room's key, then walk through its door.

    ## Description
    Each stage is a walled room with a start, a key (bonus point), a penalty point and a door (target). The
    reward is sparse and the keys lie off the direct route to the doors, near the penalty points.

    ## Action Space
    ``Discrete(4)``: 0 up, 1 down, 2 left, 3 right (as `steerable/Grid-v0`).

    ## Observation
    float32 ``[x / (W - 1), y / (H - 1), stage / (stages - 1), has_key]``.

    ## Rewards
    +10 on entering the key cell the first time in a stage (the agent then holds the key); -10 on every entry
    into the penalty cell; +100 on entering the door holding the key, after which the next stage starts at its
    start cell without a key. The door without the key is an ordinary cell.

    ## Termination
    Through the last stage's door (``info["is_success"]``), or a move off the map. Truncation after
    ``max_steps`` steps. A move into a wall stays put.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}  # noqa: RUF012  (Gymnasium's API)

    def __init__(
        self,
        *,
        stages: Sequence[Stage] | str | None = None,
        max_steps: int = 200,
        render_mode: str | None = None,
    ) -> None:
        check_env_args(render_mode, max_steps, self.metadata["render_modes"])
        if stages is None:
            stages = default_stages()
        elif isinstance(stages, str):
            stages = parse_stages(stages)
        self.stages = tuple(stages)
        self.max_steps = max_steps
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(Actions))
        self.observation_space = spaces.Box(0.0, 1.0, shape=(4,), dtype=np.float32)
        self.stage = 0
        self.position: Pos = self.stages[0].start
        self.has_key = False
        self.num_steps = 0

    @property
    def current(self) -> Stage:
        return self.stages[self.stage]

    def _obs(self) -> np.ndarray:
        xy = self.current.grid_map.normalise(self.position)
        stage = self.stage / max(len(self.stages) - 1, 1)
        return np.array([xy[0], xy[1], stage, float(self.has_key)], dtype=np.float32)

    def _info(self, **extra: Any) -> dict[str, Any]:
        return {"position": self.position, "stage": self.stage, "has_key": self.has_key, **extra}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.stage = int((options or {}).get("stage", 0))
        if not 0 <= self.stage < len(self.stages):
            raise InputError(f"stage must be 0 to {len(self.stages) - 1}, got {self.stage}")
        self.position = self.current.start
        self.has_key = False
        self.num_steps = 0
        return self._obs(), self._info(left_grid=False)

    def step(self, action: np.int64 | int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        stage = self.current
        before = self.position
        self.position, left_grid = stage.grid_map.step(self.position, int(action))
        self.num_steps += 1
        reward, terminated, success = 0.0, left_grid, False
        entered = self.position != before
        if entered and self.position == stage.key and not self.has_key:
            reward += KEY_REWARD
            self.has_key = True
        if entered and self.position == stage.penalty:
            reward += PENALTY_REWARD
        if entered and self.position == stage.door and self.has_key:
            reward += DOOR_REWARD
            if self.stage == len(self.stages) - 1:
                terminated = success = True
            else:
                self.stage += 1
                self.position = self.current.start
                self.has_key = False
        truncated = not terminated and self.num_steps >= self.max_steps
        return self._obs(), reward, terminated, truncated, self._info(left_grid=left_grid, is_success=success)

    def render(self) -> np.ndarray | str | None:
        stage = self.current
        if self.render_mode == "rgb_array":
            extra = {"door": [stage.door], "penalty": [stage.penalty]}
            if not self.has_key:
                extra["key"] = [stage.key]
            return render_rgb(stage.grid_map, self.position, extra=extra)
        if self.render_mode == "ansi":
            marks = {stage.door: "D", stage.penalty: "P", **({} if self.has_key else {stage.key: "K"})}
            return render_ansi(stage.grid_map, self.position, marks=marks)
        return None
