"""The training loops: the policy network (A2C + SIL + RND) with the inverse module, and the sub-goal network.

`train` reads top to bottom as the paper's Algorithm 1: simulate a batched rollout, store finished episodes in
D (SIL) and, edited in both directions, in D_s; optimise the policy network, the inverse module and (during or
after) the sub-goal network. It returns data (`TrainResult`); writing a run directory is `steerable.training.runs`.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from steerable.agent.networks import (
    RND,
    ActorCritic,
    InverseModule,
    RunningMeanStd,
    SubgoalNet,
    goal_feature_dim,
    goal_features,
)
from steerable.agent.numpy_nets import (
    Adam,
    NumpyActorCritic,
    NumpyInverse,
    NumpyMLP,
    clip_by_global_norm,
    distinct_rows,
    flat,
    flatten_parameters,
    log_prob_grads,
    log_softmax,
    sum_rows,
)
from steerable.agent.replay import SILBatch, SILReplay
from steerable.agent.sil import discounted_returns, sil_grads
from steerable.config import TrainConfig
from steerable.envs.maps import GridMap
from steerable.envs.registry import GRID
from steerable.envs.vector import Task, VectorTask, grid_task
from steerable.errors import InputError
from steerable.files import read_arrays, write_arrays
from steerable.seeding import derive_seed, seed_everything
from steerable.subgoals.editing import EditSettings, Segments, edit_walks
from steerable.subgoals.walks import Trajectory, pack_walks, unpack_walks

STATE_FORMAT = "steerable-state"
ProgressFn = Callable[[dict[str, float]], None]


@dataclass(frozen=True)
class Checkpointing:
    """Save the whole training state to ``path`` every ``every`` episodes; `train` resumes from the file when
    it exists, and the resumed run ends with the same numbers as one never interrupted."""

    path: Path
    every: int = 5000


@dataclass
class Networks:
    """Every trained network of a run."""

    policy: ActorCritic
    rnd: RND
    inverse: InverseModule
    subgoal: SubgoalNet
    int_return_rms: RunningMeanStd = field(default_factory=RunningMeanStd)

    def modules(self) -> dict[str, torch.nn.Module]:
        return {
            "policy": self.policy,
            "rnd": self.rnd,
            "inverse": self.inverse,
            "subgoal": self.subgoal,
            "int_return_rms": self.int_return_rms,
        }


def as_task(task: Task | GridMap) -> Task:
    """A grid map means the grid task on it (`steerable/Grid-v0`'s rewards)."""
    return task if isinstance(task, Task) else grid_task(task, GRID.goal_reward)


def rnd_input(config: TrainConfig, task: Task) -> np.ndarray:
    """What RND sees of each state (S, D): the observation, or its one-hot encoding (`Task.one_hot`)."""
    return task.one_hot() if config.rnd_input == "one_hot" else np.asarray(task.obs)


def build_networks(config: TrainConfig, task: Task | GridMap) -> Networks:
    """Fresh networks for ``config`` (initialised from torch's global generator: seed first).

    The inverse module sees positions only (``[x, y]``, and the move in cell units): actions move the agent,
    nothing else, so that is all it needs on key-door too.
    """
    task = as_task(task)
    grid_map = task.grid_map
    feature_dim = goal_feature_dim(task.num_stages)
    return Networks(
        policy=ActorCritic(feature_dim if config.shared else task.obs_dim, config.hidden),
        rnd=RND(rnd_input(config, task).shape[1], config.rnd_hidden, config.rnd_out),
        inverse=InverseModule(2, config.inverse_hidden, diff_scale=max(grid_map.width, grid_map.height) - 1),
        subgoal=SubgoalNet(feature_dim, config.subgoal_hidden),
    )


@dataclass
class TrainResult:
    """What a training run produced: the networks, its metrics rows and a summary."""

    config: TrainConfig
    task: Task
    nets: Networks
    metrics: list[dict[str, float]]
    summary: dict[str, Any]
    visits_all: np.ndarray
    """(H, W) visit counts of every training episode; (stages, H, W) on a task of several stages."""
    visits_subgoal: np.ndarray
    """Visit counts of the trajectories behind D_s, shaped as ``visits_all``."""
    trajectories: list[Trajectory]
    """The trajectories behind D_s, one per stage an episode played (for learning other sub-goal variants
    from the same policy run)."""
    last_trajectories: list[Trajectory] = field(default_factory=list)
    """With ``train(keep_last=N)``: the walks of the last N episodes."""

    @property
    def grid_map(self) -> GridMap:
        return self.task.grid_map


class TransitionBuffer:
    """A ring of real moving transitions ``(cell, next_cell, action)`` for the inverse module."""

    def __init__(self, capacity: int) -> None:
        self.data = np.zeros((capacity, 3), dtype=np.int64)
        self.size = self.cursor = 0

    def add(self, rows: np.ndarray) -> None:
        rows = rows[-len(self.data) :]
        slots = (self.cursor + np.arange(len(rows))) % len(self.data)
        self.data[slots] = rows
        self.cursor = int((self.cursor + len(rows)) % len(self.data))
        self.size = min(self.size + len(rows), len(self.data))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.data[rng.integers(self.size, size=n)]


def sample_actions(logits: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One action per row from softmax(logits), drawn with the numpy generator (so seeding stays in one place)."""
    shifted = logits.astype(np.float64) - logits.max(axis=1, keepdims=True)
    probs = np.exp(shifted)
    cdf = np.cumsum(probs, axis=1)
    draws = rng.random((len(probs), 1)) * cdf[:, -1:]
    return np.minimum((cdf < draws).sum(axis=1), probs.shape[1] - 1)


def policy_gradient_grads(
    logits: np.ndarray,
    actions: np.ndarray,
    advantages: np.ndarray,
    *,
    ent_coef: float,
    index: np.ndarray | None = None,
    losses: bool = True,
) -> tuple[np.ndarray, float, float]:
    """d/d logits of ``-mean(log pi(a) A) - ent_coef * mean(H)``, with the policy loss and mean entropy H (NaN
    with ``losses=False``).

    ``logits`` holds one row per sample, or with ``index`` (B,) one row per distinct state (as `sil_grads`);
    the gradient is then per row, summed over its samples.
    """
    n, num_rows = len(actions), len(logits)
    index = np.arange(n) if index is None else index
    log_probs = log_softmax(logits)
    probs = np.exp(log_probs)
    entropy = -(probs * log_probs).sum(-1)
    share = sum_rows(index, np.ones(n), num_rows) / n  # each row's share of the samples
    grads = log_prob_grads(probs, index, actions, advantages / n)
    grads += ent_coef * probs * (log_probs + entropy[:, None]) * share[:, None]  # dH/dz_k = -p_k (log p_k + H)
    if not losses:
        return grads.astype(np.float32), float("nan"), float("nan")
    pg_loss = float(-(log_probs[index, actions] * advantages).mean())
    return grads.astype(np.float32), pg_loss, float((entropy * share).sum())


def nstep_returns(
    rewards: np.ndarray, dones: np.ndarray, values: np.ndarray, last_values: np.ndarray, gamma: float
) -> np.ndarray:
    """n-step returns (T, N) bootstrapped from ``last_values``; ``dones[t]`` cuts after step t."""
    keep = gamma * (1.0 - dones)  # gamma, or 0 after a done: the same products as gamma * running * (1 - done)
    returns = np.empty_like(rewards)
    running = last_values
    for t in range(len(rewards) - 1, -1, -1):
        running = returns[t] = rewards[t] + running * keep[t]
    return returns


def split_stages(
    task: Task, states: np.ndarray, entered: np.ndarray, actions: np.ndarray, left: bool
) -> list[Trajectory]:
    """One finished episode as a `Trajectory` per stage: states ``s_0 .. s_{T-1}`` at each step's start, the cell
    each step entered and the actions. A stage's walk ends on its door (the cell entered), not on the next
    stage's start."""
    stages = task.stage_of(states)
    cuts = (np.flatnonzero(stages[1:] != stages[:-1]) + 1).tolist()
    bounds = list(zip([0, *cuts], [*cuts, len(states)], strict=True))
    out = []
    for k, (begin, end) in enumerate(bounds):
        cells = np.concatenate([task.cell_of(states[begin : begin + 1]), entered[begin:end]])
        positions = task.grid_map.positions_of(cells)
        out.append(Trajectory(positions, actions[begin:end], left and k == len(bounds) - 1, int(stages[begin])))
    return out


class SubgoalLearner:
    """D_s, the memory editing that fills it, and the sub-goal network's SIL updates.

    D_s holds ``(stage, cell, goal cell)`` keys: a sub-goal is a position on the stage the agent was on.
    """

    def __init__(
        self,
        net: SubgoalNet,
        config: TrainConfig,
        task: Task | GridMap,
        inverse: InverseModule,
        rng: np.random.Generator,
    ) -> None:
        self.net = net
        self.config = config
        self.task = task = as_task(task)
        self.rng = rng
        self.width, self.height = task.grid_map.width, task.grid_map.height
        self.inverse_view = NumpyInverse(inverse, task.cell_xy)
        self.replay = SILReplay(config.subgoal_capacity, 3, alpha=config.subgoal_alpha, beta=config.sil_beta)
        self.params = flatten_parameters([*net.pi.parameters(), *net.v.parameters()])
        self.pi, self.v = NumpyMLP(net.pi), NumpyMLP(net.v)
        self.adam = Adam([self.params], lr=config.subgoal_learning_rate)
        self.settings = EditSettings(
            goals_per_step=config.goals_per_step,
            near_fraction=config.near_fraction,
            near_window=config.near_window,
            gamma=config.gamma,
            subgoal_reward=config.subgoal_reward,
            shaping=config.shaping,
        )
        self.visit_counts = np.zeros((task.num_stages, self.height, self.width), dtype=np.int64)
        self.stats = {"edited_episodes": 0, "reverse_steps": 0, "wrong_reverse": 0, "subgoal_updates": 0}
        self.edit_seconds = 0.0  # wall time spent editing walks into D_s

    @property
    def visits(self) -> np.ndarray:
        """Visit counts of the edited trajectories: (H, W), or (stages, H, W) on a task of several stages."""
        return stage_visits(self.task, self.visit_counts)

    def add_walks(self, walks: Sequence[Trajectory]) -> None:
        """Edit finished walks (forward, and backward with the inverse module's actions) into D_s.

        All at once (`edit_walks`): the inverse module runs once for all the walks and D_s takes their samples
        in one pass over its sum tree, neither of which changes while the walks are edited.
        """
        if not walks:
            return
        started = time.perf_counter()
        grid_map = self.task.grid_map  # every stage's map numbers its cells alike
        segments = Segments.of(
            [grid_map.cells_of(w.positions) for w in walks], [w.actions for w in walks], [w.stage for w in walks]
        )
        inverse_actions = None
        if self.config.editing == "bidirectional":
            here, there = segments.step_cells()
            inverse_actions = self.inverse_view.predict(segments.cells[there], segments.cells[here])  # f(s_t+1, s_t)
        edit = edit_walks(
            segments,
            left_grid=np.array([w.left_grid for w in walks]),
            inverse_actions=inverse_actions,
            maps=self.task.maps,
            settings=self.settings,
            rng=self.rng,
            drop_wrong_reverse=self.config.drop_wrong_reverse,
        )
        samples = edit.samples
        self.replay.add(np.stack([samples.stages, samples.cells, samples.goals], 1), samples.actions, samples.returns)
        num_cells = grid_map.width * grid_map.height
        seen = np.zeros(len(walks) * num_cells, dtype=bool)  # each walk's distinct cells, once
        seen[segments.cell_walk() * num_cells + segments.cells] = True
        visited = np.flatnonzero(seen)
        on_stage = segments.stages[visited // num_cells] * num_cells + visited % num_cells
        self.visit_counts += np.bincount(on_stage, minlength=self.visit_counts.size).reshape(self.visit_counts.shape)
        self.stats["edited_episodes"] += len(walks)
        self.stats["reverse_steps"] += edit.reverse_steps
        self.stats["wrong_reverse"] += edit.wrong_reverse
        self.edit_seconds += time.perf_counter() - started

    def sample(self) -> tuple[np.ndarray, SILBatch]:
        """A batch of D_s and its goal features."""
        batch = self.replay.sample(self.config.subgoal_batch, self.rng)
        grid_map = self.task.grid_map
        pos, goal = grid_map.positions_of(batch.keys[:, 1]), grid_map.positions_of(batch.keys[:, 2])
        features = goal_features(
            pos, goal, self.width, self.height, stages=batch.keys[:, 0], num_stages=self.task.num_stages
        )
        return features, batch

    def update(self) -> dict[str, float]:
        """One SIL update of the sub-goal network on a batch of D_s (numpy, on the network's own tensors)."""
        features, batch = self.sample()
        logits, pi_cache = self.pi.forward(features)
        values, v_cache = self.v.forward(features)
        g_logits, g_values, clipped, policy_loss, value_loss = sil_grads(
            logits,
            values[:, 0],
            batch.actions,
            batch.returns,
            value_coef=self.config.subgoal_value_coef,
            weights=batch.weights,
        )
        grads = self.pi.backward(pi_cache, g_logits)[0] + self.v.backward(v_cache, g_values[:, None])[0]
        self.adam.step(clip_by_global_norm([flat(grads)], self.config.max_grad_norm * 10))
        self.replay.update_priorities(batch.indices, clipped)
        self.stats["subgoal_updates"] += 1
        return {"losses/subgoal_policy": policy_loss, "losses/subgoal_value": value_loss}


def stage_visits(task: Task, counts: np.ndarray) -> np.ndarray:
    """(stages, H, W) counts as (H, W) on a one-stage task (the grid), else unchanged."""
    return counts[0] if task.num_stages == 1 else counts


def learn_subgoals(
    trajectories: Iterable[Trajectory],
    *,
    inverse: InverseModule,
    config: TrainConfig,
    task: Task | GridMap,
) -> SubgoalLearner:
    """A fresh sub-goal network trained from ``trajectories`` alone (the 'after' schedule).

    Seeded from ``config.seed`` on a stream of its own, so variants (forward only, no shaping, other episodes)
    can be learned from one policy run and compared on equal terms.
    """
    task = as_task(task)
    rng = seed_everything(derive_seed(config.seed, "subgoal"), torch_threads=config.torch_threads)
    net = SubgoalNet(goal_feature_dim(task.num_stages), config.subgoal_hidden)
    learner = SubgoalLearner(net, config, task, inverse, rng)
    walks = list(trajectories)
    for begin in range(0, len(walks), 500):  # batches well below D_s's capacity: the FIFO's slots as walk by walk
        learner.add_walks(walks[begin : begin + 500])
    if len(learner.replay):
        for _ in range(config.subgoal_updates_after):
            learner.update()
    return learner


def train(
    config: TrainConfig,
    task: Task | GridMap,
    *,
    progress: ProgressFn | None = None,
    nets: Networks | None = None,
    callback: Callable[[int, Networks], bool] | None = None,
    callback_every: int = 100,
    keep_last: int = 0,
    checkpoint: Checkpointing | None = None,
) -> TrainResult:
    """Train the policy network for ``config.episodes`` episodes and the sub-goal network from D_s.

    ``progress`` is called after every update with episodes done, success rate and steps/s. ``callback`` is
    called every ``callback_every`` updates with the env steps so far and the networks; returning True stops
    training there (benchmarks use it to stop at a success threshold). ``keep_last`` keeps the walks of the
    last N episodes apart from D_s's (`TrainResult.last_trajectories`), for experiments that compare both.
    ``checkpoint`` saves the training state every so many episodes and resumes from it (`Checkpointing`).
    """
    config.validate()
    task = as_task(task)
    if config.shared and task.num_stages > 1:
        raise ValueError("the shared ablation is defined on the grid only")
    rng = seed_everything(config.seed, torch_threads=config.torch_threads)
    nets = nets or build_networks(config, task)
    venv = VectorTask(task, num_envs=config.num_envs, max_steps=config.max_steps)
    grid_map = task.grid_map
    obs_np = np.asarray(task.obs)
    rnd_in = rnd_input(config, task)
    width, height = grid_map.width, grid_map.height
    # What the policy network sees of a state: the observation, or (shared) s || target as goal features.
    policy_in = obs_np
    if config.shared:
        cells_xy = grid_map.positions_of(np.arange(width * height))
        target_xy = np.broadcast_to(np.asarray(grid_map.target), cells_xy.shape)
        policy_in = goal_features(cells_xy, target_xy, width, height)
    num_envs, num_steps = config.num_envs, config.num_steps

    policy, rnd, inverse = nets.policy, nets.rnd, nets.inverse
    # The updates run in numpy on views of the modules' tensors (`steerable.agent.numpy_nets`): for networks this
    # small torch's per-operation overhead, not arithmetic, was the cost.
    # Two parameter groups, each one flat array (Adam is per element, so grouping changes no arithmetic): the
    # policy network less its intrinsic value head, which SIL steps too, and what only A2C steps move (the
    # intrinsic value head, RND's predictor and the inverse module).
    main_params = [*policy.trunk.parameters(), *policy.pi.parameters(), *policy.v_ext.parameters()]
    a2c_only = [list(policy.v_int.parameters()), list(rnd.predictor.parameters()), list(inverse.net.parameters())]
    groups = [flatten_parameters(main_params), flatten_parameters([p for part in a2c_only for p in part])]
    a2c_only_sizes = [sum(p.numel() for p in part) for part in a2c_only]
    actor = NumpyActorCritic(policy)
    predictor, rnd_target = NumpyMLP(rnd.predictor), NumpyMLP(rnd.target)
    inverse_view = NumpyInverse(inverse, task.cell_xy)
    num_main = len(main_params)
    # One optimizer: the inverse module and RND's predictor have their own parameters, so summing their losses
    # into the A2C loss is the same as stepping them apart (Adam is per parameter).
    optimizer = Adam(groups, lr=config.learning_rate, eps=1e-5)

    def step_on(policy_grads: list[np.ndarray], others: tuple[list[np.ndarray] | None, ...] | None = None) -> None:
        """One optimizer step, the policy network's gradient clipped (the intrinsic head's with it, if it has one).

        SIL steps (no ``others``) move the first group alone. A2C steps pass RND's and the inverse module's
        gradients as ``others`` and move both groups; a part with no gradient yet (RND off, the inverse module
        before its first move) steps on zeros, which moves nothing while its Adam moments are still zero.
        SIL steps use this A2C optimizer too: its second-moment estimates keep SIL's small value coefficient
        small (a separate Adam rescaled SIL's steps to full size, and the value overshot every return).
        """
        main = flat(policy_grads[:num_main])
        if others is None:
            optimizer.step([*clip_by_global_norm([main], config.max_grad_norm), None])
            return
        parts = [policy_grads[num_main:] or None, *others]  # no intrinsic head's without RND
        sized = zip(parts, a2c_only_sizes, strict=True)
        rest = np.concatenate([np.zeros(size, np.float32) if g is None else flat(g) for g, size in sized])
        intrinsic = rest[: a2c_only_sizes[0]]
        main, intrinsic[:] = clip_by_global_norm([main, intrinsic], config.max_grad_norm)
        optimizer.step([main, rest])

    sil = SILReplay(config.sil_capacity, 1, alpha=config.sil_alpha, beta=config.sil_beta)
    during = config.editing != "none" and (config.subgoal_schedule == "during" or config.shared)
    learner = SubgoalLearner(nets.subgoal, config, task, inverse, rng) if during else None
    inverse_train, inverse_holdout = TransitionBuffer(config.inverse_capacity), TransitionBuffer(10_000)
    # The trajectories behind D_s: every episode, or the last N (edited after policy training). Kept with
    # editing "none" too, so that sub-goal variants can be learned from them later (`learn_subgoals`).
    kept: deque[list[Trajectory]] = deque(maxlen=config.subgoal_last_episodes or None)
    last: deque[list[Trajectory]] = deque(maxlen=keep_last or 1)
    visits_all = np.zeros((task.num_stages, width * height), dtype=np.int64)
    reward_filter = np.zeros(num_envs)
    max_stage = 0
    cleared_episodes = 0
    first_cleared: int | None = None

    sil_pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    moves_pending: list[tuple[np.ndarray, np.ndarray]] = []

    def finish(
        index: int, states: np.ndarray, entered: np.ndarray, actions: np.ndarray, rewards: np.ndarray, left: bool
    ) -> int:
        """Store finished episode ``index`` (D, the inverse module's data, D_s); returns the last stage it reached."""
        for_subgoals = index % config.subgoal_episode_stride == 0
        if config.use_sil and rewards.any():  # zero-return episodes teach SIL nothing once V >= 0
            sil_pending.append((states, actions, discounted_returns(rewards, config.gamma)))
        walks = split_stages(task, states, entered, actions, left)
        for walk in walks:
            cells = grid_map.cells_of(walk.positions)
            visits_all[walk.stage, cells] += 1  # a repeated index takes the += once: once per distinct cell
            rows = np.stack([cells[:-1], cells[1:], walk.actions], 1)[cells[1:] != cells[:-1]]  # the moves
            holdout = rng.random(len(rows)) < config.inverse_holdout
            moves_pending.append((rows, holdout))
            if learner is not None and for_subgoals:
                learner.add_walks([walk])
        if for_subgoals:
            kept.append(walks)
        if keep_last:
            last.append(walks)
        return walks[-1].stage

    # RND's observation normaliser starts from random-policy observations.
    if config.use_rnd:
        warm_states = rng.integers(task.num_states, size=config.obs_norm_warmup * num_steps * num_envs)
        rnd.obs_rms.update(rnd_in[warm_states])

    # Per-copy histories of the running episodes: states at each step's start, the cells entered, actions and
    # rewards, [0 .. length - 1].
    hist_states = np.zeros((num_envs, config.max_steps), dtype=np.int64)
    hist_entered = np.zeros((num_envs, config.max_steps), dtype=np.int64)
    hist_actions = np.zeros((num_envs, config.max_steps), dtype=np.int64)
    hist_rewards = np.zeros((num_envs, config.max_steps), dtype=np.float32)
    lengths = np.zeros(num_envs, dtype=np.int64)
    venv.reset()
    env_index = np.arange(num_envs)
    recent_success: deque[float] = deque(maxlen=100)
    recent_length: deque[float] = deque(maxlen=100)
    recent_stage: deque[float] = deque(maxlen=100)
    metrics: list[dict[str, float]] = []
    num_episodes = global_step = update = 0
    inverse_accuracy = float("nan")
    started = time.perf_counter()
    buf_states = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_next = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_actions = np.zeros((num_steps, num_envs), dtype=np.int64)
    buf_rewards = np.zeros((num_steps, num_envs), dtype=np.float32)
    buf_dones = np.zeros((num_steps, num_envs), dtype=np.float32)

    if checkpoint is not None and learner is not None:
        raise ValueError("checkpoints need the 'after' sub-goal schedule")
    modules = nets.modules()
    buffers = {"inverse_train": inverse_train, "inverse_holdout": inverse_holdout}
    recents = {"success": recent_success, "length": recent_length, "stage": recent_stage}
    in_place: dict[str, np.ndarray] = {
        "visits_all": visits_all,
        "hist_states": hist_states,
        "hist_entered": hist_entered,
        "hist_actions": hist_actions,
        "hist_rewards": hist_rewards,
        "lengths": lengths,
        "venv_num_steps": venv.num_steps,
        "sil_keys": sil.keys,
        "sil_actions": sil.actions,
        "sil_returns": sil.returns,
        **({"sil_tree": sil.tree.tree} if sil.tree is not None else {}),
        **{f"buffer/{name}": b.data for name, b in buffers.items()},
    }

    def training_state() -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Everything the loop carries from one update to the next, as arrays and a JSON-able header."""
        arrays = {
            f"net/{name}/{k}": v.detach().numpy().copy()
            for name, m in modules.items()
            for k, v in m.state_dict().items()
        }
        arrays.update({f"adam/m{k}": m for k, m in enumerate(optimizer.m)})
        arrays.update({f"adam/v{k}": v for k, v in enumerate(optimizer.v)})
        arrays.update({f"recent/{name}": np.array(d, dtype=np.float64) for name, d in recents.items()})
        arrays.update(in_place)
        arrays["reward_filter"] = np.asarray(reward_filter, dtype=np.float64)
        arrays["venv_states"] = venv.states  # rebound by every step, so read here
        for name, episodes in (("kept", kept), ("last", last)):
            arrays.update(pack_walks([w for e in episodes for w in e], f"{name}/"))
            arrays[f"{name}/episode_walks"] = np.array([len(e) for e in episodes], dtype=np.int64)
        meta = {
            "config": config.to_json(),
            "rng": rng.bit_generator.state,
            "adam_steps": optimizer.steps,
            "buffers": {name: [b.size, b.cursor] for name, b in buffers.items()},
            "sil": [sil.size, sil.cursor, sil.max_priority],
            "counters": [num_episodes, global_step, update, max_stage, cleared_episodes, first_cleared],
            "inverse_accuracy": inverse_accuracy,
            "metrics": metrics,
            "elapsed": time.perf_counter() - started,
        }
        return arrays, meta

    def next_checkpoint_after(episodes: int) -> int:
        assert checkpoint is not None
        return (episodes // checkpoint.every + 1) * checkpoint.every

    next_checkpoint = next_checkpoint_after(0) if checkpoint is not None else 0
    if checkpoint is not None and checkpoint.path.exists():
        arrays, meta = read_arrays(checkpoint.path, kind=STATE_FORMAT)
        if meta["config"] != config.to_json():
            raise InputError(f"{checkpoint.path}: a checkpoint of another config; remove it to start afresh")
        for name, module in modules.items():
            prefix = f"net/{name}/"
            module.load_state_dict(
                {k[len(prefix) :]: torch.from_numpy(v) for k, v in arrays.items() if k.startswith(prefix)}
            )
        saved_shapes = [arrays[f"adam/m{k}"].shape for k in range(len(meta["adam_steps"]))]
        if saved_shapes != [m.shape for m in optimizer.m]:
            raise InputError(f"{checkpoint.path}: a checkpoint of another steerable version; remove it to start afresh")
        for k in range(len(optimizer.m)):
            optimizer.m[k][...] = arrays[f"adam/m{k}"]
            optimizer.v[k][...] = arrays[f"adam/v{k}"]
        optimizer.steps = list(meta["adam_steps"])
        for name, b in buffers.items():
            b.size, b.cursor = meta["buffers"][name]
        for name, d in recents.items():
            d.clear()
            d.extend(arrays[f"recent/{name}"].tolist())
        for name, target in in_place.items():
            target[...] = arrays[name]
        reward_filter = arrays["reward_filter"].copy()
        venv.states = arrays["venv_states"].copy()
        for name, episodes in (("kept", kept), ("last", last)):
            flat_walks = unpack_walks(arrays, f"{name}/")
            episodes.clear()
            at = 0
            for n in arrays[f"{name}/episode_walks"].tolist():
                episodes.append(flat_walks[at : at + n])
                at += n
        sil.size, sil.cursor, sil.max_priority = meta["sil"]
        num_episodes, global_step, update, max_stage, cleared_episodes, first_cleared = meta["counters"]
        inverse_accuracy = meta["inverse_accuracy"]
        metrics[:] = meta["metrics"]
        rng.bit_generator.state = meta["rng"]
        started = time.perf_counter() - meta["elapsed"]
        next_checkpoint = next_checkpoint_after(num_episodes)

    stopped = False
    while num_episodes < config.episodes and not stopped:
        # --- simulation stage
        for step in range(num_steps):
            states = venv.states  # `step` replaces it, never writes into it
            actions = sample_actions(actor.logits(policy_in[states]), rng)
            out = venv.step(actions)
            buf_states[step], buf_next[step], buf_actions[step] = states, out.states, actions
            rewards = out.rewards * config.reward_scale
            buf_rewards[step] = rewards
            done = out.terminated | out.truncated
            buf_dones[step] = done
            hist_states[env_index, lengths] = states
            hist_entered[env_index, lengths] = out.entered
            hist_actions[env_index, lengths] = actions
            hist_rewards[env_index, lengths] = rewards
            lengths += 1
            for i in done.nonzero()[0]:
                if num_episodes < config.episodes:
                    n = lengths[i]
                    last_stage = finish(
                        num_episodes,
                        hist_states[i, :n].copy(),
                        hist_entered[i, :n].copy(),
                        hist_actions[i, :n].copy(),
                        hist_rewards[i, :n].copy(),
                        bool(out.left_grid[i]),
                    )
                    recent_success.append(float(out.success[i]))
                    recent_length.append(float(n))
                    recent_stage.append(float(last_stage))
                    max_stage = max(max_stage, last_stage)
                    if out.success[i]:
                        cleared_episodes += 1
                        first_cleared = num_episodes if first_cleared is None else first_cleared
                    num_episodes += 1
                lengths[i] = 0
        global_step += num_steps * num_envs
        # Losses are metrics only: computed on the updates that log them.
        logs = (update + 1) % config.log_every == 0 or num_episodes >= config.episodes
        if sil_pending:  # the rollout's episodes into D at once: one pass over the sum tree
            states_, actions_, returns_ = (np.concatenate(parts) for parts in zip(*sil_pending, strict=True))
            sil.add(states_[:, None], actions_, returns_)
            sil_pending.clear()
        if moves_pending:  # and their moves into the inverse module's buffers, in the same order as one by one
            rows, holdout = (np.concatenate(parts) for parts in zip(*moves_pending, strict=True))
            inverse_holdout.add(rows[holdout])
            inverse_train.add(rows[~holdout])
            moves_pending.clear()

        # --- learning stage: A2C with extrinsic and intrinsic advantages. Each network runs once per distinct
        # state of the batch, and per-sample gradients are summed by state (`steerable.agent.numpy_nets`).
        batch_states = buf_states.reshape(-1)
        n = len(batch_states)
        rows = distinct_rows(np.concatenate([batch_states, venv.states]), task.num_states)
        logits, v_ext_rows, v_int_rows, caches = actor.forward(policy_in[rows.states])
        index = rows.index[:n]  # the rollout's samples; the rest are the states the returns bootstrap from
        v_ext, last_ext = v_ext_rows[index], v_ext_rows[rows.index[n:]]
        v_int, last_int = v_int_rows[index], v_int_rows[rows.index[n:]]
        num_rows = len(rows.states)
        ext_returns = nstep_returns(
            buf_rewards, buf_dones, v_ext.reshape(num_steps, num_envs), last_ext, config.gamma
        ).reshape(-1)
        ext_error = ext_returns - v_ext
        advantages = config.ext_coef * ext_error
        value_loss = 0.5 * float((ext_error**2).mean()) if logs else 0.0
        g_ext = sum_rows(index, -config.vf_coef * ext_error / n, num_rows)
        g_int = None
        rnd_grads: list[np.ndarray] | None = None
        rnd_loss = 0.0
        next_states = buf_next.reshape(-1)
        if config.use_rnd:
            next_rows = distinct_rows(next_states, task.num_states)
            mean = rnd.obs_rms.mean.numpy().astype(np.float32)
            std = np.sqrt(rnd.obs_rms.var.numpy() + 1e-8).astype(np.float32)
            x = np.clip((rnd_in[next_rows.states] - mean) / std, -5.0, 5.0).astype(np.float32, copy=False)
            prediction, prediction_cache = predictor.forward(x)
            error = prediction - rnd_target.forward(x)[0]
            novelty = (error**2).mean(-1)[next_rows.index]  # the predictor's error: the bonus, and its loss
            int_rewards = novelty.reshape(num_steps, num_envs)
            filtered = np.empty_like(int_rewards, dtype=np.float64)
            for t in range(num_steps):  # RND's reward forward filter: normalise by the std of intrinsic returns
                reward_filter = reward_filter * config.int_gamma + int_rewards[t]
                filtered[t] = reward_filter
            nets.int_return_rms.update(filtered.reshape(-1))
            int_rewards = (int_rewards / np.sqrt(nets.int_return_rms.var.item() + 1e-8)).astype(np.float32)
            int_dones = buf_dones if config.int_episodic else np.zeros_like(buf_dones)
            int_returns = nstep_returns(
                int_rewards, int_dones, v_int.reshape(num_steps, num_envs), last_int, config.int_gamma
            ).reshape(-1)
            int_error = int_returns - v_int
            advantages = advantages + config.int_coef * int_error
            if logs:
                value_loss += 0.5 * float((int_error**2).mean())
            g_int = sum_rows(index, -config.vf_coef * int_error / n, num_rows)
            rnd_loss = float(novelty.mean()) if logs else 0.0
            # d mean(error^2) / d prediction, summed over each state's samples
            per_state = sum_rows(next_rows.index, np.full(n, 2 / (n * error.shape[1])), len(next_rows.states))
            rnd_grads = list(predictor.backward(prediction_cache, error * per_state[:, None])[0])
        g_logits, pg_loss, entropy = policy_gradient_grads(
            logits,
            buf_actions.reshape(-1),
            advantages.astype(np.float32),
            ent_coef=config.ent_coef,
            index=index,
            losses=logs,
        )
        # --- the inverse module, online on real moving transitions
        inv_loss = 0.0
        inv_grads: list[np.ndarray] | None = None
        if inverse_train.size:
            inv_rows = inverse_train.sample(config.inverse_batch, rng)
            inv_grads, inv_loss = inverse_view.cross_entropy_grads(inv_rows, loss=logs)
        step_on(actor.backward(caches, g_logits, g_ext, g_int), (rnd_grads, inv_grads))
        if config.use_rnd:
            rnd.obs_rms.update(rnd_in[next_states])

        # --- SIL on D: several updates per A2C update; their batches are drawn together and their new
        # priorities written together (one pass over the sum tree each).
        sil_value = 0.0
        if config.use_sil and len(sil) >= config.sil_batch // 4:
            batches = sil.sample(config.sil_batch * config.sil_updates, rng)
            new_priorities = []
            for k in range(config.sil_updates):
                part = slice(k * config.sil_batch, (k + 1) * config.sil_batch)
                sil_rows = distinct_rows(batches.keys[part, 0], task.num_states)
                logits_b, values_b, _, cache_b = actor.forward(policy_in[sil_rows.states])
                g_lo, g_v, clipped_adv, _, sil_value = sil_grads(
                    logits_b,
                    values_b,
                    batches.actions[part],
                    batches.returns[part],
                    value_coef=config.sil_value_coef,
                    weights=batches.weights[part],
                    max_advantage=1.0,
                    index=sil_rows.index,
                    losses=logs and k == config.sil_updates - 1,  # the last one's value loss is logged
                )
                step_on(actor.backward(cache_b, g_lo, g_v, None))
                new_priorities.append(clipped_adv)
            sil.update_priorities(batches.indices, np.concatenate(new_priorities))
        if config.shared and learner is not None and len(learner.replay) >= config.sil_batch:
            # The ablation the paper finds "confused": the same network also imitates the edited sub-goal samples.
            for _ in range(config.sil_updates):
                features, batch = learner.sample()
                logits_b, values_b, _, cache_b = actor.forward(features)
                g_lo, g_v, _, _, _ = sil_grads(
                    logits_b,
                    values_b,
                    batch.actions,
                    batch.returns,
                    value_coef=config.sil_value_coef,
                    weights=batch.weights,
                    losses=False,
                )
                step_on(actor.backward(cache_b, g_lo, g_v, None))

        # --- sub-goal network during policy training
        if learner is not None and not config.shared and len(learner.replay) >= config.subgoal_batch:
            for _ in range(config.subgoal_updates_during):
                learner.update()

        update += 1
        if logs:
            inverse_accuracy = holdout_accuracy(inverse_view, inverse_holdout)
            elapsed = time.perf_counter() - started
            row = {
                "global_step": float(global_step),
                "episodes": float(num_episodes),
                "charts/success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
                "charts/episodic_length": float(np.mean(recent_length)) if recent_length else 0.0,
                "charts/last_stage": float(np.mean(recent_stage)) if recent_stage else 0.0,
                "charts/sps": global_step / max(elapsed, 1e-9),
                "losses/policy": pg_loss,
                "losses/value": value_loss,
                "losses/entropy": entropy,
                "losses/rnd": rnd_loss,
                "losses/inverse": inv_loss,
                "losses/sil_value": sil_value,
                "charts/int_reward": float(int_rewards.mean()) if config.use_rnd else 0.0,
                "values/ext": float(v_ext.mean()),
                "values/int": float(v_int.mean()),
                "inverse/accuracy": inverse_accuracy,
            }
            metrics.append(row)
        if checkpoint is not None and next_checkpoint <= num_episodes < config.episodes:
            write_arrays(checkpoint.path, *training_state(), kind=STATE_FORMAT)
            next_checkpoint = next_checkpoint_after(num_episodes)
        if callback is not None and update % callback_every == 0:
            stopped = bool(callback(global_step, nets))
        if progress is not None:
            progress(
                {
                    "episodes": float(num_episodes),
                    "success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
                    "sps": global_step / max(time.perf_counter() - started, 1e-9),
                    "max_stage": float(max_stage),
                }
            )

    policy_seconds = time.perf_counter() - started
    # --- the sub-goal network after policy training, from the trajectories kept for D_s (or finishing 'during')
    subgoal_started = time.perf_counter()
    walks = [walk for episode in kept for walk in episode]
    if config.editing != "none":
        if learner is None:
            learner = learn_subgoals(walks, inverse=inverse, config=config, task=task)
            nets.subgoal = learner.net
        elif len(learner.replay) and not config.shared:
            for _ in range(config.subgoal_updates_after):
                learner.update()
    visit_counts = visits_all.reshape(task.num_stages, height, width)
    visits_subgoal = learner.visits if learner is not None else stage_visits(task, np.zeros_like(visit_counts))
    edit_stats = learner.stats if learner is not None else {}
    greedy = greedy_task_rollout(nets.policy, policy_in, task, max_steps=config.max_steps)
    summary: dict[str, Any] = {
        "policy_reaches_target": greedy.success,
        "policy_greedy_steps": greedy.steps,
        "episodes": num_episodes,
        "env_steps": global_step,
        "updates": update,
        "policy_seconds": policy_seconds,
        "subgoal_seconds": time.perf_counter() - subgoal_started,
        "edit_seconds": learner.edit_seconds if learner is not None else 0.0,
        "train_seconds": time.perf_counter() - started,
        "env_steps_per_second": global_step / max(policy_seconds, 1e-9),
        "final_success_rate": float(np.mean(recent_success)) if recent_success else 0.0,
        "inverse_accuracy": holdout_accuracy(inverse_view, inverse_holdout),
        "inverse_holdout_size": inverse_holdout.size,
        "subgoal_samples": len(learner.replay) if learner is not None else 0,
        **edit_stats,
    }
    if task.num_stages > 1:
        summary.update(
            {
                "policy_greedy_stages_cleared": greedy.stages_cleared,
                "max_stage_reached": max_stage,
                "episodes_cleared": cleared_episodes,
                "first_cleared_episode": first_cleared,
            }
        )
    return TrainResult(
        config,
        task,
        nets,
        metrics,
        summary,
        stage_visits(task, visit_counts),
        visits_subgoal,
        walks,
        [walk for episode in last for walk in episode] if keep_last else [],
    )


class TaskRollout(NamedTuple):
    states: list[int]
    """The states visited, from the start (before any move off the grid)."""
    steps: int
    success: bool
    stages_cleared: int


def greedy_task_rollout(policy: ActorCritic, policy_in: np.ndarray, task: Task, *, max_steps: int) -> TaskRollout:
    """The policy network's greedy walk on the training task, as the env plays it, from the start."""
    state, states = task.start_state, [task.start_state]
    for _ in range(max_steps):
        with torch.inference_mode():
            action = int(policy(torch.tensor(policy_in[state][None]))[0][0].argmax())
        if task.leaves[state, action]:
            break
        success = bool(task.success[state, action])
        state = int(task.next_state[state, action])
        states.append(state)
        if success:
            return TaskRollout(states, len(states) - 1, True, task.num_stages)
    return TaskRollout(states, len(states) - 1, False, int(task.stage_of(np.asarray(states)).max()))


def holdout_accuracy(inverse: NumpyInverse, holdout: TransitionBuffer) -> float:
    """Share of held-out real transitions whose action the inverse module names correctly (NaN if none)."""
    if not holdout.size:
        return float("nan")
    rows = holdout.data[: holdout.size]
    return float((inverse.predict(rows[:, 0], rows[:, 1]) == rows[:, 2]).mean())
