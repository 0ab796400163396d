"""The paper's agent on a small terrain map (docs/results.md, Terrain), beside ours: what breaks when its
bi-directional editing meets costs.

The paper's agent, unchanged but for the reward: ASIL + RND learns the grid task on the map's walls with each
step's reward minus the cost of the cell it enters (`steerable.envs.vector.terrain_task`: the world's expected
costs, its noise averaged out); every episode's walk is edited into D_s, each sample's return the sub-goal
reward r' minus the segment's cost, and the paper's SIL sub-goal network learns from D_s and steers. Its
bi-directional editing reverses each walk with the inverse module's actions and assumes the reversed walk
costs what the walk cost. With the cost on the cell entered that is false: the reversed step
``p_{k+1} -> p_k`` pays for ``p_k``, the forward step paid for ``p_{k+1}``. Three variants of the editing
(`TrainConfig.reverse_cost`, `TrainConfig.editing`):

- ``paper``: bi-directional, a reversed step costed as the forward step (the paper's assumption);
- ``entered``: bi-directional, a reversed step costed as entering its cell was observed to cost (ours);
- ``forward_only``: no reversed walks.

Measured: how often, and by how much, the paper's reversed step costs are wrong (against the world's true
costs, which only this measurement reads), and each variant's steering: success and true cost over the
optimum on held-out scenarios, beside ours (`steerable train terrain`: A* over learned costs) and the
terrain-blind planner.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from steerable.config import TrainConfig
from steerable.envs.registry import GRID
from steerable.envs.vector import terrain_task
from steerable.envs.world import World
from steerable.evaluation.controllers import WeightedController
from steerable.evaluation.scenarios import ScenarioSet
from steerable.evaluation.terrain_costs import measured
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.terrain import TerrainMap
from steerable.methods.paper.controllers import SubgoalController
from steerable.methods.paper.train import train
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.train import train_terrain
from steerable.subgoals.editing import EditSettings, Segments, reverse_segments, reverse_step_costs, trim_off_grid
from steerable.subgoals.learn import learn_subgoals
from steerable.subgoals.walks import Trajectory

PAPER_VARIANTS: dict[str, tuple[str, str]] = {
    "paper": ("bidirectional", "forward"),
    "entered": ("bidirectional", "entered"),
    "forward_only": ("forward", "entered"),
}
"""name -> (editing, reverse_cost) of the sub-goal network's D_s."""


def paper_config(episodes: int, seed: int) -> TrainConfig:
    """The paper's agent: A2C + SIL + RND, the SIL sub-goal network learned after the policy from every
    episode's walk (Algorithm 1 edits every episode); no step shaping (the costs are the shaping here)."""
    return TrainConfig(episodes=episodes, seed=seed, subgoal_objective="sil", shaping=False, subgoal_schedule="after")


def reverse_cost_error(walks: Sequence[Trajectory], grid_map: GridMap, costs: np.ndarray) -> dict[str, float]:
    """Over every reversed step of ``walks``: the share whose cost under the paper's assumption differs from
    its true cost (the cost of the cell it enters), the mean absolute error, and the same for ``entered``
    (unknown first cells left out)."""
    trimmed = [trim_off_grid(w.positions, w.actions, w.left_grid) for w in walks]
    segments = Segments.of([grid_map.cells_of(p) for p, _ in trimmed], [a for _, a in trimmed], [0] * len(walks))
    flat = costs.reshape(-1)
    here, there = segments.step_cells()
    moved = segments.cells[here] != segments.cells[there]
    step_costs = np.where(moved, flat[segments.cells[there]], 0.0)
    order_cells = _reversed_entered_cells(segments)
    truth = flat[order_cells]
    out: dict[str, float] = {"reversed_steps": float(len(truth))}
    for rule in ("forward", "entered"):
        assumed = reverse_step_costs(segments, step_costs, EditSettings(reverse_cost=rule))
        known = np.isfinite(assumed)
        error = np.abs(assumed[known] - truth[known])
        out[f"{rule}_wrong_share"] = float(np.mean(error > 1e-9)) if len(error) else 0.0
        out[f"{rule}_mean_abs_error"] = float(error.mean()) if len(error) else 0.0
        out[f"{rule}_unknown_share"] = float(1.0 - known.mean()) if len(known) else 0.0
    return out


def _reversed_entered_cells(segments: Segments) -> np.ndarray:
    """The cell each step of the reversed walks enters (``p_k`` for the step ``p_{k+1} -> p_k``), in their order."""
    order = reverse_segments(segments, np.arange(len(segments.actions))).actions
    here, _ = segments.step_cells()
    return segments.cells[here[order]]


def terrain_paper(
    terrain: TerrainMap,
    world: World,
    start: Pos,
    target: Pos,
    scenario_set: ScenarioSet,
    *,
    episodes: int,
    seed: int = 0,
) -> dict[str, Any]:
    """The experiment on ``terrain`` in ``world`` (see the module's docstring): the paper's agent trained for
    ``episodes`` from ``start`` to ``target``, its three editing variants and ours steered on the held-out
    ``scenario_set``."""
    began = time.perf_counter()
    true_costs = world.cell_costs(terrain)  # the env's truth: it builds the task's rewards, and measures
    grid_map = terrain.with_marks(start, target).grid_map
    task = terrain_task(grid_map, np.where(terrain.passable, true_costs, 0.0), GRID.goal_reward)
    config = paper_config(episodes, seed)
    result = train(config.replace(editing="none"), task)
    policy_seconds = time.perf_counter() - began
    out: dict[str, Any] = {
        "map": terrain.source,
        "episodes": episodes,
        "seed": seed,
        "env_steps": int(result.summary["env_steps"]),
        "policy_success": float(result.summary["final_success_rate"]),
        "policy_reaches_target": bool(result.summary["policy_reaches_target"]),
        "policy_seconds": policy_seconds,
        "reverse_cost_error": reverse_cost_error(result.trajectories, grid_map, true_costs),
        "variants": {},
    }
    for name, (editing, reverse_cost) in PAPER_VARIANTS.items():
        variant = config.replace(editing=editing, reverse_cost=reverse_cost)
        learner = learn_subgoals(result.trajectories, inverse=result.nets.inverse, config=variant, task=task)
        controller = SubgoalController(learner.net, terrain.grid_map)
        out["variants"][name] = {**measured(controller, scenario_set, true_costs), "edit_stats": learner.stats}
    ours = train_terrain(terrain, world, TerrainConfig(seed=seed, effects=False), start=start)
    learned = ours.model.cost_grid(terrain)
    blind = np.where(terrain.passable, 1.0, np.inf)
    out["ours"] = {
        **measured(WeightedController(terrain.grid_map, learned, 4), scenario_set, true_costs),
        "env_steps": int(ours.summary["env_steps"]),
    }
    out["blind"] = measured(WeightedController(terrain.grid_map, blind, 4), scenario_set, true_costs)
    out["wall_seconds"] = time.perf_counter() - began
    return out
