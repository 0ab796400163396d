"""``steerable train terrain``: learn what each kind of ground of a map costs, and what it does besides (slip,
hazard, one way), from the agent's own steps (docs/protocol.md, Terrain). The run it trains is
`steerable.methods.terrain.run.TerrainRun`.

The environment (`steerable.envs.terrain.TerrainEnv`) holds the world; the agent
(`steerable.methods.terrain.agent.TerrainExplorer` and its cost model) sees only the map, where it stands and each
step's observed cost.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.terrain import TerrainMap, read_terrain
from steerable.methods.terrain.agent import CostModel, KindCosts, TerrainExplorer
from steerable.methods.terrain.config import TerrainConfig
from steerable.methods.terrain.effects import KindEffectsLearner
from steerable.planning.bfs import regions

if TYPE_CHECKING:
    from steerable.envs.world import World


@dataclass
class TerrainResult:
    """What `train_terrain` returns: the learned model and what the walk did."""

    config: TerrainConfig
    terrain: TerrainMap
    start: Pos
    model: CostModel
    summary: dict[str, Any]
    path: list[Pos] = field(repr=False)
    """Every cell the walk stood on, the start first (after a death, the start again)."""
    effects: KindEffectsLearner | None = None
    """What it learned ground does besides its cost (``config.effects``)."""


def make_model(config: TerrainConfig) -> CostModel:
    """The cost model ``config`` names, untrained."""
    if config.model == "shade":
        from steerable.methods.terrain.shade import ShadeCosts

        return ShadeCosts(seed=config.seed)
    return KindCosts(precision=config.precision, least=config.least)


def first_cell_of_largest(grid_map: GridMap) -> Pos:
    """The first cell, row by row, of the map's largest region: where a walk starts."""
    labels, sizes = regions(grid_map)
    y, x = np.argwhere(labels == int(np.argmax(sizes)))[0]
    return int(x), int(y)


EFFECTS_LEAST_BUDGET = 3000
"""The least default budget where the walk learns effects: a slip chance near 0.3 known to a standard error of
0.03 takes about 230 moves from its kind, whatever the map's size, so a tiny map's two steps a free cell would
stop it half-learned (on the shipped 12 x 9 bridge.map: 140 steps, swamp's slip 0.11 of 0.3, the ledge not
found). The walk stops sooner once everything it can reach is known (bridge.map: about 1,000 to 2,100 steps)."""


def train_terrain(
    terrain: TerrainMap | str | Path,
    world: World | str | Path,
    config: TerrainConfig,
    *,
    start: Pos | None = None,
    progress: Callable[[dict[str, float]], None] | None = None,
) -> TerrainResult:
    """Walk ``terrain`` in ``world`` from ``start`` (else the map's ``S``, else the first cell of its largest
    region: a Moving AI map's ``S`` is swamp, not a start), learning each kind's cost (and, with
    ``config.effects``, its slip, whether it kills and its one way), until the models want nothing more that it
    can reach or ``config.steps`` (default: one step per free cell of the start's region, two with effects)
    run out. A step onto a hazard ends the run: the walk goes on from the start, and the summary counts the
    deaths. Only the env reads ``world``'s costs and effects; the map is read with the letters it names as
    kinds (`read_terrain`: ``S`` among them is swamp, not the start)."""
    from steerable.envs.terrain import TerrainEnv
    from steerable.envs.world import World, read_world

    began = time.perf_counter()
    world = world if isinstance(world, World) else read_world(world)
    terrain = read_terrain(terrain, kinds=world.letters)
    if start is None and terrain.grid_map.start is None:
        start = first_cell_of_largest(terrain.grid_map)
    env = TerrainEnv(terrain_map=terrain, world=world, moves=config.moves, start=start, max_steps=2**62)
    env.reset(seed=config.seed)
    start = env.start
    labels, sizes = regions(terrain.grid_map)
    region = int(sizes[labels[start[1], start[0]]])
    learns_effects = config.effects and config.model == "table"  # a shade network's every colour is no kind
    budget = config.steps if config.steps is not None else region * (2 if learns_effects else 1)
    if config.steps is None and learns_effects:
        budget = max(budget, EFFECTS_LEAST_BUDGET)  # a slip chance asks its moves whatever the map's size
    model = make_model(config)
    effects = KindEffectsLearner(slip_error=config.slip_error) if learns_effects else None
    explorer = TerrainExplorer(terrain, model, config.moves, effects)
    position, path, steps, deaths = start, [start], 0, 0
    report_every = max(1, budget // 50)
    while steps < budget:
        action = explorer.act(position)
        if action is None:
            break
        _, _, ended, _, info = env.step(action)
        landed = info["position"]
        explorer.observe(position, action, landed, info["cost"], ended=ended)
        position = landed
        steps += 1
        if ended:  # a hazard (there is no target): the run goes on from the start
            deaths += 1
            env.reset()
            position = start
            explorer.restarted()
        path.append(position)
        if progress is not None and steps % report_every == 0:
            progress({"episodes": steps, "coverage": steps / budget, "sps": steps / (time.perf_counter() - began)})
    model.finish(terrain)
    reached = {terrain.label_at(p) for p in path}
    if effects is not None:
        reached |= {label for label, k in effects.kinds.items() if k.deaths}
    in_region = {terrain.labels[k] for k in np.unique(terrain.kinds[labels == labels[start[1], start[0]]])}
    summary = {
        "env_steps": steps,
        "train_seconds": time.perf_counter() - began,
        "region_cells": region,
        "steps_per_free_cell": steps / region,
        "budget": budget,
        "stopped": "learned" if steps < budget else "budget",
        "kinds": len(terrain.labels),
        "kinds_stepped_on": len(reached),
        "kinds_in_region_never_stepped_on": sorted(in_region - reached)[:20],
        "deaths": deaths,
    }
    return TerrainResult(config, terrain, start, model, summary, path, effects)
