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

import numpy as np
import torch
from torch import nn

from steerable.agent.networks import ActorCritic, InverseModule, SubgoalCellNet

Array = np.ndarray


@dataclass
class _Layer:
    weight: Array
    bias: Array
    activation: str | None
    slope: float = 0.01


def _layer_output(layer: _Layer, x: Array) -> Array:
    """``activation(x W^T + b)``, in place on the new array."""
    z = x @ layer.weight.T
    z += layer.bias
    if layer.activation == "tanh":
        return np.tanh(z, out=z)
    if layer.activation == "relu":
        return np.maximum(z, 0, out=z)
    if layer.activation == "leaky":  # max(z, slope z) for a slope in [0, 1]: several times faster than np.where
        return np.maximum(z, z * layer.slope, out=z)
    return z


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
                    if not 0.0 <= module.negative_slope <= 1.0:
                        raise ValueError("NumpyMLP handles LeakyReLU slopes in [0, 1]")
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
            y = _layer_output(layer, x)
            cache += [x, y]
            x = y
        return x, cache

    def apply(self, x: Array) -> Array:
        """The output alone (no cache), for acting."""
        for layer in self.layers:
            x = _layer_output(layer, x)
        return x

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
            # In place, as torch's addcdiv: p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
            update = np.sqrt(v)
            update /= np.sqrt(1 - b2**t)
            update += self.eps
            np.divide(m, update, out=update)
            update *= self.lr / (1 - b1**t)
            p -= update


def clip_by_global_norm(grads: list[Array], max_norm: float) -> list[Array]:
    """torch's ``clip_grad_norm_``: scale all gradients by ``max_norm / (norm + 1e-6)`` when that is below 1.

    One dot product per array: pass flat gradients (`flat`) rather than one array per parameter.
    """
    norm = float(np.sqrt(sum(float(np.dot(g.ravel(), g.ravel())) for g in grads)))
    coef = max_norm / (norm + 1e-6)
    if coef < 1.0:
        return [g * np.float32(coef) for g in grads]
    return grads


@dataclass(frozen=True)
class Rows:
    """A batch of states as the distinct states it holds and each sample's row among them (a dataclass, not a
    NamedTuple: ``index`` would shadow tuple's)."""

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


def log_prob_grads(probs: Array, index: Array, actions: Array, scale: Array) -> Array:
    """d/d logits of ``-sum_i scale_i log pi(actions_i | row index_i)`` per row (U, A), given the rows' softmax
    ``probs``: each row's probabilities times its samples' summed scale, less that scale per action taken."""
    num_rows, num_actions = probs.shape
    grads = probs * sum_rows(index, scale, num_rows)[:, None]
    grads -= sum_rows(index * num_actions + actions, scale, num_rows * num_actions).reshape(num_rows, -1)
    return grads


def log_softmax(logits: Array) -> Array:
    shifted = logits - logits.max(axis=-1, keepdims=True)
    return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


class NumpyActorCritic:
    """`ActorCritic` (trunk, policy head, extrinsic and intrinsic value heads) as numpy views.

    The three heads are single Linear layers on the trunk's output; they run as one (6, hidden) matrix, one
    matmul each way instead of three.
    """

    def __init__(self, net: ActorCritic) -> None:
        self.trunk = NumpyMLP(net.trunk)
        self.heads = [NumpyMLP(net.pi), NumpyMLP(net.v_ext), NumpyMLP(net.v_int)]
        assert all(len(h.layers) == 1 and h.layers[0].activation is None for h in self.heads)
        self.num_actions = len(self.heads[0].layers[0].bias)

    @property
    def params(self) -> list[Array]:
        return self.trunk.params + [p for head in self.heads for p in head.params]

    def _heads(self) -> tuple[Array, Array]:
        """The heads' weights (num_actions + 2, hidden) and biases, stacked: read afresh, as steps change them."""
        layers = [head.layers[0] for head in self.heads]
        return np.concatenate([layer.weight for layer in layers]), np.concatenate([layer.bias for layer in layers])

    def logits(self, x: Array) -> Array:
        """The policy head alone (B, 4), for acting."""
        return self.heads[0].apply(self.trunk.apply(x))

    def forward(self, x: Array) -> tuple[Array, Array, Array, tuple[list[Array], Array, Array]]:
        """Logits (B, 4), extrinsic value (B,), intrinsic value (B,), and the cache for `backward`."""
        h, trunk_cache = self.trunk.forward(x)
        weight, bias = self._heads()
        out = h @ weight.T + bias
        a = self.num_actions
        return out[:, :a], out[:, a], out[:, a + 1], (trunk_cache, h, weight)

    def backward(
        self, cache: tuple[list[Array], Array, Array], g_logits: Array, g_ext: Array, g_int: Array | None
    ) -> list[Array]:
        """Gradients in `params` order; without ``g_int`` the intrinsic head's are left out (it takes no part)."""
        trunk_cache, h, weight = cache
        a = self.num_actions
        g = np.empty((len(h), a + 1 + (g_int is not None)), dtype=np.float32)
        g[:, :a], g[:, a] = g_logits, g_ext
        if g_int is not None:
            g[:, a + 1] = g_int
        g_weight, g_bias = g.T @ h, g.sum(0)
        grads_trunk, _ = self.trunk.backward(trunk_cache, g @ weight[: g.shape[1]])
        grads_heads = [g_weight[:a], g_bias[:a], g_weight[a : a + 1], g_bias[a : a + 1]]
        if g_int is not None:
            grads_heads += [g_weight[a + 1 :], g_bias[a + 1 :]]
        return grads_trunk + grads_heads


