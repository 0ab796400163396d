"""The networks: the policy actor-critic (two value heads), RND, the inverse module, the sub-goal network; and
`Networks`, every network of a run, built for a config and a task."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from steerable.config import TrainConfig
from steerable.envs.vector import Task, as_task
from steerable.maps.grid_map import GridMap

NUM_ACTIONS = 4


def mlp(sizes: list[int], *, activation: type[nn.Module] = nn.ReLU, out_gain: float = 1.0) -> nn.Sequential:
    """Linear layers with ``activation`` between them (none after the last); orthogonal init as in A2C/PPO."""
    layers: list[nn.Module] = []
    for k, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes)):
        linear = nn.Linear(fan_in, fan_out)
        last = k == len(sizes) - 2
        nn.init.orthogonal_(linear.weight, out_gain if last else float(np.sqrt(2)))
        nn.init.zeros_(linear.bias)
        layers.append(linear)
        if not last:
            layers.append(activation())
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    """The policy network: a shared trunk, action logits, and extrinsic and intrinsic value heads (RND)."""

    def __init__(self, obs_dim: int, hidden: int) -> None:
        super().__init__()
        self.trunk = mlp([obs_dim, hidden, hidden], activation=nn.Tanh)
        self.trunk.append(nn.Tanh())
        self.pi = mlp([hidden, NUM_ACTIONS], out_gain=0.01)
        self.v_ext = mlp([hidden, 1])
        self.v_int = mlp([hidden, 1])

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``obs`` (B, obs_dim) -> logits (B, 4), extrinsic value (B,), intrinsic value (B,)."""
        h = self.trunk(obs)
        return self.pi(h), self.v_ext(h).squeeze(-1), self.v_int(h).squeeze(-1)


class SubgoalNet(nn.Module):
    """The sub-goal network: policy and value over ``s || g`` features, as two separate MLPs.

    Separate, because with a shared trunk the SIL value (trained only upwards) overshot every return, so
    ``(R - V)+`` went to zero and learning stopped.
    """

    def __init__(self, feature_dim: int, hidden: int) -> None:
        super().__init__()
        self.pi = mlp([feature_dim, hidden, hidden, NUM_ACTIONS], out_gain=0.01)
        self.v = mlp([feature_dim, hidden, hidden, 1])

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``features`` (B, feature_dim) -> logits (B, 4), value (B,)."""
        return self.pi(features), self.v(features).squeeze(-1)


class SubgoalCellNet(nn.Module):
    """The sub-goal network of the "paths" objective: the logits of the four moves from s towards g.

    Inputs are `goal_features` with ``cells``: the column and the row of s and of g, each one-hot (held as
    embeddings, the same as a first linear layer on the one-hot vectors, without the multiply by zeros), the
    offset ``(g - s) / 4`` and, on a task of several stages, the stage; ``keyed`` (key-door): whether the key is
    held, since holding it makes the door the stage's end, which a path to any other goal goes round. It steers
    as `SubgoalNet` does.
    """

    def __init__(self, width: int, height: int, hidden: int, num_stages: int = 1, *, keyed: bool = False) -> None:
        super().__init__()
        self.keyed = keyed
        extra = 2 + (num_stages > 1) + keyed
        self.columns = nn.ModuleList([nn.Embedding(width, hidden), nn.Embedding(width, hidden)])  # s, g
        self.rows = nn.ModuleList([nn.Embedding(height, hidden), nn.Embedding(height, hidden)])
        self.rest = nn.Linear(extra, hidden)
        bound = 1 / np.sqrt(2 * (width + height) + extra)  # as nn.Linear on the whole input
        for part in [*self.columns.parameters(), *self.rows.parameters(), *self.rest.parameters()]:
            nn.init.uniform_(part, -bound, bound)
        # after a ReLU on the sum above; torch's default initialisation (orthogonal, as `mlp`, learned less)
        self.head = nn.Sequential(nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, NUM_ACTIONS))

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``features`` (B, 6 or 7) from `goal_features` (``cells``) -> logits (B, 4), and their max (B,)."""
        index = features[:, :4].long()
        h = self.rest(features[:, 4:])
        for k in range(2):  # s, then g
            h = h + self.columns[k](index[:, 2 * k]) + self.rows[k](index[:, 2 * k + 1])
        q = self.head(torch.relu(h))
        return q, q.max(-1).values


