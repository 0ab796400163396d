"""The move model as a table: the network's own answer on every map, packed one byte a cell, and steering a
train-maps run without torch."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from steerable.errors import InputError
from steerable.maps.generate import generate_map
from steerable.subgoals.maps_net import MapsSubgoalNet
from steerable.subgoals.move_table import NUM_PATTERNS, MoveTable, expected_shapes, unpack_moves


def noisy_net(num_moves: int, seed: int) -> MapsSubgoalNet:
    """A network whose logits are far from one sign, so the table's every bit is tested both ways."""
    torch.manual_seed(seed)
    net = MapsSubgoalNet(hidden=8, num_moves=num_moves)
    with torch.no_grad():
        for p in net.parameters():
            p.normal_(0.0, 1.0)
    return net


def maps(seed: int) -> list[np.ndarray]:
    """Walls of every shape the 3 x 3 patch meets: generated maps, random ones, one row, one column, one cell."""
    rng = np.random.default_rng(seed)
    shapes = [(1, 1), (1, 9), (9, 1), (2, 2), (3, 17), (40, 23)]
    walls = [rng.random(shape) < 0.35 for shape in shapes]
    return walls + [generate_map(kind, 19, 13, seed).wall_mask for kind in ("rooms", "maze", "obstacles")]


@pytest.mark.parametrize("num_moves", [4, 8])
@pytest.mark.parametrize("seed", [0, 1])
def test_the_table_answers_as_the_convolution_on_every_cell(num_moves, seed):
    net = noisy_net(num_moves, seed)
    table = net.move_table()
    assert table.opens.shape == (NUM_PATTERNS, num_moves)
    assert 0.05 < table.opens.mean() < 0.95  # both answers occur: the comparison below can fail
    for walls in maps(seed):
        with torch.no_grad():
            conv = (net.move_logits(torch.from_numpy(np.array(walls))[None]) > 0)[0].numpy()
        assert np.array_equal(table.believed(walls), conv), walls.shape
        assert np.array_equal(net.believed_moves(walls), conv)


def test_packed_is_one_byte_a_cell_bit_m_for_move_m():
    table = noisy_net(8, 3).move_table()
    walls = maps(3)[-1]
    packed = table.packed(walls)
    assert packed.dtype == np.uint8 and packed.shape == walls.shape
    assert np.array_equal(unpack_moves(packed, 8), table.believed(walls))


def test_weights_that_miss_a_layer_are_refused():
    weights = {k: v.detach().numpy() for k, v in noisy_net(4, 0).state_dict().items()}
    assert {k: v.shape for k, v in weights.items()} == expected_shapes(8, 4)
    del weights["model.4.bias"]
    with pytest.raises(InputError, match=r"model\.4\.bias"):
        MoveTable.of_weights(weights)


def test_steering_a_real_map_with_a_maps_run_imports_no_torch(tmp_path):
    """`evaluate RUN --scen` with a train-maps run reads the move model's weights as numpy arrays and plans
    with compiled A*: torch (1.3 s of start-up here) is never imported."""
    from steerable.agent.inverse import CrossMapInverseLearner
    from steerable.methods.maps.config import MapsConfig
    from steerable.methods.maps.run import MapsRun
    from steerable.methods.maps.train import TrainMapsResult
    from steerable.methods.registry import save_run

    config = MapsConfig(hidden=8)
    net = noisy_net(4, 0)
    result = TrainMapsResult(config, net, CrossMapInverseLearner(config.inverse_hidden).net, [], {})
    run = save_run(MapsRun.of_result(result), tmp_path / "run")
    rows = [".........", ".@@@.@@@.", ".........", ".@.@.@.@.", "........."]
    (tmp_path / "m.map").write_text("type octile\nheight 5\nwidth 9\nmap\n" + "\n".join(rows) + "\n")
    (tmp_path / "m.map.scen").write_text("version 1\n0\tm.map\t9\t5\t0\t0\t8\t4\t10.0\n")
    script = (
        "import sys; from steerable.cli import main; "
        f"code = main(['evaluate', {str(run)!r}, '--scen', {str(tmp_path / 'm.map.scen')!r}]); "
        "print('torch' in sys.modules); sys.exit(code)"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "False"
    assert "line-2" in done.stdout  # the query was steered and its row printed


def test_a_table_alone_steers_with_a_star_and_is_refused_value_iteration():
    from steerable.evaluation.controllers import MapController

    grid_map = generate_map("rooms", 9, 9, 0)
    net = noisy_net(4, 0)
    by_table, by_net = MapController(net.move_table(), grid_map), MapController(net, grid_map)
    assert np.array_equal(by_table.model, by_net.model) and by_table.num_moves == 4
    with pytest.raises(InputError, match="value_iteration"):
        MapController(net.move_table(), grid_map, planner="value_iteration")
