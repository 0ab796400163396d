"""SIL's replay memory: past samples with their returns, prioritised by clipped advantage ``(R - V)+`` in a sum
tree. D holds the policy network's episodes; D_s (`steerable.subgoals.learner`) the edited sub-goal samples."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

_EPS = 1e-8


class SILBatch(NamedTuple):
    indices: np.ndarray
    """(B,) slots in the replay, for `SILReplay.update_priorities`."""
    keys: np.ndarray
    """(B, key_width) int64: what the sample is about (a cell; or a cell and a goal cell)."""
    actions: np.ndarray
    """(B,) int64."""
    returns: np.ndarray
    """(B,) float32: the discounted return R."""
    weights: np.ndarray
    """(B,) float32: importance weights of prioritised sampling, max 1."""


class SumTree:
    """Sums of leaf weights in a binary tree, so sampling in proportion to weight is O(log n), vectorised."""

    def __init__(self, capacity: int) -> None:
        self.depth = max(capacity - 1, 1).bit_length()
        self.leaves = 1 << self.depth
        self.tree = np.zeros(2 * self.leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def set(self, indices: np.ndarray, weights: np.ndarray) -> None:
        node = np.asarray(indices, dtype=np.int64) + self.leaves
        tree = self.tree
        tree[node] = weights
        # A level of up to 2048 + 8 x (changed leaves) nodes is recomputed whole: one strided sum costs less
        # than gathering and scattering the changed nodes' parents there (measured on 40 and 2048 of 2^17).
        whole = 2048 + 8 * len(node)
        for level in range(self.depth - 1, -1, -1):  # the nodes of a level are [2^level, 2^(level + 1))
            first = 1 << level
            if first <= whole:
                tree[first : 2 * first] = tree[2 * first : 4 * first : 2] + tree[2 * first + 1 : 4 * first : 2]
            else:  # the changed leaves' parents (repeats get the same sum, so duplicates do no harm)
                node >>= 1
                left = node << 1
                tree[node] = tree[left] + tree[left + 1]

    def get(self, indices: np.ndarray) -> np.ndarray:
        return self.tree[np.asarray(indices) + self.leaves]

    def find(self, values: np.ndarray) -> np.ndarray:
        """For each value in [0, total), the leaf whose cumulative-weight interval holds it.

        The values are looked up in ascending order (neighbouring lookups then touch neighbouring memory), the
        top of the tree as one search of the running sum over a level of up to 4096 nodes, then one level per
        step down; the answers come back in the order asked.
        """
        order = np.argsort(values)
        ascending = values[order]
        top = min(self.depth, 12)
        first = 1 << top
        level = self.tree[first : 2 * first]
        bounds = np.cumsum(level)
        node = np.minimum(np.searchsorted(bounds, ascending, side="right"), first - 1)
        remaining = ascending - (bounds[node] - level[node])  # what is left within the node found
        node += first
        for _ in range(self.depth - top):
            node <<= 1  # the left child
            left = self.tree[node]
            go_right = remaining >= left
            remaining -= left * go_right  # less the left child's sum where the value lies right of it
            node += go_right
        leaves = np.empty(len(values), dtype=np.int64)
        leaves[order] = node - self.leaves
        return leaves


class SILReplay:
    """A FIFO replay of ``(keys, action, return)`` sampled in proportion to ``priority ** alpha``.

    New samples get the highest priority seen so far; `update_priorities` sets ``(R - V)+`` after each update.
    ``alpha = 0`` samples uniformly.
    """

    def __init__(self, capacity: int, key_width: int, *, alpha: float = 0.6, beta: float = 0.1) -> None:
        self.capacity = capacity
        self.alpha = alpha
        self.beta = beta
        self.keys = np.zeros((capacity, key_width), dtype=np.int64)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.returns = np.zeros(capacity, dtype=np.float32)
        self.tree = SumTree(capacity) if alpha else None
        self.size = 0
        self.cursor = 0
        self.max_priority = 1.0

    def __len__(self) -> int:
        return self.size

    def add(self, keys: np.ndarray, actions: np.ndarray, returns: np.ndarray) -> None:
        n = len(actions)
        if n == 0:
            return
        if n > self.capacity:
            keys, actions, returns = keys[-self.capacity :], actions[-self.capacity :], returns[-self.capacity :]
            n = self.capacity
        slots = (self.cursor + np.arange(n)) % self.capacity
        self.keys[slots] = keys.reshape(n, -1)
        self.actions[slots] = actions
        self.returns[slots] = returns
        if self.tree is not None:
            self.tree.set(slots, np.full(n, self.max_priority**self.alpha + _EPS))
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> SILBatch:
        if self.tree is None:  # uniform
            indices = rng.integers(self.size, size=batch_size)
            ones = np.ones(batch_size, dtype=np.float32)
            return SILBatch(indices, self.keys[indices], self.actions[indices], self.returns[indices], ones)
        total = self.tree.total
        indices = np.minimum(self.tree.find(rng.random(batch_size) * total), self.size - 1)
        probs = self.tree.get(indices) / total
        weights = (self.size * probs) ** -self.beta
        weights = (weights / weights.max()).astype(np.float32)
        return SILBatch(indices, self.keys[indices], self.actions[indices], self.returns[indices], weights)

    def update_priorities(self, indices: np.ndarray, clipped_advantages: np.ndarray) -> None:
        if self.tree is None:
            return
        self.tree.set(indices, clipped_advantages.astype(np.float64) ** self.alpha + _EPS)
        if len(clipped_advantages):
            self.max_priority = max(self.max_priority, float(clipped_advantages.max()))

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The memory as arrays (its sum tree's too) and a header, for a checkpoint."""
        arrays: dict[str, np.ndarray] = {"keys": self.keys, "actions": self.actions, "returns": self.returns}
        if self.tree is not None:
            arrays["tree"] = self.tree.tree
        return arrays, {"size": self.size, "cursor": self.cursor, "max_priority": self.max_priority}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.keys[...], self.actions[...], self.returns[...] = arrays["keys"], arrays["actions"], arrays["returns"]
        if self.tree is not None:
            self.tree.tree[...] = arrays["tree"]
        self.size, self.cursor, self.max_priority = meta["size"], meta["cursor"], meta["max_priority"]