class InverseModule(nn.Module):
    """f(s, s') -> logits of the action that took s to s'; input ``[s, (s' - s) * diff_scale]``, or with
    ``pair`` the paper's ``[s, s']``.

    ``diff_scale`` (W - 1 on a grid) puts the difference in cell units: one move is then a unit step, not 1/19.
    """

    diff_scale: torch.Tensor

    def __init__(
        self, obs_dim: int, hidden: int, diff_scale: float = 1.0, *, pair: bool = False, num_actions: int = NUM_ACTIONS
    ) -> None:
        super().__init__()
        self.net = mlp([2 * obs_dim, hidden, hidden, num_actions])
        self.register_buffer("diff_scale", torch.tensor(float(diff_scale)))
        self.pair = pair

    def forward(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        second = next_obs if self.pair else (next_obs - obs) * self.diff_scale
        return self.net(torch.cat([obs, second], dim=-1))


class RunningMeanStd(nn.Module):
    """Running mean and variance over a stream of batches (parallel algorithm); buffers, so they are saved."""

    mean: torch.Tensor
    var: torch.Tensor
    count: torch.Tensor

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(shape, dtype=torch.float64))
        self.register_buffer("var", torch.ones(shape, dtype=torch.float64))
        self.register_buffer("count", torch.tensor(1e-4, dtype=torch.float64))

    def update(self, batch: np.ndarray | torch.Tensor) -> None:
        """Fold in a batch (B, *shape). In numpy on views of the buffers: torch's per-call overhead was most of
        the cost of a 128-sample update."""
        batch = np.asarray(batch, dtype=np.float64)
        mean, var, count = self.mean.numpy(), self.var.numpy(), self.count.numpy()
        n = batch.shape[0]
        # np.mean and np.var's own arithmetic, without their per-call overhead (most of a 128-sample update)
        batch_mean = np.add.reduce(batch, 0) / n
        deviation = batch - batch_mean
        deviation *= deviation
        batch_var = np.add.reduce(deviation, 0) / n
        delta = batch_mean - mean
        total = count + n
        m2 = var * count + batch_var * n + delta**2 * count * n / total
        mean += delta * n / total
        var[...] = m2 / total
        count[...] = total


