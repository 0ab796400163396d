"""Forward and backward passes and Adam in numpy for the small MLPs the training loops update.

For 2-64-64 networks the cost of a torch update is per-operation and autograd overhead, not arithmetic; the
same update in numpy is several times faster. The torch modules stay the home of the parameters (checkpoints,
controllers): `NumpyMLP` works on numpy views of their tensors, so every update lands in the modules.
Tests check every gradient here against torch's autograd.

On a tabulated task a batch repeats states (a SIL batch of 512 holds about 120 of the grid's 400), and a
network's output and its gradient depend on the state alone. So the loops run each network once per distinct
state (`distinct_rows`) and sum the per-sample gradients by state (`sum_rows`) before the backward pass: the
same gradient, for a quarter of the arithmetic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from steerable.nets import ActorCritic, InverseModule

Array = np.ndarray


@dataclass
class _Layer:
    weight: Array
    bias: Array
    activation: str | None
    slope: float = 0.01


class NumpyMLP:
    """A view of one or more ``nn.Sequential`` stacks of Linear layers and Tanh/ReLU/LeakyReLU activations."""

    def __init__(self, sequential: nn.Sequential) -> None:
        self.layers: list[_Layer] = []
        for module in sequential:
            if isinstance(module, nn.Linear):
                self.layers.append(_Layer(module.weight.data.numpy(), module.bias.data.numpy(), None))
            elif isinstance(module, (nn.Tanh, nn.ReLU, nn.LeakyReLU)):
                kind = {nn.Tanh: "tanh", nn.ReLU: "relu", nn.LeakyReLU: "leaky"}[type(module)]
                self.layers[-1].activation = kind
                if isinstance(module, nn.LeakyReLU):
                    self.layers[-1].slope = float(module.negative_slope)
            else:
                raise TypeError(f"NumpyMLP does not handle {type(module).__name__}")

    @property
    def params(self) -> list[Array]:
        return [a for layer in self.layers for a in (layer.weight, layer.bias)]

    def forward(self, x: Array) -> tuple[Array, list[Array]]:
        """Output and the cache `backward` needs (each layer's input and output)."""
        cache = []
        for layer in self.layers:
            z = x @ layer.weight.T + layer.bias
            if layer.activation == "tanh":
                y = np.tanh(z)
            elif layer.activation == "relu":
                y = np.maximum(z, 0)
            elif layer.activation == "leaky":
                y = np.where(z > 0, z, z * layer.slope)
            else:
                y = z
            cache += [x, y]
            x = y
        return x, cache

    def backward(self, cache: list[Array], grad_out: Array, *, need_input: bool = False) -> tuple[list[Array], Array]:
        """Gradients of every parameter (in `params` order) given d loss / d output, and d loss / d input."""
        grads: list[Array] = []
        g = grad_out
        for k in range(len(self.layers) - 1, -1, -1):
            # The output tells the activation's slope: 1 - y^2 for tanh, y > 0 for (leaky) ReLU.
            layer, x, y = self.layers[k], cache[2 * k], cache[2 * k + 1]
            if layer.activation == "tanh":
                g = g * (1 - y * y)
            elif layer.activation == "relu":
                g = g * (y > 0)
            elif layer.activation == "leaky":
                g = g * np.where(y > 0, 1.0, layer.slope).astype(g.dtype)
            grads[:0] = [g.T @ x, g.sum(0)]
            if k or need_input:
                g = g @ layer.weight
        return grads, g


@dataclass
class Adam:
    """Adam as torch implements it (bias-corrected, per-parameter step counts), updating arrays in place."""

    params: Sequence[Array]
    lr: float
    eps: float = 1e-8
    betas: tuple[float, float] = (0.9, 0.999)
    m: list[Array] = field(init=False)
    v: list[Array] = field(init=False)
    steps: list[int] = field(init=False)

    def __post_init__(self) -> None:
        self.m = [np.zeros_like(p) for p in self.params]
        self.v = [np.zeros_like(p) for p in self.params]
        self.steps = [0] * len(self.params)

    def step(self, grads: Sequence[Array | None]) -> None:
        """One step; parameters whose gradient is None are left alone (as torch skips grad-less ones)."""
        b1, b2 = self.betas
        for k, (p, g) in enumerate(zip(self.params, grads, strict=True)):
            if g is None:
                continue
            self.steps[k] += 1
            t = self.steps[k]
            m, v = self.m[k], self.v[k]
            m *= b1
            m += (1 - b1) * g
            v *= b2
            v += (1 - b2) * (g * g)
            denom = np.sqrt(v) / np.sqrt(1 - b2**t) + self.eps
            p -= (self.lr / (1 - b1**t)) * m / denom


def clip_by_global_norm(grads: list[Array], max_norm: float) -> list[Array]:
    """torch's ``clip_grad_norm_``: scale all gradients by ``max_norm / (norm + 1e-6)`` when that is below 1."""
    norm = float(np.sqrt(sum(float(np.dot(g.ravel(), g.ravel())) for g in grads)))
    coef = max_norm / (norm + 1e-6)
    if coef < 1.0:
        return [g * np.float32(coef) for g in grads]
    return grads


class Rows(NamedTuple):
    """A batch of states as the distinct states it holds and each sample's row among them."""

    states: Array
    """(U,) int64: the distinct states, ascending."""
    index: Array
    """(B,) int64: each sample's row in ``states``."""


def distinct_rows(states: Array, num_states: int) -> Rows:
    """The distinct states of ``states`` (B,), each in [0, num_states), and each sample's row among them."""
    present = np.bincount(states, minlength=num_states) > 0
    return Rows(np.flatnonzero(present), (np.cumsum(present) - 1)[states])


def sum_rows(index: Array, values: Array, num_rows: int) -> Array:
    """Per-sample ``values`` (B,) summed into the rows ``index`` (B,) names: (num_rows,) float32."""
    return np.bincount(index, weights=values, minlength=num_rows).astype(np.float32)


def log_softmax(logits: Array) -> Array:
    shifted = logits - logits.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


def one_hot(actions: Array, n: int) -> Array:
    out = np.zeros((len(actions), n), dtype=np.float32)
    out[np.arange(len(actions)), actions] = 1.0
    return out


class NumpyActorCritic:
    """`ActorCritic` (trunk, policy head, extrinsic and intrinsic value heads) as numpy views."""

    def __init__(self, net: ActorCritic) -> None:
        self.trunk = NumpyMLP(net.trunk)
        self.heads = [NumpyMLP(net.pi), NumpyMLP(net.v_ext), NumpyMLP(net.v_int)]

    @property
    def params(self) -> list[Array]:
        return self.trunk.params + [p for head in self.heads for p in head.params]

    def forward(self, x: Array) -> tuple[Array, Array, Array, list[list[Array]]]:
        """Logits (B, 4), extrinsic value (B,), intrinsic value (B,), and the caches for `backward`."""
        h, trunk_cache = self.trunk.forward(x)
        outs, caches = [], [trunk_cache]
        for head in self.heads:
            out, cache = head.forward(h)
            outs.append(out)
            caches.append(cache)
        return outs[0], outs[1][:, 0], outs[2][:, 0], caches

    def backward(
        self, caches: list[list[Array]], g_logits: Array, g_ext: Array | None, g_int: Array | None
    ) -> list[Array]:
        """Gradients in `params` order; a None value gradient means that head takes no part."""
        grads_heads: list[Array] = []
        g_h = None
        for head, cache, g in zip(self.heads, caches[1:], (g_logits, g_ext, g_int), strict=True):
            if g is None:
                grads_heads += [np.zeros_like(p) for p in head.params]
                continue
            g = g if g.ndim == 2 else g[:, None]
            grads, g_in = head.backward(cache, g, need_input=True)
            grads_heads += grads
            g_h = g_in if g_h is None else g_h + g_in
        assert g_h is not None
        grads_trunk, _ = self.trunk.backward(caches[0], g_h)
        return grads_trunk + grads_heads


class NumpyInverse:
    """`InverseModule` as a numpy view, on cell numbers: positions come from ``cell_xy`` (num_cells, 2)."""

    def __init__(self, inverse: InverseModule, cell_xy: Array) -> None:
        self.mlp = NumpyMLP(inverse.net)
        self.cell_xy = np.asarray(cell_xy, dtype=np.float32)
        self.scale = np.float32(inverse.diff_scale.item())

    def forward(self, here: Array, there: Array) -> tuple[Array, list[Array]]:
        """Logits (B, 4) of the action that took each cell ``here`` to ``there``, and the cache `backward` needs."""
        start, end = self.cell_xy[here], self.cell_xy[there]
        return self.mlp.forward(np.concatenate([start, (end - start) * self.scale], 1))

    def predict(self, here: Array, there: Array) -> Array:
        """The action the module names for each pair of cells (B,), each distinct pair run once."""
        num_cells = len(self.cell_xy)
        pairs, index = np.unique(np.asarray(here) * num_cells + there, return_inverse=True)
        logits, _ = self.forward(pairs // num_cells, pairs % num_cells)
        return logits.argmax(-1)[index]


def flatten_parameters(parameters: Sequence[nn.Parameter]) -> Array:
    """Move ``parameters`` into one contiguous float32 array and return it; the tensors become views of it.

    Adam and gradient clipping then run as a few operations on one array instead of a few per tensor.
    Build `NumpyMLP` views after this, so that they see the moved storage.
    """
    flat = np.concatenate([p.detach().numpy().ravel() for p in parameters]).astype(np.float32)
    offset = 0
    for p in parameters:
        size = p.numel()
        p.data = torch.from_numpy(flat[offset : offset + size]).view(p.shape)
        offset += size
    return flat


def flat(grads: Sequence[Array]) -> Array:
    """Gradients concatenated in parameter order, to match `flatten_parameters`."""
    return np.concatenate([g.ravel() for g in grads])
