"""The server under load: steering in worker processes, requests queued fairly, stated limits, a
worker's death survived, runs changed under it, the token, and SIGTERM draining what is in flight. Loopback
only; every server here stops by itself."""

import asyncio
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import deque

import httpx
import numpy as np
import pytest

from steerable.evaluation.scenarios import shipped_set_text
from steerable.web.app import Limits
from steerable.web.pool import FairQueue, QueueFullError, _Request, split_request
from tests.helpers import one_line_error
from tests.web.serving import client_of, free_port, serving

ONE = {"name": "one", "start": [19, 19], "subgoals": [[10, 3]], "target": [0, 0]}


def _body(run_id: str, count: int) -> dict:
    scenarios = [{**ONE, "name": f"s{i}", "subgoals": [[i % 20, 3]]} for i in range(count)]
    return {"run": run_id, "scenarios": {"order": "given", "scenarios": scenarios}}


def test_the_queue_hands_out_one_chunk_of_each_request_in_turn():
    loop = asyncio.new_event_loop()
    try:
        queue = FairQueue(max_waiting=2)
        big = _Request(deque(enumerate("abcd")), loop, loop.create_future(), time.monotonic() + 9, total=4)
        small = _Request(deque(enumerate("x")), loop, loop.create_future(), time.monotonic() + 9, total=1)
        queue.put(big)
        queue.put(small)
        with pytest.raises(QueueFullError, match="2 requests are waiting"):
            queue.put(_Request(deque([(0, "y")]), loop, loop.create_future(), 0.0, total=1))
        taken = [queue.take() for _ in range(5)]
        assert [(r is big, body) for r, _, body in taken] == [
            (True, "a"),
            (False, "x"),
            (True, "b"),
            (True, "c"),
            (True, "d"),
        ]
        queue.close()
        assert queue.take() is None
    finally:
        loop.close()


def test_a_request_is_cut_into_one_scenario_each_with_its_settings():
    body = _body("small", 3)
    parts = split_request(body)
    assert [p["scenarios"]["scenarios"] for p in parts] == [[s] for s in body["scenarios"]["scenarios"]]
    assert all(p["run"] == "small" and p["scenarios"]["order"] == "given" for p in parts)
    assert split_request({"scenarios": "junk"}) == [{"scenarios": "junk"}]  # the worker says what is wrong


def test_a_whole_shipped_set_in_chunks_answers_what_steering_it_whole_does(small_grid_run):
    from steerable.evaluation.steering import steer_scenarios
    from steerable.methods.registry import load_run

    scenarios = json.loads(shipped_set_text("grid-26"))
    expected = steer_scenarios(scenarios, run=load_run(small_grid_run), label="scenarios").to_json()
    with client_of(small_grid_run.parent, workers=2) as client:
        answer = client.post("/api/steer", json={"run": "small", "scenarios": scenarios})
    assert answer.status_code == 200
    assert answer.json() == json.loads(json.dumps(expected))


def test_limits_are_named_in_the_answer(small_grid_run):
    limits = Limits(max_scenarios=5, max_cells=300, time_budget=0.3)
    with client_of(small_grid_run.parent, limits=limits) as client:
        many = one_line_error(client.post("/api/steer", json=_body("small", 6)), 413)
        assert "6 scenarios in one request: the limit is 5" in many
        rows = ["." * 20] * 20
        big_map = {"run": None, "controller": "oracle", "scenarios": {"map": rows, "scenarios": [ONE]}}
        assert "400 cells: the limit is 300" in one_line_error(client.post("/api/steer", json=big_map), 413)
    slow = Limits(time_budget=0.3)
    with client_of(small_grid_run.parent, limits=slow) as client:
        assert client.post("/api/steer", json=_body("small", 1)).status_code == 200  # the worker is up
        answer = client.post("/api/steer", json=_body("small", 200))
        assert "time budget of 0.3 s" in one_line_error(answer, 422)
        assert client.post("/api/steer", json=_body("small", 1)).status_code == 200  # and it goes on


def _post_in_thread(url: str, body: dict, out: dict) -> threading.Thread:
    def post() -> None:
        began = time.perf_counter()
        answer = httpx.post(url, json=body, timeout=60)
        out.update(status=answer.status_code, seconds=time.perf_counter() - began, answer=answer)

    thread = threading.Thread(target=post)
    thread.start()
    return thread


def test_a_small_request_is_not_held_behind_a_large_one(small_grid_run):
    with serving(small_grid_run.parent, workers=1) as url:
        steer = url + "api/steer"
        assert httpx.post(steer, json=_body("small", 1), timeout=60).status_code == 200  # worker started
        big: dict = {}
        thread = _post_in_thread(steer, _body("small", 200), big)
        time.sleep(0.3)
        began = time.perf_counter()
        small = httpx.post(steer, json=_body("small", 1), timeout=60)
        small_seconds = time.perf_counter() - began
        thread.join()
    assert small.status_code == 200 and big["status"] == 200
    assert small_seconds < big["seconds"] / 4, (small_seconds, big["seconds"])


