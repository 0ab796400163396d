"""The map generators' guarantees: sizes, connectivity, loops or none, the same map for the same seed; and the
Minigrid import on known layouts."""

import pytest

from steerable.cli import main
from steerable.errors import InputError
from steerable.maps.generate import FAMILIES, KINDS, MAX_SIDE, MIN_SIDE, family_map, generate_map, parse_size
from steerable.maps.grid_map import MOVES, GridMap
from tests.helpers import connected


def _edges(grid_map: GridMap) -> int:
    free = set(grid_map.free_cells)
    return sum((x + dx, y + dy) in free for x, y in free for dx, dy in MOVES[1::2])  # down and right: once each


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [(7, 7), (12, 9), (32, 32), (31, 8), (MIN_SIDE, MAX_SIDE)])
def test_every_kind_and_size_is_connected_and_sized(kind, size):
    for seed in range(3):
        grid_map = generate_map(kind, *size, seed)
        assert (grid_map.width, grid_map.height) == size
        assert len(grid_map.free_cells) >= 0.3 * size[0] * size[1]
        assert connected(grid_map), (kind, size, seed)


@pytest.mark.parametrize("family", FAMILIES)
def test_the_same_seed_gives_the_same_map_and_another_seed_another(family):
    assert family_map(family, 16, 16, 5) == family_map(family, 16, 16, 5)
    assert len({family_map(family, 16, 16, s).walls for s in range(6)}) == 6
    assert family_map(family, 16, 16, 5, stream="train") != family_map(family, 16, 16, 5, stream="heldout")


@pytest.mark.parametrize("size", [(7, 7), (15, 15), (16, 11), (32, 32)])
def test_a_maze_without_loops_is_a_tree_and_loops_add_cycles(size):
    for seed in range(3):
        tree = generate_map("maze", *size, seed)
        assert _edges(tree) == len(tree.free_cells) - 1  # connected with one fewer edge than cells: no loop
        loopy = generate_map("maze", *size, seed, loops=0.3)
        assert _edges(loopy) > len(loopy.free_cells) - 1


def test_rooms_are_joined_by_doorways():
    grid_map = generate_map("rooms", 24, 24, 1)
    assert grid_map.walls and connected(grid_map)
    # walls run in straight lines: most wall cells have a wall neighbour in line on both sides or at an end
    walls = grid_map.wall_mask
    assert walls.sum(0).max() >= 10 or walls.sum(1).max() >= 10


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: generate_map("rooms", 6, 10, 0), "7 to 32"),
        (lambda: generate_map("maze", 10, 33, 0), "7 to 32"),
        (lambda: generate_map("caves", 10, 10, 0), "unknown map kind"),
        (lambda: generate_map("rooms", 10, 10, 0, loops=0.2), "mazes only"),
        (lambda: parse_size("12y4"), "W or WxH"),
    ],
)
def test_bad_requests_are_refused_in_one_line(call, message):
    with pytest.raises(InputError, match=message):
        call()


def test_parse_size():
    assert parse_size("12") == (12, 12) and parse_size("20x9") == (20, 9)


def test_maps_generate_writes_a_map_file_that_reads_back(tmp_path, capsys):
    out = tmp_path / "m.txt"
    assert main(["maps", "generate", "--kind", "maze", "--size", "15x9", "--seed", "4", "--out", str(out)]) == 0
    assert GridMap.from_file(out) == generate_map("maze", 15, 9, 4)
    assert main(["maps", "generate", "--kind", "maze", "--size", "40", "--seed", "4", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "7 to 32" in err


def test_a_missing_minigrid_extra_is_one_line(monkeypatch, tmp_path, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "minigrid" else real(name, *a))
    assert main(["maps", "from-minigrid", "MiniGrid-FourRooms-v0", "--seed", "0", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and ".[minigrid]" in err
