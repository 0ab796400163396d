"""Terrain maps: Moving AI letters, ASCII rows with marks, PNG images; worlds and their refusals; painting."""

import json

import numpy as np
import pytest
from PIL import Image

from steerable.envs.world import read_world, world_of
from steerable.errors import InputError
from steerable.maps.grid_map import GridMap
from steerable.maps.terrain import paint_terrain, read_cost_array, read_terrain, write_terrain

MOVINGAI = "type octile\nheight 3\nwidth 5\nmap\n.GSW@\nOT.WS\n..F..\n"


def test_a_movingai_map_reads_its_letters_as_kinds_and_ground_as_one(tmp_path):
    path = tmp_path / "m.map"
    path.write_text(MOVINGAI)
    terrain = read_terrain(path)
    assert terrain.labels == (".", "F", "S", "W")  # G is ground, as the format names it
    assert terrain.label_at((1, 0)) == "." and terrain.label_at((3, 0)) == "W"
    assert terrain.grid_map.wall_mask.tolist() == [
        [False, False, False, False, True],
        [True, True, False, False, False],
        [False] * 5,
    ]
    assert terrain.counts.tolist() == [7, 1, 2, 2]
    # without a world, the benchmark's rules stand: W is blocked, F no letter of it
    with pytest.raises(InputError, match="'F' at column 2 is not a map character"):
        GridMap.from_file(path)
    path.write_text(MOVINGAI.replace("F", "."))
    assert (3, 0) in GridMap.from_file(path).walls


def test_ascii_rows_keep_s_and_g_as_start_and_goal_on_ground(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("S.W#\n.MMG\n")
    terrain = read_terrain(path)
    assert terrain.grid_map.start == (0, 0) and terrain.grid_map.target == (3, 1)
    assert terrain.label_at((0, 0)) == "." and terrain.label_at((3, 1)) == "."
    assert terrain.labels == (".", "M", "W")
    assert (3, 0) in terrain.grid_map.walls


def test_in_a_world_that_names_s_and_g_they_are_kinds_of_ground(tmp_path):
    """Every letter a world names is a kind of ground: S swamp on ASCII rows (the start given apart), G a kind
    on a Moving AI map; without the world the marks and the benchmark's rules stand."""
    path = tmp_path / "a.txt"
    path.write_text("S.SS\n.SGW\n")
    with pytest.raises(InputError, match=r"at most one S \(the start\), found 4; in a world that names S"):
        read_terrain(path)
    terrain = read_terrain(path, kinds=("S", ".", "W"))
    assert terrain.labels == (".", "S", "W") and terrain.grid_map.start is None
    assert terrain.grid_map.target == (2, 1) and terrain.label_at((2, 1)) == "."  # G still the goal
    assert terrain.counts.tolist() == [3, 4, 1]
    both = read_terrain(path, kinds=("S", "G"))
    assert both.labels == (".", "G", "S", "W") and both.grid_map.target is None
    movingai = tmp_path / "m.map"
    movingai.write_text(MOVINGAI)
    assert read_terrain(movingai, kinds=("G",)).labels == (".", "F", "G", "S", "W")


def test_a_png_map_is_black_walls_and_a_kind_per_colour(tmp_path):
    pixels = np.zeros((2, 3, 3), dtype=np.uint8)
    pixels[0, 0] = (10, 200, 30)
    pixels[0, 1] = (10, 200, 30)
    pixels[1, 2] = (255, 255, 255)
    path = tmp_path / "p.png"
    Image.fromarray(pixels).save(path)
    terrain = read_terrain(path)
    assert terrain.labels == ("#0ac81e", "#ffffff")
    assert terrain.grid_map.wall_mask.sum() == 3
    assert terrain.label_at((2, 1)) == "#ffffff"
    assert terrain.colours[0, 0].tolist() == [10, 200, 30]


def test_a_broken_png_is_one_line(tmp_path):
    path = tmp_path / "bad.png"
    path.write_bytes(b"not a png")
    with pytest.raises(InputError, match="not a readable PNG"):
        read_terrain(path)


def test_a_world_gives_each_kind_its_cost_and_refuses_a_letter_it_lacks(tmp_path):
    path = tmp_path / "m.map"
    path.write_text(MOVINGAI)
    terrain = read_terrain(path)
    world = world_of(
        {"terrain": {".": {"cost": 1}, "S": {"cost": 0.5}, "W": {"cost": 6}, "F": {"cost": 2}}}, source="w"
    )
    costs = world.cell_costs(terrain)
    assert costs[0, 2] == 0.5 and costs[0, 3] == 6 and costs[2, 2] == 2 and np.isinf(costs[0, 4])
    lacking = world_of({"terrain": {".": {"cost": 1}, "S": {"cost": 3}, "W": {"cost": 6}}}, source="w.json")
    with pytest.raises(InputError, match=r"the letter 'F' \(first at \[2, 2\]\) is not a kind the world w.json"):
        lacking.cell_costs(terrain)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"terrain": {".": {"cost": 0}}}, "needs a cost above 0"),
        ({"terrain": {".": {"cost": True}}}, "needs a cost above 0"),
        ({"terrain": {"@": {"cost": 1}}}, "not one letter of ground"),
        ({"terrain": {".": {"cost": 1}}, "noise": 1.0}, "noise is a number"),
        ({"terrain": {".": {"cost": 1}}, "wind": 3}, "unknown key 'wind'"),
        ({"terrain": {".": {"cost": 1}}, "colours": {"#00ff00": "F"}}, "which terrain does not name"),
        ({"noise": 0.1}, "names its kinds' costs"),
    ],
)
def test_a_bad_world_is_one_line(data, message):
    with pytest.raises(InputError, match=message):
        world_of(data, source="w.json")


