"""The learned move model of a ``train maps`` run as a table, so that steering needs no torch.

`steerable.subgoals.maps_net.MapsSubgoalNet`'s move model reads only a 3 x 3 patch of two planes around each
cell: the walls (0 beyond the edge) and "outside the map". Its input is therefore one of 2^9 wall patterns
times 2^4 edge cases (the cell in the top row, bottom row, left column, right column): 8,192 inputs. The
table holds the network's answer for each (which moves it believes leave the cell, logit > 0), computed once
from the weights in float64; a map's move model is then one lookup a cell (`believed`). Nothing here reads a
map's walls except as the network's input.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import MOVES_8

WEIGHT_NAMES = ("model.0.weight", "model.0.bias", "model.2.weight", "model.2.bias", "model.4.weight", "model.4.bias")
"""The move model's parameters, as `MapsSubgoalNet`'s state dict names them."""

NUM_PATTERNS = 1 << 13
"""9 wall bits (the 3 x 3 patch, row by row) and 4 edge bits (top, bottom, left, right)."""


def expected_shapes(hidden: int, num_moves: int) -> dict[str, tuple[int, ...]]:
    """The shapes of `WEIGHT_NAMES` for a network of ``hidden`` channels and ``num_moves`` moves."""
    return {
        "model.0.weight": (hidden, 2, 3, 3),
        "model.0.bias": (hidden,),
        "model.2.weight": (hidden, hidden, 1, 1),
        "model.2.bias": (hidden,),
        "model.4.weight": (num_moves, hidden, 1, 1),
        "model.4.bias": (num_moves,),
    }


def _planes_of_patterns() -> np.ndarray:
    """The network's input for every pattern code (NUM_PATTERNS, 2, 3, 3): wall plane, outside plane."""
    codes = np.arange(NUM_PATTERNS)
    walls = ((codes[:, None] >> np.arange(9)) & 1).reshape(-1, 3, 3).astype(np.float64)
    top, bottom, left, right = (((codes >> (9 + k)) & 1).astype(bool) for k in range(4))
    outside = np.zeros((NUM_PATTERNS, 3, 3))
    outside[top, 0, :] = 1.0
    outside[bottom, 2, :] = 1.0
    outside[left, :, 0] = 1.0
    outside[right, :, 2] = 1.0
    walls[outside > 0] = 0.0  # beyond the edge the wall plane is padding (0); such codes are never looked up
    return np.stack([walls, outside], axis=1)


@dataclass(frozen=True)
class MoveTable:
    """Which moves the network believes leave a cell, for each of its `NUM_PATTERNS` inputs."""

    opens: np.ndarray
    """(NUM_PATTERNS, M) bool."""

    @property
    def num_moves(self) -> int:
        return int(self.opens.shape[1])

    @classmethod
    def of_weights(cls, weights: Mapping[str, np.ndarray]) -> MoveTable:
        """The table of a move model's weights (`WEIGHT_NAMES`, as numpy arrays)."""
        missing = [name for name in WEIGHT_NAMES if name not in weights]
        if missing:
            raise InputError(f"a move model needs {', '.join(missing)}")
        w = {name: np.asarray(weights[name], dtype=np.float64) for name in WEIGHT_NAMES}
        inputs = _planes_of_patterns().reshape(NUM_PATTERNS, -1)
        hidden = np.maximum(inputs @ w["model.0.weight"].reshape(len(w["model.0.bias"]), -1).T + w["model.0.bias"], 0)
        hidden = np.maximum(hidden @ w["model.2.weight"][:, :, 0, 0].T + w["model.2.bias"], 0)
        logits = hidden @ w["model.4.weight"][:, :, 0, 0].T + w["model.4.bias"]
        return cls(logits > 0)

    @classmethod
    def rule(cls, num_moves: int = 4) -> MoveTable:
        """The grid's own rule, learned by nothing: a move leaves its cell unless it points at a wall (off the
        map counts as leaving, as the true moves do), and a diagonal needs both cells beside it free. What a run
        that sensed its map by walking plans with (`steerable.agent.belief`)."""
        if num_moves not in (4, 8):
            raise InputError(f"moves are 4 or 8, got {num_moves}")
        walls = _planes_of_patterns()[:, 0] > 0  # (patterns, 3, 3): row dy + 1, column dx + 1
        opens = np.zeros((NUM_PATTERNS, num_moves), dtype=bool)
        for m, (dx, dy) in enumerate(MOVES_8[:num_moves]):
            opens[:, m] = ~walls[:, 1 + dy, 1 + dx]
            if dx and dy:
                opens[:, m] &= ~walls[:, 1, 1 + dx] & ~walls[:, 1 + dy, 1]
        return cls(opens)

    def packed(self, walls: np.ndarray) -> np.ndarray:
        """The move model on one map, one byte a cell (H, W) uint8, bit m for move m (what
        `steerable.planning.astar.astar_path_over` searches), from its walls (H, W) bool: one lookup a cell."""
        walls = np.asarray(walls, dtype=bool)
        height, width = walls.shape
        padded = np.zeros((height + 2, width + 2), dtype=np.uint16)
        padded[1:-1, 1:-1] = walls
        codes = np.zeros((height, width), dtype=np.uint16)
        for k in range(9):
            dy, dx = divmod(k, 3)
            codes |= padded[dy : dy + height, dx : dx + width] << k
        codes[0, :] |= 1 << 9
        codes[-1, :] |= 1 << 10
        codes[:, 0] |= 1 << 11
        codes[:, -1] |= 1 << 12
        bits = (self.opens.astype(np.uint8) << np.arange(self.num_moves, dtype=np.uint8)).sum(axis=1, dtype=np.uint8)
        return bits[codes]

    def believed(self, walls: np.ndarray) -> np.ndarray:
        """The move model on one map (M, H, W) bool, from its walls (H, W) bool."""
        return unpack_moves(self.packed(walls), self.num_moves)


def unpack_moves(packed: np.ndarray, num_moves: int) -> np.ndarray:
    """A packed move model (H, W) uint8 as (M, H, W) bool."""
    return ((packed[None] >> np.arange(num_moves, dtype=np.uint8)[:, None, None]) & 1).astype(bool)
