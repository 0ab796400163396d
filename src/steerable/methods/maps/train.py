"""`steerable train maps`: the map-conditioned method, trained on a stream of generated maps.

Each training episode is a new map (`training_map`). On it, as in the paper's Algorithm 1 but with the map seen
by the sub-goal network:

1. **Explore** (`steerable.agent.explore.novelty_walk`): a walker led by a novelty count, ``1 / sqrt(N(s, a))``
   over the moves it tried (RND's predictor would generalise across maps it has only glimpsed), walks about
   twice as many steps as the map has free cells. Moves into walls stay put; a move off the map is kept as a
   transition that ends there.
2. **Inverse module** (`steerable.agent.inverse.CrossMapInverseLearner`), on offsets in cells, learns the action
   of every real move online; the reverse of each move comes from it, swapped: f(s', s).
3. **Bi-directional D_s** (`steerable.subgoals.transitions`): the walk and its reverse, with hindsight sub-goals
   (cells the walk visited): transitions for Bellman backups (``loss="td"``, ours) or hindsight returns edited
   from the walk in both directions (``loss="sil"``, the paper's lower-bound loss).
4. **Sub-goal network** (`steerable.subgoals.maps_net.MapsSubgoalNet`), which sees the map, learns from D_s only.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch.nn import functional

from steerable.agent.explore import novelty_walk
from steerable.agent.inverse import CrossMapInverseLearner
from steerable.agent.networks import InverseModule
from steerable.maps.generate import family_map
from steerable.maps.grid_map import GridMap
from steerable.methods.log import ProgressFn
from steerable.methods.maps.config import MapsConfig
from steerable.seeding import derive_seed, seed_everything
from steerable.subgoals.maps_net import MapsSubgoalNet, PatchNet
from steerable.subgoals.transitions import (
    MapSamples,
    hindsight_returns,
    reversed_moves,
    shaped_returns,
    wrong_reverse_moves,
)


@dataclass
class TrainMapsResult:
    config: MapsConfig
    net: MapsSubgoalNet | PatchNet
    inverse: InverseModule
    metrics: list[dict[str, float]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)


def training_map(config: MapsConfig, episode: int) -> GridMap:
    """The map of training episode ``episode``: its own seed stream, apart from any held-out map's."""
    rng = np.random.default_rng(derive_seed(config.seed, f"train-maps/{episode}"))
    family = config.families[episode % len(config.families)]
    side = int(rng.integers(config.min_side, config.max_side + 1))
    return family_map(family, side, side, int(rng.integers(2**31)), stream="train")