def test_colours_and_cost_grids(tmp_path):
    pixels = np.full((2, 2, 3), 200, dtype=np.uint8)
    pixels[0, 0] = (0, 0, 0)
    Image.fromarray(pixels).save(tmp_path / "p.png")
    terrain = read_terrain(tmp_path / "p.png")
    world = world_of({"terrain": {"F": {"cost": 2.5}}, "colours": {"#C8C8C8": "F"}}, source="w")
    assert world.cell_costs(terrain)[1, 1] == 2.5
    np.save(tmp_path / "c.npy", np.array([[9.0, 0.25], [3.0, 4.0]]))
    (tmp_path / "w.json").write_text(json.dumps({"costs": "c.npy", "noise": 0.1}))
    grid = read_world(tmp_path / "w.json").cell_costs(terrain)
    assert np.isinf(grid[0, 0]) and grid[0, 1] == 0.25 and grid[1, 0] == 3.0
    np.save(tmp_path / "c.npy", np.zeros((3, 3)))
    with pytest.raises(InputError, match="cost grid is 3 x 3"):
        read_world(tmp_path / "w.json").cell_costs(terrain)


def test_a_greyscale_png_of_weights_reads_as_costs_with_black_walls(tmp_path):
    Image.fromarray(np.array([[0, 1], [7, 255]], dtype=np.uint8)).save(tmp_path / "w.png")
    costs = read_cost_array(tmp_path / "w.png")
    assert np.isinf(costs[0, 0]) and costs[0, 1] == 1 and costs[1, 0] == 7 and costs[1, 1] == 255


def test_painting_is_seeded_keeps_walls_and_reads_back(tmp_path):
    grid_map = GridMap.from_rows(["." * 40] * 30 + ["#" * 40])
    letters = paint_terrain(grid_map, 3)
    assert np.array_equal(letters, paint_terrain(grid_map, 3))
    assert not np.array_equal(letters, paint_terrain(grid_map, 4))
    assert (letters[-1] == "@").all() and set(np.unique(letters[:-1])) == {".", "F", "R", "S", "W"}
    terrain = read_terrain(write_terrain(tmp_path / "t.map", letters))
    assert terrain.grid_map.same_layout(grid_map)
    shares = terrain.counts / terrain.counts.sum()
    assert shares[terrain.labels.index(".")] > 0.4 and 0.05 < shares[terrain.labels.index("W")] < 0.15
