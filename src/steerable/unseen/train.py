"""`steerable train maps`: learn to steer on a stream of generated maps, then on maps never seen.

Each training episode is a new map. On it:

1. **Exploration.** A walker driven by a novelty bonus, ``1 / sqrt(N(s, a))`` over the moves it tried (the
   count term of the key-door work; RND's predictor would generalise across maps it has only glimpsed), walks
   about twice as many steps as the map has free cells. Moves into walls stay put; a move off the map is kept
   as a transition that ends there.
2. **Inverse module.** `InverseModule`, on offsets in cells, learns the action of every real move online; the
   reverse of each move comes from it, swapped: f(s', s).
3. **Bi-directional D_s.** The walk and its reverse, with hindsight sub-goals (cells the walk visited), are the
   sub-goal samples: transitions for Bellman backups (``loss="td"``, ours) or hindsight returns edited from the
   walk in both directions (``loss="sil"``, the paper's lower-bound loss).
4. **Sub-goal network.** `MapPlanner`, which sees the map, learns from D_s only.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
import torch
from torch.nn import functional

from steerable.agent.networks import InverseModule
from steerable.envs.generate import FAMILIES, MAX_SIDE, MIN_SIDE, family_map
from steerable.envs.maps import GridMap
from steerable.errors import InputError
from steerable.seeding import derive_seed, seed_everything
from steerable.unseen.net import MapPlanner, PatchNet

ProgressFn = Callable[[dict[str, float]], None]


@dataclass(frozen=True)
class MapsConfig:
    """Settings of `steerable train maps` (every one can be given in a ``--config`` file)."""

    episodes: int = 1500
    """Training maps, one exploration walk each."""
    min_side: int = 7
    max_side: int = 12
    """Training maps are squares of a side drawn from ``min_side..max_side``."""
    families: tuple[str, ...] = ("rooms", "maze", "maze-loops", "obstacles")
    walk_factor: float = 2.0
    """Exploration steps per free cell of the map."""
    explore_epsilon: float = 0.1
    """Share of the explorer's moves drawn at random instead of by novelty."""
    network: str = "planner"
    """``planner`` (value iteration over a learned move model: ours) or ``patch`` (local wall patch + goal offset)."""
    loss: str = "td"
    """``td`` (Bellman backups on D_s's transitions: ours) or ``sil`` (the paper's loss on hindsight returns)."""
    shaping: bool = False
    """``sil``: the paper's reward shaping, a penalty of one for every step a hindsight return took beyond the
    BFS shortest path on the training map (``td`` needs none, and no BFS enters its training)."""
    bidirectional: bool = True
    """Add the reverse of every move (from the inverse module) to D_s."""
    move_gradient: str = "straight_through"
    """``planner``: the move model's gradient, ``straight_through`` (linear in the logits: ours) or ``sigmoid``."""
    hidden: int = 16
    learning_rate: float = 1e-2
    updates_per_episode: int = 4
    batch_maps: int = 16
    """(map, sub-goal) pairs per update; each plans once and learns from ``batch_transitions`` of its D_s."""
    batch_transitions: int = 128
    buffer_maps: int = 200
    """D_s keeps the samples of this many recent maps."""
    subgoals_per_step: int = 4
    """``sil``: hindsight sub-goals edited per step of a walk (the "future" strategy)."""
    inverse_hidden: int = 32
    inverse_updates: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.network not in ("planner", "patch"):
            raise InputError(f"network is planner or patch, got {self.network!r}")
        if self.move_gradient not in ("straight_through", "sigmoid"):
            raise InputError(f"move_gradient is straight_through or sigmoid, got {self.move_gradient!r}")
        if self.loss not in ("td", "sil"):
            raise InputError(f"loss is td or sil, got {self.loss!r}")
        if not MIN_SIDE <= self.min_side <= self.max_side <= MAX_SIDE:
            raise InputError(f"training map sides are {MIN_SIDE} <= min_side <= max_side <= {MAX_SIDE}")
        unknown = [f for f in self.families if f not in FAMILIES]
        if unknown or not self.families:
            raise InputError(f"families are some of {', '.join(FAMILIES)}, got {list(self.families)}")
        for name in (
            "episodes",
            "batch_maps",
            "batch_transitions",
            "buffer_maps",
            "hidden",
            "subgoals_per_step",
            "inverse_hidden",
            "updates_per_episode",
        ):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be 1 or more, got {getattr(self, name)}")
        if self.inverse_updates < 0 or self.seed < 0:
            raise InputError(f"inverse_updates and seed must be 0 or more, got {self.inverse_updates}, {self.seed}")
        for name, low, high in (("walk_factor", 0.0, 100.0), ("learning_rate", 0.0, 1.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and low < value <= high):
                raise InputError(f"{name} must be above {low} and at most {high}, got {value}")
        if not (math.isfinite(self.explore_epsilon) and 0.0 <= self.explore_epsilon <= 1.0):
            raise InputError(f"explore_epsilon is a share from 0 to 1, got {self.explore_epsilon}")

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["families"] = list(self.families)
        return data


def maps_config_from_dict(data: dict[str, Any], *, source: str = "config") -> MapsConfig:
    """A `MapsConfig` from a dict, refusing unknown keys and wrong types with one line."""
    known = {f.name: f for f in fields(MapsConfig)}
    if data.get("task", "maps") != "maps":
        raise InputError(f"{source}: a config for task {data['task']!r}, but training maps")
    data = {k: v for k, v in data.items() if k != "task"}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise InputError(f"{source}: unknown setting {unknown[0]!r} for train maps")
    clean: dict[str, Any] = {}
    defaults = MapsConfig()
    for key, value in data.items():
        default = getattr(defaults, key)
        if isinstance(default, tuple):
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                raise InputError(f"{source}: {key} is a list of names")
            value = tuple(value)
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise InputError(f"{source}: {key} is true or false, got {value!r}")
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(f"{source}: {key} is a whole number, got {value!r}")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{source}: {key} is a number, got {value!r}")
            value = float(value)
        elif not isinstance(value, type(default)):
            raise InputError(f"{source}: {key} is a {type(default).__name__}, got {value!r}")
        clean[key] = value
    return MapsConfig(**clean)


@dataclass
class Walk:
    """One exploration walk: transitions ``(x, y, action, x', y')`` and whether each left the map."""

    rows: np.ndarray
    off: np.ndarray
    visits: np.ndarray
    """(H, W) visit counts."""


def explore(grid_map: GridMap, steps: int, rng: np.random.Generator, epsilon: float) -> Walk:
    """A novelty-seeking walk. Each move is scored by the visits of the cell it led to last time (a move never
    tried scores 0, one that stayed put or left the map scores high), and the least-scored is taken, ties at
    random; ``epsilon`` of the moves are drawn at random. The walk only remembers what it saw: no map."""
    free = grid_map.free_cells
    pos = free[int(rng.integers(len(free)))]
    width = grid_map.width
    outcome = np.full((grid_map.height * width, 4), -1, dtype=np.int64)  # cell a move led to; -1 untried
    visits = np.zeros((grid_map.height, grid_map.width), dtype=np.int64)
    flat = visits.reshape(-1)
    visits[pos[1], pos[0]] += 1
    rows = np.zeros((steps, 5), dtype=np.int64)
    off = np.zeros(steps, dtype=bool)
    stuck = steps + 1
    for t in range(steps):
        cell = pos[1] * width + pos[0]
        if rng.random() < epsilon:
            action = int(rng.integers(4))
        else:
            led = outcome[cell]
            score = np.where(led < 0, 0, np.where(led == cell, stuck, flat[np.maximum(led, 0)]))
            least = np.flatnonzero(score == score.min())
            action = int(least[rng.integers(len(least))])
        nxt, left = grid_map.step(pos, action)
        outcome[cell, action] = nxt[1] * width + nxt[0]
        rows[t] = (pos[0], pos[1], action, nxt[0], nxt[1])
        off[t] = left
        pos = nxt
        visits[pos[1], pos[0]] += 1
    return Walk(rows, off, visits)


@dataclass
class MapSamples:
    """D_s's samples on one map."""

    walls: np.ndarray
    transitions: np.ndarray
    """(N, 5) ``x, y, action, x', y'``: the walk's own and, bi-directional, the reversed moves."""
    off: np.ndarray
    goals: np.ndarray
    """(G, 2) hindsight sub-goals: the cells the walk visited."""
    returns: np.ndarray | None
    """``sil``: (M, 6) ``x, y, action, gx, gy, R`` with R = -(steps to the first arrival at g)."""


def hindsight_returns(rows: np.ndarray, rng: np.random.Generator, per_step: int) -> np.ndarray:
    """Forward editing of one walk (``rows`` as in `Walk`), the "future" strategy: for each step t, sub-goals
    g = p_u (u > t) and R = -(u* - t), u* the first arrival at g after t."""
    if not len(rows):
        return np.zeros((0, 6), dtype=np.int64)
    cells = np.concatenate([rows[:, :2], rows[-1:, 3:5]])  # p_0 .. p_T
    keys = cells[:, 1] * (MAX_SIDE + 1) + cells[:, 0]
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    steps = len(rows)
    out = []
    for t in range(steps):
        for u in rng.integers(t + 1, steps + 1, size=per_step):
            key = keys[u]
            lo = np.searchsorted(sorted_keys, key, side="left")
            hi = np.searchsorted(sorted_keys, key, side="right")
            times = order[lo:hi]
            first = int(times[np.searchsorted(times, t + 1)])
            if cells[first].tolist() == cells[t].tolist():
                continue
            out.append((*rows[t, :3], *cells[first], -(first - t)))
    return np.array(out, dtype=np.int64).reshape(-1, 6)


def shaped_returns(returns: np.ndarray, grid_map: GridMap) -> np.ndarray:
    """The paper's shaping of hindsight returns ``(x, y, a, gx, gy, R)``, R = -steps: one more step's penalty
    for every step beyond the BFS shortest path from (x, y) to the sub-goal, ``R + (dist_short - steps)``."""
    from steerable.envs.distances import all_pairs_distances

    if not len(returns):
        return returns
    distances = all_pairs_distances(grid_map)
    here = grid_map.cells_of(returns[:, :2])
    goal = grid_map.cells_of(returns[:, 3:5])
    shaped = returns.copy()
    shaped[:, 5] = returns[:, 5] + (distances[here, goal] + returns[:, 5])
    return shaped


class InverseLearner:
    """The inverse module on offsets in cells, trained online on every real move; names reverse actions."""

    def __init__(self, hidden: int, learning_rate: float = 3e-3) -> None:
        self.net = InverseModule(2, hidden, diff_scale=float(MAX_SIDE))
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=learning_rate)
        self.train_rows: list[np.ndarray] = []
        self.holdout: list[np.ndarray] = []

    def logits(self, here: np.ndarray, there: np.ndarray) -> torch.Tensor:
        scale = float(MAX_SIDE)
        return self.net(torch.from_numpy(here / scale).float(), torch.from_numpy(there / scale).float())

    def learn(self, moves: np.ndarray, rng: np.random.Generator, updates: int) -> float:
        """Fold in ``moves`` (N, 5) real moving transitions (a tenth held out) and take ``updates`` steps."""
        held = rng.random(len(moves)) < 0.1
        self.holdout = ([*self.holdout, moves[held]])[-20:]
        self.train_rows = ([*self.train_rows, moves[~held]])[-50:]
        data = np.concatenate(self.train_rows)
        loss = float("nan")
        for _ in range(updates):
            batch = data[rng.integers(len(data), size=min(256, len(data)))]
            out = functional.cross_entropy(self.logits(batch[:, :2], batch[:, 3:5]), torch.from_numpy(batch[:, 2]))
            self.optimizer.zero_grad()
            out.backward()
            self.optimizer.step()
            loss = float(out.detach())
        return loss

    def predict(self, here: np.ndarray, there: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.logits(here, there).argmax(1).numpy()

    def accuracy(self) -> float:
        if not self.holdout:
            return float("nan")
        rows = np.concatenate(self.holdout)
        return float((self.predict(rows[:, :2], rows[:, 3:5]) == rows[:, 2]).mean()) if len(rows) else float("nan")


def reversed_moves(rows: np.ndarray, inverse: InverseLearner) -> np.ndarray:
    """The reverse (s', a_hat, s) of every real move (s, a, s'), a_hat = argmax f(s', s)."""
    if not len(rows):
        return rows
    actions = inverse.predict(rows[:, 3:5], rows[:, :2])
    return np.column_stack([rows[:, 3:5], actions, rows[:, :2]])


def wrong_reverse_moves(rows: np.ndarray, grid_map: GridMap) -> int:
    """How many reversed moves ``(x, y, a, x', y')`` the map says do not lead where they claim."""
    return sum(grid_map.step((int(r[0]), int(r[1])), int(r[2]))[0] != (int(r[3]), int(r[4])) for r in rows)


@dataclass
class TrainMapsResult:
    config: MapsConfig
    net: MapPlanner | PatchNet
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
    net: MapPlanner | PatchNet = MapPlanner(config.hidden) if config.network == "planner" else PatchNet()
    target = copy.deepcopy(net)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    inverse = InverseLearner(config.inverse_hidden)
    buffer: list[MapSamples] = []
    metrics: list[dict[str, float]] = []
    started = time.perf_counter()
    env_steps = updates = wrong = reversed_total = 0
    coverage: list[float] = []
    losses: list[float] = []
    for episode in range(config.episodes):
        grid_map = training_map(config, episode)
        free = len(grid_map.free_cells)
        walk = explore(grid_map, int(config.walk_factor * free), rng, config.explore_epsilon)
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
    net: MapPlanner | PatchNet,
    target: MapPlanner | PatchNet,
    optimizer: torch.optim.Optimizer,
    buffer: list[MapSamples],
    config: MapsConfig,
    rng: np.random.Generator,
) -> float:
    maps = _batch_of_one_shape(buffer, config.batch_maps, rng)
    walls = torch.from_numpy(np.stack([m.walls for m in maps]))
    if isinstance(net, MapPlanner):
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
    net: MapPlanner, walls: torch.Tensor, maps: list[MapSamples], config: MapsConfig, rng: np.random.Generator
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
    targets = torch.where(torch.from_numpy(off), torch.full_like(next_values, floor), next_values) - 1.0
    return functional.smooth_l1_loss(picked, targets)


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


def patch_q(net: PatchNet, walls: np.ndarray, pos: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """The patch network's Q-values (4,) at ``pos`` for ``goal`` on one map ``walls`` (H, W)."""
    planes = PatchNet.padded_planes(torch.from_numpy(walls[None]), net.radius)
    with torch.no_grad():
        feats = net.features(planes, torch.zeros(1, dtype=torch.long), torch.tensor([pos]), torch.tensor([goal]))
        return net(feats)[0].numpy()
