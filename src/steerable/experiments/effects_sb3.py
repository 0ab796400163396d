"""Stable-Baselines3 beside ours on a small world that pushes back (docs/protocol.md, Effects; `steerable
reproduce effects`). Needs the ``bench`` extra.

The world: the shipped ``bridge.map`` in ``thaw``, a bridge of slippery swamp between two lakes (9 moves across,
each of its 8 swamp moves slipping into a lake 15% of the time), the way round over the top 13 moves and down
a ledge that is entered only southwards, and the longer way round below. Two tasks: ``across`` (west to east:
the optimal policy goes round the top and down the ledge) and ``back`` (east to west: the ledge cannot be
climbed, so the optimum goes round below).

- **Ours**: `train_terrain` from the west end (the walk it takes, the deaths it costs), then one policy over
  what it learned steers both tasks, and any other.
- **SB3 DQN**, its best shot: one model a task (a goal fixed in training, so no goal to generalise to), on the
  same env (`steerable/Terrain-v0`, the same slips from the same rule), with what a tabular task wants handed
  to it: the cell as a one-hot observation; a random start every episode, drawn from every free cell that
  does not kill (read from the world: a help ours is not given), so the far side of the map is seen from the
  first episode; and a reward it can learn from: the env's minus cost, a bump -1 (a free bump would be an
  endless safe stay) and a hazard -100 (else drowning ends the costs, the cheapest way out). Settings: lr
  1e-3, one update a step, target every 500 steps, exploration over the first 20% of its steps. They were
  chosen by hand in trials on this world: SB3's default DQN, and PPO with the cell's coordinates or one-hot
  as observation, stayed at or below 15% of plays arriving from the start in 60,000 to 200,000 steps; a
  tabular Q-learner on the same rewards found the way round in about 20,000.

Every ``eval_every`` steps SB3's greedy policy plays the task's ``rollouts`` with the world's chance, the same
seed and rule as ours (`rollout_rows`); its best is the highest success share, then the lowest mean cost, and
the steps to its best the first evaluation that reached it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from steerable.envs.terrain import TerrainEnv, shipped_map_path
from steerable.envs.world import World
from steerable.evaluation.controllers import StepByStep
from steerable.evaluation.policies import ExpectedCostController
from steerable.evaluation.rollouts import optimal_expected, rollout_rows
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.experiments.parallel import Budget
from steerable.maps.grid_map import Pos
from steerable.maps.terrain import TerrainMap, read_terrain
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.train import train_terrain
from steerable.planning.effects import Effects

SMALL_MAP = "bridge.map"
SMALL_WORLD_TASKS: tuple[tuple[str, Pos, Pos], ...] = (("across", (1, 3), (10, 3)), ("back", (10, 3), (1, 3)))
"""Each task: its name, start and target on `SMALL_MAP`."""
OURS_STEPS = 3000
"""Ours walks until it has learned every kind (a tiny map asks more steps a cell than a big one: a slip chance
to 0.03 takes about 230 moves from swamp whatever the map's size), or this many steps."""
LEG_BUDGET = 100
"""Steps a rollout's leg may take, and SB3's episode length."""
DEATH_REWARD, BUMP_REWARD = -100.0, -1.0
DQN_PARAMS: dict[str, Any] = {
    "learning_rate": 1e-3,
    "learning_starts": 1000,
    "exploration_fraction": 0.2,
    "target_update_interval": 500,
    "train_freq": 1,
    "batch_size": 64,
}


SMALL_BUDGETS = {
    "full": {"sb3_steps": 50_000, "eval_every": 2500, "rollouts": 20},
    "quick": {"sb3_steps": 3000, "eval_every": 1000, "rollouts": 5},
}
"""The small world's settings (`budget_of`): SB3's env steps, how often it is evaluated, rollouts a task."""


class SB3Task(gym.Wrapper[Any, Any, Any, Any]):
    """`TerrainEnv` as SB3 learns it best here (the module's doc): the cell one-hot, a random start each episode,
    a bump and a hazard priced; counts the episodes that ended on a hazard (``deaths``)."""

    def __init__(self, env: TerrainEnv) -> None:
        super().__init__(env)
        self.terrain = env.terrain
        # a help the env gives it and ours is not given: no start on a cell that kills
        self.cells = [(int(x), int(y)) for y, x in np.argwhere(env.terrain.passable & ~env.effects.hazard)]
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(self.terrain.width * self.terrain.height,))
        self.deaths = 0

    def one_hot(self, pos: Pos) -> np.ndarray:
        obs = np.zeros(self.terrain.width * self.terrain.height, dtype=np.float32)
        obs[pos[1] * self.terrain.width + pos[0]] = 1.0
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, Any]:
        self.env.reset(seed=seed)
        start = self.cells[int(self.env.unwrapped.np_random.integers(len(self.cells)))]
        _, info = self.env.reset(options={"start": start})
        return self.one_hot(start), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        _, reward, terminated, truncated, info = self.env.step(action)
        if info["bumped"]:
            reward = BUMP_REWARD
        if info["hazard"]:
            reward = DEATH_REWARD
            self.deaths += 1
        return self.one_hot(info["position"]), float(reward), terminated, truncated, info


