"""The page as a person uses it: headless Chromium (Debian's `chromium`) driven by Playwright clicks a start, two
sub-goals and a target, presses Steer, waits for the animation, and reads what it drew and what it says; both
equal `steerable steer` for the same scenario."""

import os
import re
import shutil

import pytest

from steerable.cli import main
from steerable.evaluation.drawing import path_ascii
from steerable.evaluation.scenarios import Scenario
from steerable.methods.registry import load_run
from tests.web.serving import CHROMIUM_FLAGS, serving

START, VIA, TARGET = (19, 19), [(10, 3), (2, 15)], (0, 0)


@pytest.fixture(scope="module")
def served(small_grid_run):
    with serving(small_grid_run.parent) as url:
        yield small_grid_run, url


def test_click_steer_and_read_the_result(served, tmp_path, capsys):
    from playwright.sync_api import sync_playwright

    run_dir, url = served
    browser_path = shutil.which("chromium")
    assert browser_path, "Debian's chromium is needed (apt-get install chromium; the README's test command does)"
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=browser_path, headless=True, args=CHROMIUM_FLAGS
        )
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        canvas = page.locator("#map")
        size = 600 // 20

        def click(cell):
            canvas.click(position={"x": cell[0] * size + size // 2, "y": cell[1] * size + size // 2})

        click(START)  # the page moves on to placing sub-goals
        for cell in VIA:
            click(cell)
        page.check("input[name=mode][value=target]")
        click(TARGET)
        assert page.inner_text("#start-at") == "19,19" and page.inner_text("#target-at") == "0,0"
        assert page.locator("#subgoals li").count() == 2
        page.fill("#speed", "60")
        page.click("#steer")
        page.wait_for_selector("body[data-steered=done]", timeout=60_000)
        drawn = [tuple(p) for p in page.evaluate("state.path")]
        text = page.inner_text("#result")
        shot = os.environ.get("STEERABLE_SCREENSHOT")
        page.screenshot(path=shot or str(tmp_path / "page.png"), full_page=True)
        context.close()

    capsys.readouterr()
    argv = ["steer", str(run_dir), "--start", "19,19", "--via", "10,3", "2,15", "--target", "0,0"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    grid_map = load_run(run_dir).grid_map
    scenario = Scenario("steer", START, tuple(VIA), TARGET)
    assert path_ascii(grid_map, scenario, drawn) in printed  # the path the page drew is the CLI's
    numbers = re.search(r"(success|FAILED): sub-goals (\d+)/(\d+), steps (\d+), optimal steps (\d+)", printed)
    assert numbers is not None
    verdict, reached, total, steps, optimal = numbers.groups()
    assert text.splitlines()[0] == ("success" if verdict == "success" else "FAILED")
    assert f"sub-goals reached: {reached}/{total}" in text
    assert f"steps: {steps} (optimal {optimal}," in text
    assert len(drawn) == int(steps) + 1