def test_a_full_queue_is_a_503_with_retry_after(small_grid_run):
    with serving(small_grid_run.parent, workers=1, limits=Limits(max_waiting=1)) as url:
        steer = url + "api/steer"
        big: dict = {}
        thread = _post_in_thread(steer, _body("small", 200), big)
        time.sleep(0.3)
        full = httpx.post(steer, json=_body("small", 1), timeout=60)
        thread.join()
    assert "the queue is full" in one_line_error(full, 503)
    assert full.headers["Retry-After"] == "1"
    assert big["status"] == 200


def test_a_worker_killed_mid_request_fails_that_request_alone_and_is_replaced(small_grid_run):
    apps: list = []
    with serving(small_grid_run.parent, apps=apps, workers=1) as url:
        steer = url + "api/steer"
        assert httpx.post(steer, json=_body("small", 1), timeout=60).status_code == 200
        app_pool = apps[0].state.steer_pool()
        (before,) = app_pool.pids()
        big: dict = {}
        thread = _post_in_thread(steer, _body("small", 200), big)
        for _ in range(200):
            if app_pool.busy_pids():
                break
            time.sleep(0.01)
        os.kill(app_pool.busy_pids()[0], signal.SIGKILL)
        thread.join()
        assert "worker steering this request died" in one_line_error(big["answer"], 503)
        assert big["answer"].headers["Retry-After"] == "1"
        assert httpx.post(steer, json=_body("small", 1), timeout=60).status_code == 200
        assert app_pool.pids() != [before]


def test_a_run_deleted_or_corrupted_while_served_is_a_404_or_a_422(small_grid_run, tmp_path):
    root = tmp_path / "runs"
    shutil.copytree(small_grid_run, root / "small")
    shutil.copytree(small_grid_run, root / "other")
    with client_of(root) as client:
        assert client.post("/api/steer", json=_body("small", 1)).status_code == 200
        config = root / "other" / "config.json"
        config.write_text(config.read_text()[:40])
        assert "cannot be read now" in one_line_error(client.post("/api/steer", json=_body("other", 1)), 422)
        listed = {run["id"]: run for run in client.get("/api/runs").json()}  # the broken run listed, not hiding
        assert listed["small"]["task"] == "grid" and "cannot be read now" in listed["other"]["error"]
        shutil.rmtree(root / "small")
        assert "no run 'small'" in one_line_error(client.post("/api/steer", json=_body("small", 1)), 404)
        assert client.get("/api/runs/small").status_code == 404


def test_a_worker_that_cannot_start_answers_at_once_with_why_and_a_mended_folder_serves_again(small_grid_run, tmp_path):
    root = tmp_path / "runs"
    shutil.copytree(small_grid_run, root / "small")
    with client_of(root, workers=1) as client:
        pool = client.app.state.steer_pool()
        assert client.post("/api/steer", json=_body("small", 1)).status_code == 200
        shutil.move(root / "small", tmp_path / "away")  # the folder holds no run now: a new worker cannot start
        os.kill(pool.pids()[0], signal.SIGKILL)
        assert "died" in one_line_error(client.post("/api/steer", json=_body("small", 1)), 503)
        began = time.monotonic()
        refused = client.post("/api/steer", json=_body("small", 1))
        assert "no steering worker could start" in one_line_error(refused, 503) and "holds no run" in refused.text
        assert time.monotonic() - began < Limits().time_budget  # not held until the budget runs out
        shutil.move(tmp_path / "away", root / "small")
        assert client.post("/api/steer", json=_body("small", 1)).status_code == 200


def test_a_served_run_is_read_again_when_its_files_change(small_grid_run, tmp_path):
    from steerable.web.served import Runs

    shutil.copytree(small_grid_run, tmp_path / "small")
    runs = Runs(tmp_path)
    first = runs.get("small")
    assert runs.get("small") is first  # kept while its files stay as they were
    summary = tmp_path / "small" / "summary.json"
    summary.write_text(summary.read_text() + " ")
    assert runs.get("small") is not first