@dataclass
class SB3Controller(StepByStep):
    """An SB3 model of one task as a controller of the rollouts (its greedy move from the cell it stands on)."""

    model: Any
    task: SB3Task

    def act(self, position: Pos, goal: Pos) -> int:
        action, _ = self.model.predict(self.task.one_hot(position), deterministic=True)
        return int(action)


def task_player(
    terrain: TerrainMap, truth: Effects, task: tuple[str, Pos, Pos], rollouts: int
) -> tuple[float | None, Callable[[Callable[[], Any]], dict[str, Any]]]:
    """The optimal expected cost of ``task`` (name, start, target), and what plays it: a fresh controller of
    ``make`` each of ``rollouts`` plays with the world's chance (seed 0), its success, hazards and cost back."""
    name, start, target = task
    scenarios = ScenarioSet((Scenario(name, start, (), target),), terrain.grid_map, budget_per_subgoal=LEG_BUDGET)
    optimum = optimal_expected(truth, scenarios.scenarios[0])

    def play(make: Callable[[], Any]) -> dict[str, Any]:
        row = rollout_rows(
            make, truth, scenarios, rollouts=rollouts, seed=0, budget_per_leg=LEG_BUDGET, optima=[optimum]
        )
        return {key: row[0][key] for key in ("success_share", "hazard_share", "mean_cost", "cost_ratio")}

    return optimum[0], play


def sb3_task(
    terrain: TerrainMap, world: World, truth: Effects, task: tuple[str, Pos, Pos], budget: Budget, seed: int
) -> dict[str, Any]:
    """DQN trained on one task for ``budget.sb3_steps``, its greedy policy played every ``eval_every`` steps."""
    import torch
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    name, start, target = task
    torch.set_num_threads(1)
    env = SB3Task(TerrainEnv(terrain_map=terrain, world=world, start=start, target=target, max_steps=LEG_BUDGET))
    model = DQN("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **DQN_PARAMS)
    optimum, play = task_player(terrain, truth, task, budget.rollouts)
    curve: list[dict[str, Any]] = []

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % budget.eval_every == 0:
                played = play(lambda: SB3Controller(model, env))
                curve.append({"env_steps": self.num_timesteps, "deaths": env.deaths, **played})
            return True

    began = time.perf_counter()
    model.learn(total_timesteps=budget.sb3_steps, callback=Evaluate())
    best = max(curve, key=lambda c: (c["success_share"], -(c["mean_cost"] or np.inf)))
    first = next(
        c
        for c in curve
        if c["success_share"] >= best["success_share"]
        and (best["mean_cost"] is None or (c["mean_cost"] or np.inf) <= best["mean_cost"] + 1e-9)
    )
    return {
        "task": name,
        "optimal_expected_cost": optimum,
        "best": best,
        "steps_to_best": first["env_steps"],
        "deaths_to_best": first["deaths"],
        "final": curve[-1],
        "curve": curve,
        "seconds": time.perf_counter() - began,
    }


def ours_small(terrain: TerrainMap, world: World, truth: Effects, budget: Budget, seed: int) -> dict[str, Any]:
    """Ours: one walk from the first task's start, then its policy over what it learned plays every task."""
    began = time.perf_counter()
    result = train_terrain(
        terrain, world, TerrainConfig(moves=4, steps=OURS_STEPS, seed=seed), start=SMALL_WORLD_TASKS[0][1]
    )
    assert result.effects is not None
    learned = result.effects.effects(terrain, result.model.cost_grid(terrain), 4)
    solved: dict[Any, Any] = {}
    tasks = []
    for task in SMALL_WORLD_TASKS:
        optimum, play = task_player(terrain, truth, task, budget.rollouts)
        played = play(lambda: ExpectedCostController(terrain.grid_map, learned, shared=solved))
        tasks.append({"task": task[0], "optimal_expected_cost": optimum, **played})
    summary = result.summary
    return {
        "env_steps": summary["env_steps"],
        "deaths": summary["deaths"],
        "tasks": tasks,
        "seconds": time.perf_counter() - began,
    }


def small_world(world: World, budget: Budget, *, seed: int = 0) -> dict[str, Any]:
    """Ours and SB3 DQN on `SMALL_MAP` in ``world`` (the module's doc)."""
    terrain = read_terrain(shipped_map_path(SMALL_MAP))
    truth = world.cell_effects(terrain, 4)
    return {
        "map": SMALL_MAP,
        "budget": dict(budget),
        "dqn": DQN_PARAMS,
        "ours": ours_small(terrain, world, truth, budget, seed),
        "sb3_dqn": [sb3_task(terrain, world, truth, task, budget, seed) for task in SMALL_WORLD_TASKS],
    }
