"""Terrain in the page, as a person uses it (headless Debian chromium driven by Playwright): a terrain run's
ground drawn in its kinds' colours, a click on a wall answered on the page, a steer by its learned costs, and
with a world chosen the path's cost beside the optimum, whose path is drawn over the world's true costs; an
8-move run's optimum drawn with its diagonals, as the cost the panel calls optimal."""

import shutil

import numpy as np
import pytest

from steerable.envs.world import read_world
from steerable.evaluation.protocol import path_cost
from steerable.maps.grid_map import GridMap
from steerable.methods.registry import load_run
from steerable.planning.astar import astar_path
from tests.web.serving import CHROMIUM_FLAGS, serving
from tests.web.test_api_terrain import START, TARGET, _cells_moved, _true_cost

WALL = (5, 3)


@pytest.fixture
def browser(tmp_path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=shutil.which("chromium"), headless=True, args=CHROMIUM_FLAGS
        )
        yield context.new_page()
        context.close()


def _clicker(page, width, height):
    size = min(600 // width, 600 // height)
    canvas = page.locator("#map")

    def click(cell):
        canvas.click(position={"x": cell[0] * size + size // 2, "y": cell[1] * size + size // 2})

    return click, size


def _pixel(page, cell, size):
    """The canvas's colour [r, g, b] at the middle of ``cell``."""
    x, y = cell[0] * size + size // 2, cell[1] * size + size // 2
    return page.evaluate(f"Array.from($('map').getContext('2d').getImageData({x}, {y}, 1, 1).data).slice(0, 3)")


def test_a_terrain_run_in_colour_steered_and_measured_in_a_world(terrain_served, browser):
    runs, worlds = terrain_served
    run = load_run(runs / "t4")
    heavy = read_world(worlds / "heavy.json").cell_costs(run.terrain)
    with serving(runs, worlds_dir=worlds) as url:
        page = browser
        page.goto(url + "#run=t4")
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        # it learned effects: its default is the policy of least expected cost; A* over its costs beside it
        assert page.input_value("#controller") == "expected" and page.is_visible("#world-pick")
        page.select_option("#controller", "costs")
        assert page.eval_on_selector_all("#world option", "os => os.map((o) => o.value)") == ["", "heavy", "plain"]
        click, size = _clicker(page, 14, 8)
        colours = run.terrain.colours
        for cell in [(0, 0), START, (9, 1), (1, 4), (10, 4)]:  # ground, forest, water, rock, mud
            assert _pixel(page, cell, size) == colours[cell[1], cell[0]].tolist()
        assert len({tuple(colours[y, x]) for x, y in [(0, 0), START, (9, 1), (1, 4), (10, 4)]}) == 5

        click(WALL)  # a start on a wall is refused on the page, in words
        assert (
            page.is_visible("#error") and page.inner_text("#error") == "5,3 is a wall: place the start on free ground"
        )
        assert page.inner_text("#start-at") == "-"
        click(START)
        assert page.inner_text("#error") == ""
        page.check("input[name=mode][value=target]")
        click((6, 3))
        assert page.inner_text("#error") == "6,3 is a wall: place the target on free ground"
        assert page.inner_text("#target-at") == "-"
        click(TARGET)
        assert page.inner_text("#start-at") == "1,1" and page.inner_text("#target-at") == "4,2"

        page.fill("#speed", "60")
        page.click("#steer")  # no world: the path by its learned costs, and nothing to measure it by
        page.wait_for_selector("body[data-steered=done]", timeout=60_000)
        assert "choose a world" in page.inner_text("#result") and page.evaluate("state.optimal") is None
        learned_path = page.evaluate("state.path")

        page.select_option("#world", "heavy")
        page.click("#steer")
        page.wait_for_function("document.body.dataset.steered === 'done' && state.optimal !== null", timeout=60_000)
        text = page.inner_text("#result")
        drawn, optimal = page.evaluate("state.path"), page.evaluate("state.optimal")
        assert drawn == learned_path and _true_cost(drawn, heavy) == 80.0
        passable = np.isfinite(heavy)
        best = astar_path(passable, START, TARGET, moves=4, costs=np.where(passable, heavy, 1.0))
        assert _true_cost(optimal, heavy) == pytest.approx(best.cost) == 27.0
        assert optimal[0] == list(START) and optimal[-1] == list(TARGET)
        assert f"cost: 80.00 (optimal 27.00, ratio {80 / 27:.2f}), {len(drawn) - 1} steps" in text
        assert "world heavy" in text

        with_line = page.evaluate("$('map').toDataURL()")
        page.uncheck("#show-optimal")
        assert page.evaluate("$('map').toDataURL()") != with_line  # the optimum is drawn, and can be hidden
        page.check("#show-optimal")
        assert page.evaluate("$('map').toDataURL()") == with_line

        page.reload()  # the world travels in the link with the scenario
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert page.input_value("#world") == "heavy" and page.inner_text("#target-at") == "4,2"


def test_an_8_move_runs_optimum_is_drawn_with_its_diagonals(diagonal_maps_run, browser):
    with serving(diagonal_maps_run.parent) as url:
        page = browser
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        info = page.evaluate("state.info")
        assert info["moves"] == 8
        grid_map = GridMap.from_rows(info["map"])
        start, target = grid_map.free_cells[0], grid_map.free_cells[-1]
        click, _ = _clicker(page, info["width"], info["height"])
        click(start)
        page.check("input[name=mode][value=target]")
        click(target)
        page.fill("#speed", "60")
        page.click("#steer")
        page.wait_for_selector("body[data-steered=done]", timeout=60_000)
        optimal = [tuple(p) for p in page.evaluate("state.optimal")]
        text = page.inner_text("#result")
    best = astar_path(~grid_map.wall_mask, start, target, moves=8).cost
    assert 2 in _cells_moved(optimal) and path_cost(optimal) == pytest.approx(best)
    assert optimal[0] == start and optimal[-1] == target
    assert f"(optimal {best:.2f}," in text