def test_with_a_token_every_api_call_must_carry_it(small_grid_run):
    with client_of(small_grid_run.parent, token="s3cret") as client:
        assert "missing or wrong token" in one_line_error(client.get("/api/runs"), 401)
        wrong = client.get("/api/runs", headers={"Authorization": "Bearer nope"})
        assert one_line_error(wrong, 401) and wrong.headers["WWW-Authenticate"] == "Bearer"
        assert client.get("/api/runs", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        steer = client.post("/api/steer", json=_body("small", 1), headers={"Authorization": "Bearer s3cret"})
        assert steer.status_code == 200
        assert client.get("/").status_code == 200  # the page itself, which then asks for the token


def test_serving_beyond_loopback_needs_a_token(cli_exit_2, small_grid_run, monkeypatch):
    monkeypatch.delenv("STEERABLE_TOKEN", raising=False)
    cli_exit_2(["serve", str(small_grid_run.parent), "--host", "0.0.0.0"], "give --token TOKEN")


def test_sigterm_drains_the_requests_in_flight_then_exits(small_grid_run):
    port = free_port()
    command = [sys.executable, "-m", "steerable.cli", "serve", str(small_grid_run.parent), "--port", str(port)]
    server = subprocess.Popen([*command, "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    steer = f"http://127.0.0.1:{port}/api/steer"
    try:
        for _ in range(300):
            try:
                if httpx.post(steer, json=_body("small", 1), timeout=60).status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.1)
        big: dict = {}
        thread = _post_in_thread(steer, _body("small", 200), big)
        time.sleep(0.3)
        server.send_signal(signal.SIGTERM)
        thread.join()
        assert big["status"] == 200 and big["answer"].json()["summary"]["n"] == 200
        # uvicorn drains, stops the app (and its workers), then ends by the signal it caught, as a process should
        assert server.wait(timeout=30) in (0, -signal.SIGTERM)
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()


def _refusing(status: int, body: str, headers: dict):
    """A Playwright route handler that answers every request with ``status`` and ``body``."""

    def handler(route) -> None:
        route.fulfill(status=status, body=body, headers=headers, content_type="application/json")

    return handler


def test_the_page_names_each_refusal(small_grid_run, tmp_path):
    """Headless Chromium: the page asks for the token once and loads with it; a 503, 413 and 422 from the
    server each show one line that says what happened."""
    from playwright.sync_api import sync_playwright

    browser_path = shutil.which("chromium")
    assert browser_path, "Debian's chromium is needed (apt-get install chromium; the README's test command does)"
    with serving(small_grid_run.parent, token="s3cret") as url, sync_playwright() as p:
        from tests.web.serving import CHROMIUM_FLAGS

        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=browser_path, headless=True, args=CHROMIUM_FLAGS
        )
        page = context.new_page()
        asked: list[str] = []

        def answer(dialog) -> None:
            asked.append(dialog.message)
            dialog.accept("s3cret")

        page.on("dialog", answer)
        page.goto(url)
        page.wait_for_selector("body[data-ready=yes]", timeout=20_000)
        assert len(asked) == 1 and "token" in asked[0]
        for status, error, shown in [
            (503, "the server is busy: the queue is full", "The server is busy (503)"),
            (413, "250 scenarios in one request: the limit is 200", "Too large for this server (413)"),
            (422, "the request took over its time budget of 30 s", "Not steered (422)"),
        ]:
            page.unroute("**/api/steer")
            headers = {"Retry-After": "1"} if status == 503 else {}
            body = json.dumps({"error": error})
            page.route("**/api/steer", _refusing(status, body, headers))
            page.evaluate("() => { state.start = [19, 19]; state.target = [0, 0]; state.subgoals = []; }")
            page.click("#steer")
            page.wait_for_function(f"document.getElementById('error').textContent.includes({json.dumps(shown)})")
            text = page.inner_text("#error")
            assert error in text and "\n" not in text.strip()
            if status == 503:
                assert "Try again in 1 s" in text
        assert len(asked) == 1  # asked once
        context.close()


def test_a_run_that_explored_with_memory_is_served_with_its_belief_first(tmp_path, cli):
    """The page offers what a run steers with (`controllers`, its default first): a run that explored with
    memory steers by its belief, through the API as through the CLI."""
    from steerable.maps.generate import generate_map

    grid_map = generate_map("maze", 16, 16, 3)
    rows = ["".join("@" if wall else "." for wall in row) for row in grid_map.wall_mask]
    (tmp_path / "m.map").write_text("type octile\nheight 16\nwidth 16\nmap\n" + "\n".join(rows) + "\n")
    run = tmp_path / "runs" / "walked"
    code, _, err = cli(
        "train", "grid", "--map", tmp_path / "m.map", "--start", "0,0", "--config", "places", "--out", run
    )
    assert code == 0, err
    with client_of(tmp_path / "runs") as client:
        assert client.get("/api/runs/walked").json()["controllers"] == ["belief", "subgoal", "policy"]
        target = [int(v) for v in reversed(np.argwhere(~grid_map.wall_mask)[-1])]
        body = {
            "run": "walked",
            "controller": "belief",
            "scenarios": {"scenarios": [{**ONE, "start": [0, 0], "subgoals": [], "target": target}]},
        }
        answer = client.post("/api/steer", json=body)
        assert answer.status_code == 200
        row = answer.json()["scenarios"][0]
        assert row["success"] and row["optimal_ratio"] == 1.0
