"""The policy network's one Adam: which parameters each step moves, how far (worked by hand from Adam's
formula), which gradients are clipped, the shared ablation's Adam of its own, and checkpoints of both."""

import numpy as np
import pytest
import torch

from steerable.agent.networks import RND, ActorCritic, InverseModule
from steerable.agent.optimizer import PolicyOptimizer, SharedSubgoalSteps, adam_state, restore_adam

LR = 0.01  # PolicyOptimizer's Adam has eps 1e-5: far below every gradient here, so a first step is lr


def _built(hidden=8, clip=0.5):
    torch.manual_seed(0)
    policy, rnd, inverse = ActorCritic(2, hidden), RND(2, hidden, 4), InverseModule(2, hidden)
    optimizer = PolicyOptimizer(policy, rnd, inverse, learning_rate=LR, max_grad_norm=clip)
    return policy, rnd, inverse, optimizer


def _values(module):
    return [p.detach().numpy().copy() for p in module.parameters()]


def _like(module, value):
    return [np.full(tuple(p.shape), value, np.float32) for p in module.parameters()]


def _moved(before, module):
    return [after - b for b, after in zip(before, _values(module), strict=True)]


def _heads(policy):
    """The policy network's first group (what SIL steps) and its intrinsic value head."""
    return [*policy.trunk, *policy.pi, *policy.v_ext], policy.v_int


def test_the_optimizer_holds_the_parameters_it_steps():
    policy, rnd, inverse, optimizer = _built()
    main, rest = optimizer.adam.params
    sizes = [sum(p.numel() for p in part.parameters()) for part in (policy.v_int, rnd.predictor, inverse.net)]
    assert optimizer.a2c_only_sizes == sizes and len(rest) == sum(sizes)
    assert len(main) == sum(p.numel() for p in policy.parameters()) - sizes[0]
    assert np.shares_memory(policy.trunk[0].weight.detach().numpy(), main)  # views, not copies
    assert np.shares_memory(inverse.net[0].weight.detach().numpy(), rest)


def test_a_first_a2c_step_moves_each_parameter_with_a_gradient_by_the_learning_rate():
    # Adam's first step is lr * m_hat / (sqrt(v_hat) + eps) = lr * g / (|g| + eps): lr against the gradient's
    # sign, whatever its size or clipping; a part without a gradient steps on zeros and does not move.
    policy, rnd, inverse, optimizer = _built()
    policy_before, rnd_before, inverse_before = _values(policy), _values(rnd), _values(inverse)
    optimizer.step_a2c(_like(policy, -1.0), None, _like(inverse, 3.0))
    for delta in _moved(policy_before, policy):
        np.testing.assert_allclose(delta, LR, rtol=1e-3)
    for delta in _moved(inverse_before, inverse):
        np.testing.assert_allclose(delta, -LR, rtol=1e-3)
    assert all((delta == 0).all() for delta in _moved(rnd_before, rnd))  # RND's predictor and its target
    assert optimizer.adam.steps == [1, 1]


def test_a_sil_step_moves_the_first_group_alone():
    policy, rnd, inverse, optimizer = _built()
    main, v_int = _heads(policy)
    v_int_before, rnd_before, inverse_before = _values(v_int), _values(rnd), _values(inverse)
    main_before = [p.detach().numpy().copy() for m in main for p in m.parameters()]
    optimizer.step_sil(_like(policy, 2.0))  # the intrinsic head's gradient is there, and ignored
    main_after = [p.detach().numpy() for m in main for p in m.parameters()]
    for before, after in zip(main_before, main_after, strict=True):
        np.testing.assert_allclose(after - before, -LR, rtol=1e-3)
    for before, module in ((v_int_before, v_int), (rnd_before, rnd), (inverse_before, inverse)):
        assert all((delta == 0).all() for delta in _moved(before, module))
    assert optimizer.adam.steps == [1, 0]


