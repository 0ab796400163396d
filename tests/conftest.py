"""Fixtures that tests across the folders share: the command line run in-process and its one-line refusals, map
files, small trained runs, and an inverse module taught the moves of a small map. Helpers that tests import
are in `tests/helpers.py`.

The trained runs are session-wide: each is trained once for every test that reads it. A test that damages a
run copies it first (none writes into these).
"""

import numpy as np
import pytest

from steerable.cli import main
from steerable.maps.generate import generate_map
from steerable.maps.grid_map import GridMap
from tests.helpers import all_moves


@pytest.fixture()
def cli(capsys):
    """``steerable ARGV...`` in-process: ``cli(*argv)`` gives ``(exit status, stdout, stderr)``; paths and
    numbers among the arguments are passed as strings."""

    def run(*argv):
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err

    return run


@pytest.fixture()
def cli_exit_2(cli):
    """``cli_exit_2(argv, fragment)``: the command exits 2 with nothing on stdout and one line on stderr, no
    traceback, holding ``fragment``; gives that line."""

    def refused(argv, fragment):
        code, out, err = cli(*argv)
        assert code == 2 and out == "", err
        assert err.count("\n") == 1 and "Traceback" not in err and fragment in err, err
        return err

    return refused


@pytest.fixture()
def map_file(tmp_path):
    """``map_file(grid_map_or_rows, name="map.txt")``: the map written as an ASCII map file under ``tmp_path``."""

    def write(grid_map: GridMap | list[str], name: str = "map.txt"):
        rows = grid_map.to_rows() if isinstance(grid_map, GridMap) else grid_map
        path = tmp_path / name
        path.write_text("\n".join(rows) + "\n")
        return path

    return write


@pytest.fixture(scope="session")
def small_grid_run(tmp_path_factory):
    """``steerable train grid --episodes 150 --seed 3``: the run directory ``small``, alone in its folder."""
    run = tmp_path_factory.mktemp("grid-runs") / "small"
    assert main(["train", "grid", "--out", str(run), "--episodes", "150", "--seed", "3"]) == 0
    return run


@pytest.fixture(scope="session")
def small_maps_run(tmp_path_factory):
    """``steerable train maps --episodes 300 --seed 0``: the run directory ``maps``, alone in its folder."""
    run = tmp_path_factory.mktemp("maps-runs") / "maps"
    assert main(["train", "maps", "--out", str(run), "--episodes", "300", "--seed", "0"]) == 0
    return run


@pytest.fixture(scope="module")
def cross_map_inverse():
    """A `CrossMapInverseLearner` (seeded) taught every real move of a 9 x 9 rooms map by 4 x 20 updates:
    ``(grid_map, moves, learner)``. Tests only read it; one that learns on builds its own."""
    import torch  # here, so that tests without it do not load torch

    from steerable.agent.inverse import CrossMapInverseLearner

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a network this small runs faster on one thread than on a busy machine's many
    try:
        torch.manual_seed(0)
        grid_map = generate_map("rooms", 9, 9, 0)
        moves = all_moves(grid_map)
        learner = CrossMapInverseLearner(hidden=32)
        rng = np.random.default_rng(0)
        for _ in range(4):
            learner.learn(moves, rng, updates=20)
    finally:
        torch.set_num_threads(threads)
    return grid_map, moves, learner
