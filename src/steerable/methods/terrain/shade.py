"""`ShadeCosts`: what a cell costs, predicted from its colour by a small network (docs/protocol.md, Terrain).

Where a map's kinds vary in shade cell by cell (no two greens alike) and the costs vary with the shade, a table
of colours knows only the shades it stepped on. The network (3 inputs, two hidden layers of 32 tanh units, one
output: the log of the cost) is fitted to every observed step at the end of the walk, and predicts the cost of
any shade. Exploring, it wants a few steps in every part of the colour space the map holds (each channel cut
into 8 levels: 512 boxes), so that what it predicts lies between shades it saw.

It is numpy throughout (fitted by full-batch Adam), so a run steers without torch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from steerable.errors import InputError
from steerable.maps.grid_map import Pos
from steerable.maps.terrain import TerrainMap

LEVELS = 8
"""Each colour channel is cut into this many levels: the boxes of colour space exploration fills."""


def colour_boxes(colours: np.ndarray) -> np.ndarray:
    """The box of colour space (0 to LEVELS**3 - 1) of each colour (..., 3) uint8."""
    q = colours.astype(np.int64) * LEVELS // 256
    return (q[..., 0] * LEVELS + q[..., 1]) * LEVELS + q[..., 2]


@dataclass
class ShadeCosts:
    """Learns cost from colour: observations while walking, a network fitted at the end (`finish`)."""

    seed: int = 0
    per_box: int = 3
    """Steps wanted in each box of colour space that the map's cells occupy."""
    hidden: int = 32
    iterations: int = 3000
    colours: list[tuple[int, int, int]] = field(default_factory=list, repr=False)
    costs: list[float] = field(default_factory=list, repr=False)
    weights: dict[str, np.ndarray] | None = field(default=None, repr=False)
    _box_counts: np.ndarray = field(default_factory=lambda: np.zeros(LEVELS**3, dtype=np.int64), repr=False)

    def observe(self, terrain: TerrainMap, cell: Pos, unit_cost: float) -> None:
        colour = terrain.colours[cell[1], cell[0]]
        self.colours.append((int(colour[0]), int(colour[1]), int(colour[2])))
        self.costs.append(unit_cost)
        self._box_counts[colour_boxes(colour)] += 1

    def wanted(self, terrain: TerrainMap) -> list[np.ndarray]:
        short = self._box_counts < self.per_box
        mask = short[colour_boxes(terrain.colours)] & terrain.passable
        return [mask] if mask.any() else []

    def finish(self, terrain: TerrainMap) -> None:
        if not self.costs:
            raise InputError("the walk stepped on no cell: nothing to learn costs from")
        x = np.asarray(self.colours, dtype=np.float64) / 255.0
        y = np.log(np.asarray(self.costs, dtype=np.float64))
        self.weights = fit_mlp(x, y, hidden=self.hidden, iterations=self.iterations, seed=self.seed)

    def predict(self, colours: np.ndarray) -> np.ndarray:
        """The predicted cost of each colour (N, 3) uint8."""
        if self.weights is None:
            raise InputError("the shade network is not fitted (no walk finished)")
        return np.exp(mlp_forward(self.weights, colours.astype(np.float64) / 255.0)[0])

    def cost_grid(self, terrain: TerrainMap) -> np.ndarray:
        flat = terrain.colours.reshape(-1, 3)
        unique, inverse = np.unique(flat, axis=0, return_inverse=True)
        predicted = self.predict(unique)[inverse.reshape(-1)].reshape(terrain.height, terrain.width)
        return np.where(terrain.passable, predicted, np.inf)

    def unknown(self, terrain: TerrainMap) -> list[str]:
        return []  # it predicts any colour's cost

    def to_dict(self) -> dict[str, Any]:
        if self.weights is None:
            raise InputError("the shade network is not fitted (no walk finished)")
        return {
            "model": "shade",
            "seed": self.seed,
            "per_box": self.per_box,
            "hidden": self.hidden,
            "observations": len(self.costs),
            "weights": {name: value.tolist() for name, value in self.weights.items()},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str) -> ShadeCosts:
        try:
            hidden = int(data["hidden"])
            weights = {name: np.asarray(value, dtype=np.float64) for name, value in data["weights"].items()}
            shapes = {
                "w1": (3, hidden),
                "b1": (hidden,),
                "w2": (hidden, hidden),
                "b2": (hidden,),
                "w3": (hidden,),
                "b3": (),
            }
            if {k: v.shape for k, v in weights.items()} != shapes:
                raise ValueError("shapes")
            return cls(seed=int(data["seed"]), per_box=int(data["per_box"]), hidden=hidden, weights=weights)
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{source}: corrupt shade network") from None


def mlp_forward(w: dict[str, np.ndarray], x: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """The network's output (N,) for inputs (N, 3), and its hidden activations (for the gradient)."""
    h1 = np.tanh(x @ w["w1"] + w["b1"])
    h2 = np.tanh(h1 @ w["w2"] + w["b2"])
    return h2 @ w["w3"] + w["b3"], (h1, h2)


def fit_mlp(x: np.ndarray, y: np.ndarray, *, hidden: int, iterations: int, seed: int) -> dict[str, np.ndarray]:
    """Weights of the network fitted to ``y`` (N,) from ``x`` (N, 3) by full-batch Adam on the mean squared
    error, from a seeded start (inputs centred on 0.5; the output's bias starts at the mean)."""
    rng = np.random.default_rng(seed)
    w = {
        "w1": rng.normal(0, 1.0, (3, hidden)),
        "b1": np.zeros(hidden),
        "w2": rng.normal(0, 1.0 / np.sqrt(hidden), (hidden, hidden)),
        "b2": np.zeros(hidden),
        "w3": rng.normal(0, 0.1 / np.sqrt(hidden), hidden),
        "b3": np.array(float(y.mean())),
    }
    w["b1"] = -0.5 * w["w1"].sum(0)  # the first layer centred on mid-grey
    moments = {k: (np.zeros_like(v), np.zeros_like(v)) for k, v in w.items()}
    rate, beta1, beta2 = 0.01, 0.9, 0.999
    n = len(y)
    for step in range(1, iterations + 1):
        out, (h1, h2) = mlp_forward(w, x)
        err = 2.0 * (out - y) / n
        grads = {"w3": h2.T @ err, "b3": np.array(err.sum())}
        d2 = np.outer(err, w["w3"]) * (1 - h2**2)
        grads["w2"], grads["b2"] = h1.T @ d2, d2.sum(0)
        d1 = (d2 @ w["w2"].T) * (1 - h1**2)
        grads["w1"], grads["b1"] = x.T @ d1, d1.sum(0)
        for key, grad in grads.items():
            m, v = moments[key]
            m[...] = beta1 * m + (1 - beta1) * grad
            v[...] = beta2 * v + (1 - beta2) * grad**2
            w[key] = w[key] - rate * (m / (1 - beta1**step)) / (np.sqrt(v / (1 - beta2**step)) + 1e-8)
    return w