class NumpyInverse:
    """`InverseModule` as a numpy view, on cell numbers: positions come from ``cell_xy`` (num_cells, 2)."""

    def __init__(self, inverse: InverseModule, cell_xy: Array) -> None:
        self.mlp = NumpyMLP(inverse.net)
        self.cell_xy = np.asarray(cell_xy, dtype=np.float32)
        self.scale = np.float32(inverse.diff_scale.item())
        self.pair = inverse.pair

    def forward(self, here: Array, there: Array) -> tuple[Array, list[Array]]:
        """Logits (B, 4) of the action that took each cell ``here`` to ``there``, and the cache `backward` needs."""
        start, end = self.cell_xy[here], self.cell_xy[there]
        return self.mlp.forward(np.concatenate([start, end if self.pair else (end - start) * self.scale], 1))

    def cross_entropy_grads(self, rows: Array, *, loss: bool = True) -> tuple[list[Array], float]:
        """Gradients (in `NumpyMLP.params` order) of the mean cross-entropy of the action in each row of ``rows``
        (B, 3) ``[cell, next cell, action]``, and that loss (NaN with ``loss=False``).

        A batch drawn from the move buffer repeats moves (about 160 distinct in 256), so each distinct row runs
        once, its gradient weighted by its share of the batch.
        """
        num_cells = len(self.cell_xy)
        num_actions = len(self.mlp.layers[-1].bias)
        keys = (rows[:, 0] * num_cells + rows[:, 1]) * num_actions + rows[:, 2]
        distinct, counts = np.unique(keys, return_counts=True)
        pairs, actions = np.divmod(distinct, num_actions)
        logits, cache = self.forward(pairs // num_cells, pairs % num_cells)
        log_probs = log_softmax(logits)
        share = (counts / len(rows)).astype(np.float32)
        picked = (np.arange(len(distinct)), actions)
        value = float(-(log_probs[picked] * share).sum()) if loss else float("nan")
        g = np.exp(log_probs)  # d/d logits of -log softmax(logits)[a]: softmax less one at a
        g[picked] -= 1.0
        g *= share[:, None]
        return self.mlp.backward(cache, g)[0], value

    def predict(self, here: Array, there: Array) -> Array:
        """The action the module names for each pair of cells (B,), each distinct pair run once."""
        num_cells = len(self.cell_xy)
        pairs, index = np.unique(np.asarray(here) * num_cells + there, return_inverse=True)
        logits, _ = self.forward(pairs // num_cells, pairs % num_cells)
        return logits.argmax(-1)[index]


class NumpyCellNet:
    """`SubgoalCellNet` as numpy views of its parameters, moved into one flat array (`flatten_parameters`): the
    four embedding tables, the offset layer and the head, forward and backward by hand (as the policy
    network's updates: torch's per-operation overhead, not arithmetic, was the cost at these sizes)."""

    def __init__(self, net: SubgoalCellNet) -> None:
        self.flat = flatten_parameters(list(net.parameters()))
        views = [p.data.numpy() for p in net.parameters()]
        self.tables = [views[0], views[2], views[1], views[3]]  # in feature order: s column, s row, g column, g row
        self.rest_weight, self.rest_bias = views[4], views[5]
        self.head = NumpyMLP(net.head)

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, list[np.ndarray]]]:
        """Outputs (B, 4) for `goal_features` (``cells``) rows, and the cache `backward` needs."""
        index = x[:, :4].astype(np.int64)
        rest = x[:, 4:]
        pre = rest @ self.rest_weight.T
        pre += self.rest_bias
        for k, table in enumerate(self.tables):
            pre += table[index[:, k]]
        q, cache = self.head.forward(np.maximum(pre, 0))
        return q, (x, pre, cache)

    def backward(self, cache: tuple[np.ndarray, np.ndarray, list[np.ndarray]], g_out: np.ndarray) -> np.ndarray:
        """The gradient of every parameter given d loss / d output, flat in the order of ``self.flat``."""
        x, pre, head_cache = cache
        head_grads, g = self.head.backward(head_cache, g_out, need_input=True)
        g = g * (pre > 0)
        index = x[:, :4].astype(np.int64)
        table_grads = []
        for k, table in enumerate(self.tables):  # rows summed by index: a one-hot matrix times g
            picks = np.zeros((len(table), len(g)), dtype=np.float32)
            picks[index[:, k], np.arange(len(g))] = 1.0
            table_grads.append(picks @ g)
        s_col, s_row, g_col, g_row = table_grads
        return flat([s_col, g_col, s_row, g_row, g.T @ x[:, 4:], g.sum(0), *head_grads])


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