def test_the_policy_gradient_is_clipped_with_its_intrinsic_head_and_the_rest_is_not():
    # Two steps, the second's gradient ten times the first's. Clipped to the same norm, the two are equal and
    # each moves lr: 2 lr in all. Unclipped, Adam's second step is lr * m_hat / sqrt(v_hat) with
    # m_hat = (0.9 * 0.1 g + 0.1 * 10 g) / (1 - 0.9^2), v_hat = (0.999 * 0.001 g^2 + 0.001 * 100 g^2) / (1 - 0.999^2).
    m_hat = (0.9 * 0.1 + 0.1 * 10) / (1 - 0.9**2)
    v_hat = (0.999 * 0.001 + 0.001 * 100) / (1 - 0.999**2)
    unclipped = 1 + m_hat / np.sqrt(v_hat)  # 1.807 lr
    policy, rnd, inverse, optimizer = _built(clip=0.5)  # the policy network's ones have a norm far above 0.5
    before = {name: _values(m) for name, m in (("policy", policy), ("predictor", rnd.predictor), ("inverse", inverse))}
    for scale in (1.0, 10.0):
        optimizer.step_a2c(_like(policy, -scale), _like(rnd.predictor, -scale), _like(inverse, -scale))
    for delta in _moved(before["policy"], policy):  # the intrinsic value head included
        np.testing.assert_allclose(delta, 2 * LR, rtol=1e-3)
    for name, module in (("predictor", rnd.predictor), ("inverse", inverse)):
        for delta in _moved(before[name], module):
            np.testing.assert_allclose(delta, unclipped * LR, rtol=1e-3)
    assert unclipped == pytest.approx(1.807, abs=1e-3)


def test_a_checkpoint_of_the_optimizer_steps_on_exactly_as_the_original():
    policy, rnd, inverse, optimizer = _built()
    optimizer.step_a2c(_like(policy, 0.3), _like(rnd.predictor, -0.2), _like(inverse, 0.1))
    arrays, meta = optimizer.state()
    restored, fresh = _built()[3], _built()[3]
    for other in (restored, fresh):  # the same parameters; only ``restored`` gets the moments back
        for ours, theirs in zip(optimizer.adam.params, other.adam.params, strict=True):
            theirs[...] = ours
    restored.restore(arrays, meta)
    assert restored.adam.steps == [1, 1]
    for each in (optimizer, restored, fresh):
        each.step_a2c(_like(policy, -0.5), _like(rnd.predictor, 0.4), _like(inverse, 0.2))
    assert all((a == b).all() for a, b in zip(optimizer.adam.params, restored.adam.params, strict=True))
    assert not all(np.allclose(a, b) for a, b in zip(optimizer.adam.params, fresh.adam.params, strict=True))


def test_the_shared_ablations_steps_have_an_adam_of_their_own_over_the_first_group():
    policy, _, _, optimizer = _built()
    shared = SharedSubgoalSteps(optimizer, learning_rate=0.003, max_grad_norm=1.0)
    assert shared.adam.params[0] is optimizer.adam.params[0] and len(shared.adam.params) == 1
    main_before = optimizer.adam.params[0].copy()
    v_int_before = _values(policy.v_int)
    shared.step_sil(_like(policy, -1.0))
    np.testing.assert_allclose(optimizer.adam.params[0] - main_before, 0.003, rtol=1e-3)  # its own rate
    assert all((delta == 0).all() for delta in _moved(v_int_before, policy.v_int))
    assert optimizer.adam.steps == [0, 0] and not optimizer.adam.m[0].any()  # the policy's Adam is untouched
    arrays, meta = shared.state()
    assert meta == {"steps": [1]} and set(arrays) == {"m0", "v0"}
    again = SharedSubgoalSteps(optimizer, learning_rate=0.003, max_grad_norm=1.0)
    again.restore(arrays, meta)
    assert again.adam.steps == [1] and (again.adam.v[0] == shared.adam.v[0]).all()


def test_restore_adam_refuses_another_layout():
    optimizer = _built()[3]
    arrays, meta = adam_state(optimizer.adam)
    assert meta == {"steps": [0, 0]} and sorted(arrays) == ["m0", "m1", "v0", "v1"]
    small = _built(hidden=4)[3]
    with pytest.raises(ValueError, match="another optimizer layout"):
        restore_adam(small.adam, arrays, meta)
