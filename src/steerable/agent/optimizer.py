"""The policy network's optimizer: one Adam, shared by A2C, RND's predictor, the inverse module and SIL."""

from __future__ import annotations

from typing import Any

import numpy as np

from steerable.agent.networks import RND, ActorCritic, InverseModule
from steerable.agent.numpy_nets import Adam, clip_by_global_norm, flat, flatten_parameters

Grads = list[np.ndarray]


class PolicyOptimizer:
    """Adam over two flat parameter groups: the policy network less its intrinsic value head, which SIL steps
    too, and what only A2C steps move (the intrinsic value head, RND's predictor, the inverse module).

    Adam is per element, so grouping changes no arithmetic; and since RND's predictor and the inverse module
    have parameters of their own, summing their losses into the A2C loss is the same as stepping them apart.
    SIL steps use this optimizer too: its second-moment estimates keep SIL's small value coefficient small (a
    separate Adam rescaled SIL's steps to full size, and the value overshot every return).

    Build it before the numpy views of these networks (`flatten_parameters` moves their storage).
    """

    def __init__(
        self, policy: ActorCritic, rnd: RND, inverse: InverseModule, *, learning_rate: float, max_grad_norm: float
    ) -> None:
        main = [*policy.trunk.parameters(), *policy.pi.parameters(), *policy.v_ext.parameters()]
        a2c_only = [list(policy.v_int.parameters()), list(rnd.predictor.parameters()), list(inverse.net.parameters())]
        groups = [flatten_parameters(main), flatten_parameters([p for part in a2c_only for p in part])]
        self.num_main = len(main)
        self.a2c_only_sizes = [sum(p.numel() for p in part) for part in a2c_only]
        self.max_grad_norm = max_grad_norm
        self.adam = Adam(groups, lr=learning_rate, eps=1e-5)

    def step_sil(self, policy_grads: Grads) -> None:
        """A step of the first group alone (SIL, and the shared ablation), its gradient clipped."""
        main = flat(policy_grads[: self.num_main])
        self.adam.step([*clip_by_global_norm([main], self.max_grad_norm), None])

    def step_a2c(self, policy_grads: Grads, rnd_grads: Grads | None, inverse_grads: Grads | None) -> None:
        """A step of both groups; the policy network's gradient clipped, its intrinsic head's with it.

        A part with no gradient yet (RND off, the inverse module before its first move) steps on zeros, which
        moves nothing while its Adam moments are still zero.
        """
        main = flat(policy_grads[: self.num_main])
        parts = [policy_grads[self.num_main :] or None, rnd_grads, inverse_grads]  # no intrinsic head's without RND
        sized = zip(parts, self.a2c_only_sizes, strict=True)
        rest = np.concatenate([np.zeros(size, np.float32) if g is None else flat(g) for g, size in sized])
        intrinsic = rest[: self.a2c_only_sizes[0]]
        main, intrinsic[:] = clip_by_global_norm([main, intrinsic], self.max_grad_norm)
        self.adam.step([main, rest])

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return adam_state(self.adam)

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        restore_adam(self.adam, arrays, meta)


class SharedSubgoalSteps:
    """The shared ablation's D_s steps with the sub-goal network's settings (``shared_matched``): an Adam of
    their own over the policy network's first group, at the sub-goal network's learning rate and clipping."""

    def __init__(self, policy: PolicyOptimizer, *, learning_rate: float, max_grad_norm: float) -> None:
        self.num_main = policy.num_main
        self.max_grad_norm = max_grad_norm
        self.adam = Adam([policy.adam.params[0]], lr=learning_rate)  # the sub-goal network's Adam has torch's eps

    def step_sil(self, policy_grads: Grads) -> None:
        self.adam.step(clip_by_global_norm([flat(policy_grads[: self.num_main])], self.max_grad_norm))

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        return adam_state(self.adam)

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        restore_adam(self.adam, arrays, meta)


def adam_state(adam: Adam) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """An Adam's moments and step counts, for a checkpoint."""
    arrays = {f"m{k}": m for k, m in enumerate(adam.m)}
    arrays.update({f"v{k}": v for k, v in enumerate(adam.v)})
    return arrays, {"steps": adam.steps}


def restore_adam(adam: Adam, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Put back what `adam_state` saved; another layout is refused."""
    if [arrays[f"m{k}"].shape for k in range(len(meta["steps"]))] != [m.shape for m in adam.m]:
        raise ValueError("another optimizer layout")
    for k in range(len(adam.m)):
        adam.m[k][...] = arrays[f"m{k}"]
        adam.v[k][...] = arrays[f"v{k}"]
    adam.steps = list(meta["steps"])
