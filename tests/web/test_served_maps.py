"""``steerable serve RUN --maps DIR``: the maps of a folder, listed by name and steered by name (a big map
never travels in a request body), with the answer `steerable evaluate` gives on the same file; and the page
that opens one, zooms it and steers on it, with the map, the Steer button and the numbers on one 1280 x 800
screen."""

import shutil

import numpy as np
import pytest

from steerable.evaluation.steering import steer_scenarios
from steerable.methods.registry import load_run
from tests.helpers import one_line_error
from tests.web.serving import CHROMIUM_FLAGS, client_of, serving

SIDE = 96  # past 64 x 64: the page draws it as an image, a pixel a cell


def write_movingai(path, walls):
    """A Moving AI ``.map`` file of a wall mask, with CRLF header lines as two of the benchmark's have."""
    height, width = walls.shape
    rows = ["".join("@" if w else "." for w in row) for row in walls]
    path.write_text(f"type octile\r\nheight {height}\r\nwidth {width}\r\nmap\r\n" + "\n".join(rows) + "\n")
    return path


@pytest.fixture(scope="module")
def maps_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("served-maps")
    walls = np.zeros((SIDE, SIDE), dtype=bool)
    walls[20:80, 30] = walls[40, 30:90] = walls[60:96, 70] = True  # walls a straight line would cross
    write_movingai(folder / "blocks.map", walls)
    (folder / "tiny.txt").write_text("....\n.##.\n....\n")
    (folder / "notes.md").write_text("not a map\n")
    return folder


@pytest.fixture(scope="module")
def served(small_maps_run, maps_dir):
    root = small_maps_run.parent
    with client_of(root, maps_dir) as client:
        yield root, client


START, TARGET = [5, 90], [90, 5]


def scenarios():
    return {
        "budget_per_subgoal": 1000,
        "scenarios": [{"name": "across", "start": START, "subgoals": [], "target": TARGET}],
    }


def test_the_folder_lists_its_maps_by_name_and_size(served):
    _, client = served
    assert client.get("/api/maps").json() == [
        {"name": "blocks", "width": SIDE, "height": SIDE},
        {"name": "tiny", "width": 4, "height": 3},
    ]
    one = client.get("/api/maps/blocks").json()
    assert (one["width"], one["height"], len(one["map"]), one["map"][40][40]) == (SIDE, SIDE, SIDE, "#")


def test_steer_by_map_name_is_the_cli_answer_on_that_file(served, maps_dir):
    root, client = served
    answer = client.post("/api/steer", json={"run": "maps", "scenarios": scenarios(), "map_name": "blocks"})
    assert answer.status_code == 200, answer.text
    expected = steer_scenarios(scenarios(), run=load_run(root / "maps"), map_file=maps_dir / "blocks.map")
    assert answer.json()["scenarios"] == expected.to_json()["scenarios"]
    row = answer.json()["scenarios"][0]
    assert row["success"] and row["optimal_ratio"] == 1.0
    oracle = client.post(
        "/api/steer", json={"run": "maps", "controller": "oracle", "scenarios": scenarios(), "map_name": "blocks"}
    )
    assert oracle.status_code == 200 and oracle.json()["scenarios"][0]["steps"] == row["optimal_steps"]


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        ({"map_name": "nowhere"}, 404, "no map 'nowhere' here (maps: blocks, tiny)"),
        ({"map_name": "../served-maps/blocks"}, 404, "no map"),
        ({"map_name": 3}, 400, "map_name: a map's name"),
        ({"map_name": "tiny", "scenarios": {**scenarios(), "map": ["...."]}}, 400, "not both"),
        ({"map_name": "tiny"}, 400, "[5, 90] is off the 4x3 map"),
    ],
)
def test_a_bad_map_name_is_one_line(served, body, status, words):
    _, client = served
    answer = client.post("/api/steer", json={"run": "maps", "scenarios": scenarios(), **body})
    assert words in one_line_error(answer, status)


def test_without_maps_the_listing_is_empty_and_a_name_is_refused(small_maps_run):
    with client_of(small_maps_run.parent) as client:
        assert client.get("/api/maps").json() == []
        answer = client.get("/api/maps/blocks")
        assert "serve with --maps DIR" in one_line_error(answer, 404)


def test_serve_refuses_a_missing_maps_folder(small_maps_run, tmp_path, capsys):
    from steerable.cli import main

    assert main(["serve", str(small_maps_run), "--maps", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.strip().endswith("no such folder")


def test_the_page_opens_a_served_map_zooms_and_steers_on_one_screen(small_maps_run, maps_dir, tmp_path):
    from playwright.sync_api import sync_playwright

    with serving(small_maps_run.parent, maps_dir) as url, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=shutil.which("chromium"),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport={"width": 1280, "height": 800},
        )
        page = context.new_page()
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert page.is_visible("#real-map")
        page.select_option("#real-map", "blocks")
        page.wait_for_function(f"state.info.width === {SIDE} && state.mapName === 'blocks'")
        size = 600 // SIDE  # whole pixels a cell where a cell gets one at least
        canvas = page.locator("#map")

        def click(cell):
            canvas.click(position={"x": (cell[0] + 0.5) * size, "y": (cell[1] + 0.5) * size})

        click(START)
        page.check("input[name=mode][value=target]")
        click(TARGET)
        assert page.evaluate("[state.start, state.target]") == [START, TARGET]
        assert "mapname=blocks" in page.url and "map=" not in page.url.replace("mapname=", "")
        requests = []
        page.on("request", lambda r: requests.append(r.post_data or "") if r.url.endswith("/api/steer") else None)
        page.fill("#speed", "60")
        page.click("#steer")
        page.wait_for_selector("body[data-steered=done]", timeout=60_000)
        assert requests and all('"map_name": "blocks"' in r or '"map_name":"blocks"' in r for r in requests)
        assert all('"map"' not in r for r in requests)  # the rows stay on the server
        expected = steer_scenarios(scenarios(), run=load_run(small_maps_run), map_file=maps_dir / "blocks.map")
        assert page.evaluate("state.path") == expected.to_json()["scenarios"][0]["path"]
        assert page.get_attribute("#result", "data-success") == "true"
        # one screen: the map, the Steer button and the numbers inside 1280 x 800, nothing scrolled
        for selector in ("#map", "#steer", "#result"):
            box = page.locator(selector).bounding_box()
            assert box["x"] >= 0 and box["y"] >= 0 and box["x"] + box["width"] <= 1280, selector
            assert box["y"] + min(box["height"], 600) <= 800, selector
        assert page.evaluate("window.scrollY") == 0
        width = canvas.bounding_box()["width"]
        page.click("#zoom-in")
        assert page.evaluate("state.zoom") == 2 and page.evaluate("document.getElementById('map').width") == round(
            2 * width
        )
        page.click("#zoom-fit")
        assert page.evaluate("state.zoom") == 1
        context.close()
