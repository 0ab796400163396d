"""A served folder of runs for the page tests: uvicorn in a thread on a free port, and Chromium's flags."""

import contextlib
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import uvicorn
from fastapi.testclient import TestClient

from steerable.web.app import create_app

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def client_of(root: Path, maps: Path | None = None, **settings) -> Iterator[TestClient]:
    """A test client of ``create_app(root, maps, workers=1, **settings)``, its steering workers stopped after."""
    app = create_app(root, maps, **{"workers": 1, **settings})
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


@contextlib.contextmanager
def serving(root: Path, maps: Path | None = None, apps: list | None = None, **settings) -> Iterator[str]:
    """``steerable serve root [--maps maps]`` in a thread (one steering worker unless ``settings`` say); yields
    the page's URL, and stops the server (and its workers) after. The app is appended to ``apps`` if given."""
    port = free_port()
    app = create_app(root, maps, **{"workers": 1, **settings})
    if apps is not None:
        apps.append(app)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    for _ in range(1200):  # its steering workers start first
        if server.started:
            break
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}/"
    finally:
        server.should_exit = True
        thread.join(timeout=5)
