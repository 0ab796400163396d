"""A train-maps run in the page: generate a maze the run never saw, paint a wall into it, place a start, a
sub-goal and a target, steer; the path the page draws is the one `steerable steer --map` prints for the same
painted map, and it is as short as BFS's."""

import re
import shutil

import pytest

from steerable.cli import main
from steerable.evaluation.drawing import path_ascii
from steerable.evaluation.scenarios import Scenario
from steerable.maps.generate import generate_map
from steerable.maps.grid_map import GridMap
from tests.web.serving import CHROMIUM_FLAGS, serving

SIZE, SEED = 15, 4


@pytest.fixture(scope="module")
def served(small_maps_run):
    with serving(small_maps_run.parent) as url:
        yield small_maps_run, url


def test_generate_paint_steer_on_a_map_the_run_never_saw(served, tmp_path, capsys, map_file):
    from playwright.sync_api import sync_playwright

    run_dir, url = served
    maze = generate_map("maze", SIZE, SIZE, SEED, loops=0.3)
    free = maze.free_cells
    start, via, target = free[0], free[len(free) // 2], free[-1]
    painted = next(c for c in free[1:] if c not in (via, target) and c[0] % 2 != c[1] % 2)  # a corridor cell
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=shutil.which("chromium"), headless=True, args=CHROMIUM_FLAGS
        )
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert page.is_visible("#map-tools") and not page.is_visible("#controller option[value=policy]")
        page.select_option("#gen-kind", "maze")
        page.fill("#gen-size", str(SIZE))
        page.fill("#gen-seed", str(SEED))
        page.fill("#gen-loops", "0.3")
        page.click("#generate")
        page.wait_for_function(f"state.info.width === {SIZE}")
        assert page.evaluate("state.info.map") == maze.to_rows()
        size = 600 // SIZE
        canvas = page.locator("#map")

        def click(cell):
            canvas.click(position={"x": cell[0] * size + size // 2, "y": cell[1] * size + size // 2})

        page.check("input[name=mode][value=wall]")
        click(painted)
        rows = page.evaluate("state.info.map")
        assert rows[painted[1]][painted[0]] == "#"
        page.check("input[name=mode][value=start]")
        click(start)
        click(via)
        page.check("input[name=mode][value=target]")
        click(target)
        page.fill("#speed", "60")
        page.click("#steer")
        page.wait_for_selector("body[data-steered=done]", timeout=60_000)
        drawn = [tuple(p) for p in page.evaluate("state.path")]
        text = page.inner_text("#result")
        context.close()

    painted_file = map_file(rows, "painted.txt")
    grid_map = GridMap.from_file(painted_file)
    capsys.readouterr()
    argv = ["steer", str(run_dir), "--map", str(painted_file), "--start", "{},{}".format(*start)]
    argv += ["--via", "{},{}".format(*via), "--target", "{},{}".format(*target)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert path_ascii(grid_map, Scenario("steer", start, (via,), target), drawn) in printed
    steps, optimal = map(int, re.search(r"steps (\d+), optimal steps (\d+)", printed).groups())
    assert text.splitlines()[0] == "success" and steps == optimal == len(drawn) - 1
    assert f"steps: {steps} (optimal {optimal}," in text


def test_a_run_for_one_map_shows_no_map_tools(small_grid_run, tmp_path):
    """The wall brush and the generator belong to train-maps runs alone."""
    from playwright.sync_api import sync_playwright

    with serving(small_grid_run.parent) as url, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=shutil.which("chromium"), headless=True, args=CHROMIUM_FLAGS
        )
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert not page.is_visible("#wall-mode") and not page.is_visible("#map-tools")
        assert page.is_visible("input[name=mode][value=start]")
        page.goto(url + "#start=0,-1&via=1.5,2;4,4&target=3,3")  # a hand-edited link: bad cells are dropped
        page.reload()
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert page.inner_text("#start-at") == "-" and page.inner_text("#target-at") == "3,3"
        assert page.locator("#subgoals li").count() == 1
        context.close()
