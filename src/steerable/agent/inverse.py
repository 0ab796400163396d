"""The inverse module's data and updates: f(s, s') names the action that took s to s', learned online from
real moves; memory editing asks it for the actions of reversed walks.

One module (`steerable.agent.networks.InverseModule`, on ``[s, s' - s]``), trained two ways:

- `InverseLearner`, the paper's method on one map: cells of that map, moves kept in a ring, its gradients
  stepped by the one Adam that also steps A2C, RND and SIL (`steerable.agent.optimizer`), as the paper trains
  them together;
- `CrossMapInverseLearner`, the map-conditioned method: positions in cells across a stream of maps of
  different sizes, the recent maps' moves kept, stepped by an Adam of its own after each map's walk (there is
  no policy network to share one with).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np
import torch
from torch.nn import functional

from steerable.agent.networks import InverseModule
from steerable.agent.numpy_nets import NumpyInverse
from steerable.maps.generate import MAX_SIDE
from steerable.maps.grid_map import GridMap

HOLDOUT_CAPACITY = 10_000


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


def holdout_accuracy(inverse: NumpyInverse, holdout: TransitionBuffer) -> float:
    """Share of held-out real transitions whose action the inverse module names correctly (NaN if none)."""
    if not holdout.size:
        return float("nan")
    rows = holdout.data[: holdout.size]
    return float((inverse.predict(rows[:, 0], rows[:, 1]) == rows[:, 2]).mean())


class InverseLearner:
    """The inverse module trained on every real move of the finished episodes (moves that stay put name no
    action), a share of them held out to measure its accuracy (``inverse/accuracy``)."""

    def __init__(
        self,
        inverse: InverseModule,
        cell_xy: np.ndarray,
        grid_map: GridMap,
        *,
        capacity: int,
        holdout_share: float,
        batch_size: int,
    ) -> None:
        self.view = NumpyInverse(inverse, cell_xy)
        self.grid_map = grid_map  # every stage's map numbers its cells alike
        self.train, self.holdout = TransitionBuffer(capacity), TransitionBuffer(HOLDOUT_CAPACITY)
        self.holdout_share, self.batch_size = holdout_share, batch_size
        self.pending: list[tuple[np.ndarray, np.ndarray]] = []

    def store(self, positions: np.ndarray, actions: np.ndarray, rng: np.random.Generator) -> None:
        """A walk's moves (positions (T + 1, 2), actions (T,)), for the buffers at the next `flush`; each is held
        out with probability ``holdout_share``."""
        cells = self.grid_map.cells_of(positions)
        rows = np.stack([cells[:-1], cells[1:], actions], 1)[cells[1:] != cells[:-1]]  # the moves
        self.pending.append((rows, rng.random(len(rows)) < self.holdout_share))

    def flush(self) -> None:
        """The stored moves into the buffers, in the order they were stored."""
        if self.pending:
            rows, holdout = (np.concatenate(parts) for parts in zip(*self.pending, strict=True))
            self.holdout.add(rows[holdout])
            self.train.add(rows[~holdout])
            self.pending.clear()

    def gradients(self, rng: np.random.Generator, *, logs: bool) -> tuple[list[np.ndarray] | None, float]:
        """The gradients of the cross-entropy on a batch of real moves, and the loss (NaN where not logged);
        None and 0 before the first move."""
        if not self.train.size:
            return None, 0.0
        return self.view.cross_entropy_grads(self.train.sample(self.batch_size, rng), loss=logs)

    def accuracy(self) -> float:
        return holdout_accuracy(self.view, self.holdout)

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        buffers = {"train": self.train, "holdout": self.holdout}
        return {name: b.data for name, b in buffers.items()}, {name: [b.size, b.cursor] for name, b in buffers.items()}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        for name, b in (("train", self.train), ("holdout", self.holdout)):
            b.data[...] = arrays[name]
            b.size, b.cursor = meta[name]


class CrossMapInverseLearner:
    """The inverse module on positions in cells across maps, trained online on every real move of each map's
    walk (a tenth held out); it names the actions of reversed moves (`steerable.subgoals.transitions`)."""

    def __init__(self, hidden: int, learning_rate: float = 3e-3, *, num_moves: int = 4) -> None:
        self.net = InverseModule(2, hidden, diff_scale=float(MAX_SIDE), num_actions=num_moves)
        self.learning_rate = learning_rate
        self.train_rows: list[np.ndarray] = []
        self.holdout: list[np.ndarray] = []

    @cached_property
    def optimizer(self) -> torch.optim.Optimizer:
        """Made at the first update: a run loaded to steer never trains it (and Adam's first construction
        imports torch's compiler, 1.4 s)."""
        return torch.optim.Adam(self.net.parameters(), lr=self.learning_rate)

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
