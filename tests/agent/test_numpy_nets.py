"""The numpy updates against torch: every gradient against autograd, Adam and clipping against torch's."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F  # noqa: N812

from steerable.agent.a2c import policy_gradient_grads
from steerable.agent.networks import RND, ActorCritic, InverseModule, SubgoalNet, mlp
from steerable.agent.numpy_nets import (
    Adam,
    NumpyActorCritic,
    NumpyInverse,
    NumpyMLP,
    clip_by_global_norm,
    distinct_rows,
    log_softmax,
    sum_rows,
)
from steerable.agent.sil import sil_grads, sil_loss

RNG = np.random.default_rng(0)


def _grads(params):
    return [p.grad.numpy().copy() if p.grad is not None else np.zeros(tuple(p.shape), np.float32) for p in params]


def _close(a, b, tol=1e-5):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x, y, atol=tol, rtol=1e-4)


@pytest.mark.parametrize("activation", [torch.nn.Tanh, torch.nn.ReLU, torch.nn.LeakyReLU])
def test_mlp_forward_and_backward_match_autograd(activation):
    torch.manual_seed(1)
    net = mlp([3, 8, 8, 2], activation=activation)
    x = RNG.standard_normal((5, 3)).astype(np.float32)
    g_out = RNG.standard_normal((5, 2)).astype(np.float32)
    xt = torch.from_numpy(x).requires_grad_(True)
    out = net(xt)
    (out * torch.from_numpy(g_out)).sum().backward()
    view = NumpyMLP(net)
    y, cache = view.forward(x)
    np.testing.assert_allclose(y, out.detach().numpy(), atol=1e-6)
    grads, g_in = view.backward(cache, g_out, need_input=True)
    _close(grads, _grads(net.parameters()))
    np.testing.assert_allclose(g_in, xt.grad.numpy(), atol=1e-5)


def test_a2c_gradients_match_autograd():
    torch.manual_seed(2)
    net = ActorCritic(2, 16)
    x = RNG.random((9, 2)).astype(np.float32)
    actions = RNG.integers(4, size=9)
    adv = RNG.standard_normal(9).astype(np.float32)
    ret_e, ret_i = RNG.random(9).astype(np.float32), RNG.random(9).astype(np.float32)
    logits, v_e, v_i = net(torch.from_numpy(x))
    log_probs = F.log_softmax(logits, -1)
    entropy = -(log_probs.exp() * log_probs).sum(-1).mean()
    pg = -(log_probs.gather(-1, torch.from_numpy(actions)[:, None]).squeeze(-1) * torch.from_numpy(adv)).mean()
    value = 0.5 * (torch.from_numpy(ret_e) - v_e).pow(2).mean() + 0.5 * (torch.from_numpy(ret_i) - v_i).pow(2).mean()
    (pg + 0.5 * value - 0.01 * entropy).backward()
    actor = NumpyActorCritic(net)
    lo, ve, vi, caches = actor.forward(x)
    g_lo, pg_np, ent_np = policy_gradient_grads(lo, actions, adv, ent_coef=0.01)
    assert abs(pg_np - float(pg.detach())) < 1e-6 and abs(ent_np - float(entropy.detach())) < 1e-6
    grads = actor.backward(caches, g_lo, -0.5 * (ret_e - ve) / 9, -0.5 * (ret_i - vi) / 9)
    params = [*net.trunk.parameters(), *net.pi.parameters(), *net.v_ext.parameters(), *net.v_int.parameters()]
    _close(grads, _grads(params))


@pytest.mark.parametrize("max_advantage", [None, 0.3])
def test_sil_gradients_match_autograd(max_advantage):
    torch.manual_seed(3)
    net = SubgoalNet(6, 16)
    x = RNG.standard_normal((11, 6)).astype(np.float32)
    actions, returns = RNG.integers(4, size=11), RNG.random(11).astype(np.float32)
    weights = RNG.random(11).astype(np.float32)
    logits, values = net(torch.from_numpy(x))
    loss = sil_loss(
        logits,
        values,
        torch.from_numpy(actions),
        torch.from_numpy(returns),
        value_coef=0.5,
        weights=torch.from_numpy(weights),
        max_advantage=max_advantage,
    )
    loss.total.backward()
    pi, v = NumpyMLP(net.pi), NumpyMLP(net.v)
    lo, pi_cache = pi.forward(x)
    va, v_cache = v.forward(x)
    g_lo, g_v, clipped, policy, value = sil_grads(
        lo, va[:, 0], actions, returns, value_coef=0.5, weights=weights, max_advantage=max_advantage
    )
    assert abs(policy - float(loss.policy.detach())) < 1e-6 and abs(value - float(loss.value.detach())) < 1e-6
    np.testing.assert_allclose(clipped, loss.clipped_advantages.numpy(), atol=1e-6)
    grads = pi.backward(pi_cache, g_lo)[0] + v.backward(v_cache, g_v[:, None])[0]
    _close(grads, _grads([*net.pi.parameters(), *net.v.parameters()]))


def test_inverse_and_rnd_gradients_match_autograd():
    torch.manual_seed(4)
    inverse = InverseModule(2, 16, diff_scale=7.0)
    s, s2 = RNG.random((6, 2)).astype(np.float32), RNG.random((6, 2)).astype(np.float32)
    actions = RNG.integers(4, size=6)
    F.cross_entropy(inverse(torch.from_numpy(s), torch.from_numpy(s2)), torch.from_numpy(actions)).backward()
    view = NumpyMLP(inverse.net)
    logits, cache = view.forward(np.concatenate([s, (s2 - s) * 7.0], 1))
    probs = np.exp(log_softmax(logits))
    probs[np.arange(6), actions] -= 1
    _close(view.backward(cache, probs / 6)[0], _grads(inverse.parameters()))
    rnd = RND(2, 16, 8)
    x = RNG.standard_normal((5, 2)).astype(np.float32)
    rnd(torch.from_numpy(x)).mean().backward()
    predictor, target = NumpyMLP(rnd.predictor), NumpyMLP(rnd.target)
    xn = np.clip((x - rnd.obs_rms.mean.numpy()) / np.sqrt(rnd.obs_rms.var.numpy() + 1e-8), -5, 5).astype(np.float32)
    pred, cache = predictor.forward(xn)
    error = pred - target.forward(xn)[0]
    _close(predictor.backward(cache, 2 * error / error.size)[0], _grads(rnd.predictor.parameters()))


def test_adam_and_clipping_match_torch():
    torch.manual_seed(5)
    net, twin = mlp([3, 4, 2]), mlp([3, 4, 2])
    twin.load_state_dict(net.state_dict())
    torch_adam = torch.optim.Adam(net.parameters(), lr=0.01, eps=1e-5)
    ours = Adam([p.data.numpy() for p in twin.parameters()], lr=0.01, eps=1e-5)
    for _ in range(3):
        x = torch.randn(4, 3)
        for model in (net, twin):
            model.zero_grad()
            (model(x) ** 2).sum().backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 0.5)
        torch_adam.step()
        clipped = clip_by_global_norm([p.grad.numpy().copy() for p in twin.parameters()], 0.5)
        _close(clipped, [p.grad.numpy() for p in net.parameters()], tol=1e-6)
        ours.step(clipped)
    for a, b in zip(net.parameters(), twin.parameters(), strict=True):
        np.testing.assert_allclose(a.detach().numpy(), b.detach().numpy(), atol=1e-6)
    before = [p.detach().numpy().copy() for p in twin.parameters()]
    ours.step([None] * len(before))  # no gradient: untouched, as torch skips grad-less parameters
    _close([p.detach().numpy() for p in twin.parameters()], before, tol=0)


def test_gradients_per_distinct_state_equal_the_per_sample_ones():
    """A batch that repeats states, run once per distinct state with gradients summed by state
    (`distinct_rows`, `sum_rows`), gives the per-sample gradients, losses and priorities."""
    torch.manual_seed(6)
    actor = NumpyActorCritic(ActorCritic(4, 16))
    table = RNG.random((30, 4)).astype(np.float32)
    states = RNG.integers(30, size=200)
    actions, advantages = RNG.integers(4, size=200), RNG.standard_normal(200).astype(np.float32)
    returns, weights = RNG.random(200).astype(np.float32), RNG.random(200).astype(np.float32)
    rows = distinct_rows(states, 30)
    assert rows.states.tolist() == sorted(set(states.tolist()))
    assert (rows.states[rows.index] == states).all()
    lo, ve, _, cache = actor.forward(table[states])
    lo_rows, ve_rows, _, cache_rows = actor.forward(table[rows.states])
    g_lo, pg, ent = policy_gradient_grads(lo, actions, advantages, ent_coef=0.01)
    g_rows, pg_rows, ent_rows = policy_gradient_grads(lo_rows, actions, advantages, ent_coef=0.01, index=rows.index)
    assert abs(pg - pg_rows) < 1e-6 and abs(ent - ent_rows) < 1e-6
    g_v = -0.5 * (returns - ve) / 200
    g_v_rows = sum_rows(rows.index, -0.5 * (returns - ve_rows[rows.index]) / 200, len(rows.states))
    _close(actor.backward(cache, g_lo, g_v, None), actor.backward(cache_rows, g_rows, g_v_rows, None), tol=1e-6)
    sil = sil_grads(lo, ve, actions, returns, value_coef=0.1, weights=weights, max_advantage=0.5)
    sil_rows = sil_grads(
        lo_rows, ve_rows, actions, returns, value_coef=0.1, weights=weights, max_advantage=0.5, index=rows.index
    )
    np.testing.assert_allclose(sil[2], sil_rows[2], atol=1e-6)  # the new priorities, per sample
    assert abs(sil[3] - sil_rows[3]) < 1e-6 and abs(sil[4] - sil_rows[4]) < 1e-6
    _close(
        actor.backward(cache, sil[0], sil[1], None),
        actor.backward(cache_rows, sil_rows[0], sil_rows[1], None),
        tol=1e-6,
    )


def test_gradients_without_losses_are_the_same():
    """The loops skip the loss scalars on updates they do not log; the gradients must not change."""
    logits, values = RNG.standard_normal((20, 4)).astype(np.float32), RNG.standard_normal(20).astype(np.float32)
    index = RNG.integers(20, size=64)
    actions, advantages = RNG.integers(4, size=64), RNG.standard_normal(64).astype(np.float32)
    returns, weights = RNG.random(64).astype(np.float32), RNG.random(64).astype(np.float32)
    with_pg = policy_gradient_grads(logits, actions, advantages, ent_coef=0.01, index=index)
    without_pg = policy_gradient_grads(logits, actions, advantages, ent_coef=0.01, index=index, losses=False)
    np.testing.assert_array_equal(with_pg[0], without_pg[0])
    assert np.isfinite(with_pg[1:]).all() and np.isnan(without_pg[1:]).all()
    kwargs = {"value_coef": 0.1, "weights": weights, "max_advantage": 0.5, "index": index}
    with_sil = sil_grads(logits, values, actions, returns, **kwargs)
    without_sil = sil_grads(logits, values, actions, returns, losses=False, **kwargs)
    for a, b in zip(with_sil[:3], without_sil[:3], strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.isfinite(with_sil[3:]).all() and np.isnan(without_sil[3:]).all()


@pytest.mark.parametrize("pair", [False, True])
def test_inverse_cross_entropy_on_distinct_moves_matches_autograd(pair):
    """Repeated moves run once, weighted by their count: the same gradient and loss as every row through torch
    (on the offset inputs and on the paper's pair)."""
    torch.manual_seed(7)
    cell_xy = RNG.random((9, 2)).astype(np.float32)
    inverse = InverseModule(2, 16, diff_scale=4.0, pair=pair)
    rows = np.column_stack([RNG.integers(9, size=(40, 2)), RNG.integers(4, size=40)])
    rows = np.concatenate([rows, rows[:25]])  # repeats, as a batch drawn from the move buffer has
    xy = torch.from_numpy(cell_xy)
    loss = F.cross_entropy(inverse(xy[rows[:, 0]], xy[rows[:, 1]]), torch.from_numpy(rows[:, 2]))
    loss.backward()
    grads, value = NumpyInverse(inverse, cell_xy).cross_entropy_grads(rows)
    assert abs(value - loss.item()) < 1e-5
    _close(grads, _grads(inverse.net.parameters()))
    assert np.isnan(NumpyInverse(inverse, cell_xy).cross_entropy_grads(rows, loss=False)[1])