class RND(nn.Module):
    """Random network distillation: a frozen random target, a trained predictor, an observation normaliser.

    The bonus of an observation is the predictor's squared error on the normalised, clipped observation.
    """

    def __init__(self, obs_dim: int, hidden: int, out_dim: int) -> None:
        super().__init__()
        self.obs_rms = RunningMeanStd((obs_dim,))
        self.target = mlp([obs_dim, hidden, hidden, out_dim], activation=nn.LeakyReLU)
        self.predictor = mlp([obs_dim, hidden, hidden, out_dim], activation=nn.LeakyReLU)
        for p in self.target.parameters():
            p.requires_grad_(False)

    def normalise(self, obs: torch.Tensor) -> torch.Tensor:
        scaled = (obs - self.obs_rms.mean.float()) / torch.sqrt(self.obs_rms.var.float() + 1e-8)
        return scaled.clamp(-5.0, 5.0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Per-sample prediction error (B,), differentiable in the predictor."""
        x = self.normalise(obs)
        return (self.predictor(x) - self.target(x)).pow(2).mean(-1)


def goal_features(
    positions: np.ndarray,
    goals: np.ndarray,
    width: int,
    height: int,
    *,
    stages: np.ndarray | None = None,
    num_stages: int = 1,
    cells: bool = False,
    keys: np.ndarray | None = None,
) -> np.ndarray:
    """Sub-goal network input for positions and goals ``[x, y]`` (N, 2): ``[s, g, g - s]`` as float32 (N, 6),
    and on a task of several stages the stage ``stage / (num_stages - 1)`` as a seventh column; ``keys`` (N,),
    whether the key is held, a last column (for a `SubgoalCellNet` that is ``keyed``).

    ``s`` and ``g`` are normalised like observations; the offset ``g - s`` is in cell units, which the greedy
    agent needs to stop dithering next to the goal. The stage tells the network which room's walls it is in.
    With ``cells`` (`SubgoalCellNet`, which one-hot encodes them), ``s`` and ``g`` stay in cells and the offset is
    ``(g - s) / 4``.
    """
    positions = positions.astype(np.float32)
    goals = goals.astype(np.float32)
    if cells:
        parts = [positions, goals, (goals - positions) / 4]
    else:
        scale = np.array([max(width - 1, 1), max(height - 1, 1)], dtype=np.float32)
        parts = [positions / scale, goals / scale, goals - positions]
    if num_stages > 1:
        assert stages is not None, "a task of several stages needs the stage of every sample"
        parts.append((np.asarray(stages, dtype=np.float32) / (num_stages - 1)).reshape(-1, 1))
    if keys is not None:
        parts.append(np.asarray(keys, dtype=np.float32).reshape(-1, 1))
    return np.concatenate(parts, axis=-1)


def keys_for(net: nn.Module, count: int, held: bool = False) -> np.ndarray | None:
    """The ``keys`` column of `goal_features` for ``count`` rows of a keyed net (all ``held``), else None."""
    return np.full(count, float(held), dtype=np.float32) if getattr(net, "keyed", False) else None


def takes_cells(net: nn.Module) -> bool:
    """Whether ``net`` reads `goal_features` with ``cells`` (a `SubgoalCellNet`) rather than normalised positions."""
    return isinstance(net, SubgoalCellNet)


GOAL_FEATURE_DIM = 6


def goal_feature_dim(num_stages: int) -> int:
    """Width of `goal_features` on a task of ``num_stages`` stages."""
    return GOAL_FEATURE_DIM + (num_stages > 1)


@dataclass
class Networks:
    """Every trained network of a run."""

    policy: ActorCritic
    rnd: RND
    inverse: InverseModule
    subgoal: SubgoalNet | SubgoalCellNet
    int_return_rms: RunningMeanStd = field(default_factory=RunningMeanStd)

    def modules(self) -> dict[str, torch.nn.Module]:
        return {
            "policy": self.policy,
            "rnd": self.rnd,
            "inverse": self.inverse,
            "subgoal": self.subgoal,
            "int_return_rms": self.int_return_rms,
        }


def rnd_input(config: TrainConfig, task: Task) -> np.ndarray:
    """What RND sees of each state (S, D): the observation, its factored one-hot encoding (`Task.one_hot`), or
    the state one-hot."""
    if config.rnd_input == "state":
        return np.eye(task.num_states, dtype=np.float32)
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
        inverse=InverseModule(
            2,
            config.inverse_hidden,
            diff_scale=max(grid_map.width, grid_map.height) - 1,
            pair=config.inverse_inputs == "pair",
        ),
        subgoal=build_subgoal_net(config, task),
    )


def build_subgoal_net(config: TrainConfig, task: Task) -> SubgoalNet | SubgoalCellNet:
    """A fresh sub-goal network for ``config.subgoal_objective`` (initialised from torch's global generator)."""
    if config.subgoal_objective == "paths":
        grid_map = task.grid_map
        return SubgoalCellNet(
            grid_map.width, grid_map.height, config.subgoal_hidden, task.num_stages, keyed=task.num_stages > 1
        )
    return SubgoalNet(goal_feature_dim(task.num_stages), config.subgoal_hidden)


def policy_inputs(config: TrainConfig, task: Task) -> np.ndarray:
    """What the policy network sees of each state (S, D): the observation, or (the shared ablation, on the grid)
    the cell with the training target as goal features."""
    if not config.shared:
        return np.asarray(task.obs)
    grid_map = task.grid_map
    cells_xy = grid_map.positions_of(np.arange(grid_map.width * grid_map.height))
    target_xy = np.broadcast_to(np.asarray(grid_map.target), cells_xy.shape)
    return goal_features(cells_xy, target_xy, grid_map.width, grid_map.height)