def train_maps(config: MapsConfig, *, progress: ProgressFn | None = None) -> TrainMapsResult:
    """Train the map-conditioned sub-goal network (and the inverse module) on ``config.episodes`` maps."""
    rng = seed_everything(config.seed)
    torch.manual_seed(derive_seed(config.seed, "maps-net"))
    net: MapsSubgoalNet | PatchNet = (
        MapsSubgoalNet(config.hidden, config.moves) if config.network == "planner" else PatchNet()
    )
    target = copy.deepcopy(net)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    inverse = CrossMapInverseLearner(config.inverse_hidden, num_moves=config.moves)
    buffer: list[MapSamples] = []
    metrics: list[dict[str, float]] = []
    started = time.perf_counter()
    env_steps = updates = wrong = reversed_total = 0
    coverage: list[float] = []
    losses: list[float] = []
    for episode in range(config.episodes):
        grid_map = training_map(config, episode)
        free = len(grid_map.free_cells)
        walk = novelty_walk(
            grid_map, int(config.walk_factor * free), rng, config.explore_epsilon, num_moves=config.moves
        )
        env_steps += len(walk.rows)
        coverage.append(float((walk.visits > 0).sum()) / free)
        moved = walk.rows[(walk.rows[:, :2] != walk.rows[:, 3:5]).any(1)]
        inverse.learn(moved, rng, config.inverse_updates)
        transitions, off = walk.rows, walk.off
        returns = None
        if config.loss == "sil":
            returns = hindsight_returns(walk.rows, rng, config.subgoals_per_step)
        if config.bidirectional:
            back = reversed_moves(moved, inverse)
            wrong += wrong_reverse_moves(back, grid_map)
            reversed_total += len(back)
            transitions = np.concatenate([transitions, back])
            off = np.concatenate([off, np.zeros(len(back), dtype=bool)])
            if returns is not None:
                # the reversed walk, p_T .. p_0 over its moves: edited the same way
                reverse_walk = back[::-1]
                returns = np.concatenate([returns, hindsight_returns(reverse_walk, rng, config.subgoals_per_step)])
        if returns is not None and config.shaping:
            returns = shaped_returns(returns, grid_map)
        goals = np.argwhere(walk.visits > 0)[:, ::-1]
        buffer.append(MapSamples(grid_map.wall_mask.copy(), transitions, off, goals, returns))
        del buffer[: -config.buffer_maps]
        for _ in range(config.updates_per_episode):
            loss = _update(net, target, optimizer, buffer, config, rng)
            losses.append(loss)
            updates += 1
            if config.network == "patch" and updates % 200 == 0:
                target.load_state_dict(net.state_dict())
        if (episode + 1) % max(1, config.episodes // 50) == 0 or episode + 1 == config.episodes:
            row = {
                "episodes": float(episode + 1),
                "global_step": float(env_steps),
                "updates": float(updates),
                "losses/subgoal": float(np.mean(losses[-50:])),
                "charts/coverage": float(np.mean(coverage[-50:])),
                "inverse/accuracy": inverse.accuracy(),
                "seconds": time.perf_counter() - started,
            }
            metrics.append(row)
            if progress is not None:
                progress(
                    {"episodes": episode + 1, "coverage": row["charts/coverage"], "sps": env_steps / row["seconds"]}
                )
    seconds = time.perf_counter() - started
    summary = {
        "episodes": config.episodes,
        "env_steps": env_steps,
        "updates": updates,
        "train_seconds": seconds,
        "env_steps_per_second": env_steps / max(seconds, 1e-9),
        "mean_coverage": float(np.mean(coverage)),
        "inverse_accuracy": inverse.accuracy(),
        "reverse_moves": reversed_total,
        "reverse_moves_wrong": wrong,
    }
    return TrainMapsResult(config, net, inverse.net, metrics, summary)


def _batch_of_one_shape(buffer: list[MapSamples], count: int, rng: np.random.Generator) -> list[MapSamples]:
    """``count`` maps of D_s (with replacement) that share the shape of one drawn at random."""
    first = buffer[int(rng.integers(len(buffer)))]
    same = [m for m in buffer if m.walls.shape == first.walls.shape]
    return [same[int(i)] for i in rng.integers(len(same), size=count)]


def _update(
    net: MapsSubgoalNet | PatchNet,
    target: MapsSubgoalNet | PatchNet,
    optimizer: torch.optim.Optimizer,
    buffer: list[MapSamples],
    config: MapsConfig,
    rng: np.random.Generator,
) -> float:
    maps = _batch_of_one_shape(buffer, config.batch_maps, rng)
    walls = torch.from_numpy(np.stack([m.walls for m in maps]))
    if isinstance(net, MapsSubgoalNet):
        loss = _planner_loss(net, walls, maps, config, rng)
    else:
        assert isinstance(target, PatchNet)
        loss = _patch_loss(net, target, walls, maps, config, rng)
    optimizer.zero_grad()
    loss.backward()
    torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
    optimizer.step()
    return float(loss.detach())


def _sample_rows(
    maps: list[MapSamples], config: MapsConfig, rng: np.random.Generator, *, returns: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per map of the batch, ``batch_transitions`` rows of its D_s: ``(map index, rows, off)``."""
    index, rows, offs = [], [], []
    for b, m in enumerate(maps):
        source = m.returns if returns else m.transitions
        assert source is not None
        if not len(source):
            continue
        pick = rng.integers(len(source), size=config.batch_transitions)
        index.append(np.full(len(pick), b))
        rows.append(source[pick])
        offs.append(np.zeros(len(pick), dtype=bool) if returns else m.off[pick])
    return np.concatenate(index), np.concatenate(rows), np.concatenate(offs)


def _planner_loss(
    net: MapsSubgoalNet, walls: torch.Tensor, maps: list[MapSamples], config: MapsConfig, rng: np.random.Generator
) -> torch.Tensor:
    if config.loss == "sil":
        index, rows, _ = _sample_rows(maps, config, rng, returns=True)
        # one sub-goal per map of the batch: plan for it, learn from the samples that name it
        goals = np.stack([rows[index == b][0, 3:5] for b in range(len(maps))])
        keep = (rows[:, 3:5] == goals[index]).all(1)
        index, rows = index[keep], rows[keep]
    else:
        index, rows, off = _sample_rows(maps, config, rng, returns=False)
        goals = np.stack([m.goals[int(rng.integers(len(m.goals)))] for m in maps])
    goal_t = torch.from_numpy(goals)
    values, _, _ = net.plan(walls, goal_t, hard=True)
    logits = net.move_logits(walls)
    moves = net.moves_for_learning(logits) if config.move_gradient == "straight_through" else torch.sigmoid(logits)
    floor = net.floor(walls)
    q = net.q_values(moves, values, floor)
    b, x, y, a = (torch.from_numpy(v) for v in (index, rows[:, 0], rows[:, 1], rows[:, 2]))
    picked = q[b, a, y, x]
    if config.loss == "sil":
        returns = torch.from_numpy(rows[:, 5]).float()
        return functional.smooth_l1_loss(torch.relu(returns - picked), torch.zeros_like(picked))
    nx, ny = torch.from_numpy(rows[:, 3]), torch.from_numpy(rows[:, 4])
    next_values = values[b, ny, nx]
    ahead = torch.where(torch.from_numpy(off), torch.full_like(next_values, floor), next_values)
    targets = ahead - 1.0 if net.num_moves == 4 else ahead - net.step_costs.view(-1)[a]
    loss = functional.smooth_l1_loss(picked, targets)
    if config.move_supervision:
        # what each experienced move did: it left its cell (to a new one, or off the map) or bumped
        left = torch.from_numpy(off | (rows[:, 3:5] != rows[:, :2]).any(1)).float()
        loss = loss + config.move_supervision * functional.binary_cross_entropy_with_logits(logits[b, a, y, x], left)
    return loss


PATCH_DISCOUNT = 0.98
PATCH_OFF_VALUE = -1.0 / (1.0 - PATCH_DISCOUNT)


def _patch_loss(
    net: PatchNet,
    target: PatchNet,
    walls: torch.Tensor,
    maps: list[MapSamples],
    config: MapsConfig,
    rng: np.random.Generator,
) -> torch.Tensor:
    index, rows, off = _sample_rows(maps, config, rng, returns=False)
    goals = np.stack([maps[b].goals[int(rng.integers(len(maps[b].goals)))] for b in index])
    planes = PatchNet.padded_planes(walls, net.radius)
    idx = torch.from_numpy(index)
    pos, nxt, goal = torch.from_numpy(rows[:, :2]), torch.from_numpy(rows[:, 3:5]), torch.from_numpy(goals)
    q = net(net.features(planes, idx, pos, goal)).gather(1, torch.from_numpy(rows[:, 2:3])).squeeze(1)
    with torch.no_grad():
        ahead = target(target.features(planes, idx, nxt, goal)).amax(1)
        arrived = (nxt == goal).all(1)
        ahead = torch.where(arrived, torch.zeros_like(ahead), ahead)
        targets = -1.0 + PATCH_DISCOUNT * ahead
        targets = torch.where(torch.from_numpy(off), torch.full_like(targets, PATCH_OFF_VALUE), targets)
    return functional.smooth_l1_loss(q, targets)
