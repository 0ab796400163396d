"""The update benchmark compares like with like: every implementation moves the network the same way."""

import numpy as np
import pytest
import torch

from steerable.bench.update import build_update, make_batches, update_costs
from steerable.config import TrainConfig


def _params(net):
    return [p.detach().numpy().copy() for p in net.parameters()]


@pytest.mark.parametrize("name", ["torch_eager", "torch_func"])
def test_torch_updates_equal_the_numpy_one(name):
    config = TrainConfig(hidden=16, sil_batch=64)
    data = make_batches(config, np.random.default_rng(1))
    ours, theirs = build_update("numpy", config, data), build_update(name, config, data)
    before = _params(ours.net)
    for a, b in zip(before, _params(theirs.net), strict=True):
        np.testing.assert_array_equal(a, b)  # the same initial weights
    for _ in range(3):
        ours.run()
        theirs.run()
    moved = False
    for a, b, c in zip(_params(ours.net), _params(theirs.net), before, strict=True):
        np.testing.assert_allclose(a, b, atol=2e-6, rtol=1e-4)
        moved |= not np.allclose(a, c)
    assert moved


def test_update_costs_reports_each_implementation_and_projects_the_loop():
    config = TrainConfig(hidden=16, sil_batch=64)
    torch_threads = torch.get_num_threads()
    out = update_costs(
        config, seconds=0.05, rounds=1, loop={"policy_seconds": 10.0, "updates": 100}, names=("numpy", "torch_eager")
    )
    torch.set_num_threads(torch_threads)
    numpy_entry, eager = out["implementations"]["numpy"], out["implementations"]["torch_eager"]
    assert numpy_entry["over_numpy"] == 1.0 and numpy_entry["projected_loop_seconds"] == 10.0
    expected = 10.0 + 100 * (eager["seconds_per_update"] - numpy_entry["seconds_per_update"])
    assert eager["projected_loop_seconds"] == pytest.approx(expected)
