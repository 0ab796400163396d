"""The Minigrid import (the ``minigrid`` extra, installed with the test extras) on known layouts."""

import numpy as np
import pytest

from steerable.cli import main
from steerable.maps.grid_map import GridMap
from tests.helpers import connected

minigrid = pytest.importorskip("minigrid", reason="the minigrid extra")


def test_minigrid_empty_room_imports_as_its_floor():
    from steerable.maps.minigrid_import import from_minigrid

    grid_map = from_minigrid("MiniGrid-Empty-5x5-v0", 0)
    assert grid_map.to_rows() == ["S..", "...", "..G"]  # the outer wall cropped away


def test_minigrid_four_rooms_keeps_its_walls_and_doorways():
    from steerable.maps.minigrid_import import from_minigrid

    grid_map = from_minigrid("MiniGrid-FourRooms-v0", 0)
    assert (grid_map.width, grid_map.height) == (17, 17)
    walls = grid_map.wall_mask
    # one wall down the middle column and one across, each with a doorway in each half
    assert walls[:, 8].sum() == 15 and walls[8].sum() >= 14
    assert connected(grid_map) and grid_map.start is not None and grid_map.target is not None


def test_minigrid_multiroom_walls_the_cells_outside_its_rooms():
    from steerable.maps.minigrid_import import from_minigrid

    grid_map = from_minigrid("MiniGrid-MultiRoom-N6-v0", 3)
    walls = grid_map.wall_mask
    assert connected(grid_map)
    # cropped to the free cells: every edge row and column holds one
    assert not walls[0].all() and not walls[-1].all() and not walls[:, 0].all() and not walls[:, -1].all()
    assert walls.mean() > 0.3  # what lies outside the rooms is wall, not floor
    assert np.array_equal(walls, from_minigrid("MiniGrid-MultiRoom-N6-v0", 3).wall_mask)


def test_from_minigrid_cli_and_an_unknown_env(tmp_path, capsys):
    out = tmp_path / "fr.txt"
    assert main(["maps", "from-minigrid", "MiniGrid-FourRooms-v0", "--seed", "2", "--out", str(out)]) == 0
    assert GridMap.from_file(out).width == 17
    assert main(["maps", "from-minigrid", "MiniGrid-Nope-v0", "--seed", "2", "--out", str(out)]) == 2
    assert "unknown Minigrid env" in capsys.readouterr().err
