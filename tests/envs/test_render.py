"""Pictures of a grid: the RGB array's size, colours and grid lines, and the ANSI frame's letters, worked by
hand on a 3 x 2 map; and the grid env's ``render()`` draws them."""

import numpy as np

from steerable.envs.grid import GridEnv
from steerable.envs.render import CELL_PX, COLOURS, render_ansi, render_rgb
from steerable.maps.grid_map import GridMap

# (1, 0) is a wall; S and G marks are not drawn by themselves.
SMALL = GridMap.from_rows(["S#.", "..G"])


def _cell(img, x, y, px):
    """The colour inside cell (x, y), away from its grid lines."""
    return tuple(int(v) for v in img[y * px + px // 2, x * px + px // 2])


def test_rgb_is_cell_px_a_cell_with_walls_goal_and_agent_painted():
    img = render_rgb(SMALL, (0, 1), goal=(2, 1), cell_px=4)
    assert img.shape == (2 * 4, 3 * 4, 3) and img.dtype == np.uint8
    assert _cell(img, 1, 0, 4) == COLOURS["#"]
    assert _cell(img, 0, 1, 4) == COLOURS["agent"] and _cell(img, 2, 1, 4) == COLOURS["goal"]
    for free in ((0, 0), (2, 0), (1, 1)):  # the start S is a free cell like any other
        assert _cell(img, *free, 4) == COLOURS["."]
    # every cell is filled but for a one-pixel grid line on its top and left: 3 x 3 = 9 pixels of 16 its own
    inside = img[1:4, 5:8].reshape(-1, 3)  # the wall cell (1, 0) less its lines
    assert (inside == COLOURS["#"]).all() and len(inside) == 9


def test_grid_lines_run_every_cell_px_from_the_top_left():
    img = render_rgb(SMALL, (0, 0), cell_px=5)
    grid = np.array(COLOURS["grid"], np.uint8)
    for line in (0, 5):
        assert (img[line, :] == grid).all()
    for line in (0, 5, 10):
        assert (img[:, line] == grid).all()
    assert not (img[4, 1:5] == grid).all(1).any()  # the last row of a cell is the cell's own colour


def test_the_agent_is_drawn_over_the_goal_and_the_goal_over_extra_cells():
    img = render_rgb(SMALL, (2, 0), goal=(2, 0), extra={"key": [(2, 1), (0, 1)], "door": [(0, 1)]}, cell_px=4)
    assert _cell(img, 2, 0, 4) == COLOURS["agent"]
    assert _cell(img, 2, 1, 4) == COLOURS["key"] and _cell(img, 0, 1, 4) == COLOURS["door"]  # painted in order
    assert render_rgb(SMALL, (0, 0)).shape == (2 * CELL_PX, 3 * CELL_PX, 3)


def test_ansi_frame_letters():
    assert render_ansi(SMALL, (0, 1), goal=(2, 1)) == ".#.\nA.G\n"
    assert render_ansi(SMALL, (0, 0)) == "A#.\n...\n"  # no goal given: none drawn, nor the map's own marks
    assert render_ansi(SMALL, (2, 1), goal=(2, 1), marks={(2, 0): "K", (1, 1): "D"}) == ".#K\n.DA\n"


def test_the_grid_env_renders_its_agent_and_target():
    ansi = GridEnv(grid_map=SMALL, render_mode="ansi")
    ansi.reset(seed=0)
    assert ansi.render() == "A#.\n..G\n"  # at the start S, the target G
    rgb = GridEnv(grid_map=SMALL, render_mode="rgb_array")
    rgb.reset(seed=0)
    rgb.step(1)  # down, to (0, 1)
    frame = rgb.render()
    assert frame.shape == (2 * CELL_PX, 3 * CELL_PX, 3)
    assert _cell(frame, 0, 1, CELL_PX) == COLOURS["agent"] and _cell(frame, 2, 1, CELL_PX) == COLOURS["goal"]
    assert _cell(frame, 0, 0, CELL_PX) == COLOURS["."]
