"""Runs the web tests of terrain share: two ``train terrain`` runs (4 and 8 moves) on a small painted map with a
folder of worlds beside them, and an 8-move ``train maps`` run."""

import json

import pytest

from steerable.cli import main

GROUND = [
    "..............",
    ".FFFF....WWWW.",
    ".FFFF....WWWW.",
    ".....###......",
    ".RRR.#...MMM..",
    ".RRR.#...MMM..",
    ".....#........",
    "..............",
]
"""A 14 x 8 terrain map: forest F, water W, rock R, mud M on ground, a wall in the middle."""

WORLDS = {
    "plain": {
        "terrain": {".": {"cost": 1.0}, "F": {"cost": 2.0}, "W": {"cost": 6.0}, "R": {"cost": 4.0}, "M": {"cost": 3.0}}
    },
    "heavy": {
        "terrain": {".": {"cost": 1.0}, "F": {"cost": 20.0}, "W": {"cost": 6.0}, "R": {"cost": 4.0}, "M": {"cost": 3.0}}
    },
}
"""The runs learn in ``plain``; in ``heavy`` the forest they learned as cheap costs ten times as much."""


@pytest.fixture(scope="session")
def terrain_served(tmp_path_factory):
    """``(runs, worlds)``: a folder of the runs ``t4`` and ``t8`` (``train terrain --moves 4|8`` on `GROUND` in
    the world ``plain`` from 0,0) and a folder of `WORLDS` (and a file that is not one, which is not listed)."""
    root = tmp_path_factory.mktemp("terrain")
    ground = root / "ground.txt"
    ground.write_text("\n".join(GROUND) + "\n")
    worlds = root / "worlds"
    worlds.mkdir()
    for name, world in WORLDS.items():
        (worlds / f"{name}.json").write_text(json.dumps(world))
    (worlds / "notes.txt").write_text("not a world\n")
    runs = root / "runs"
    for moves in (4, 8):
        argv = ["train", "terrain", "--map", str(ground), "--world", str(worlds / "plain.json"), "--start", "0,0"]
        assert main([*argv, "--moves", str(moves), "--out", str(runs / f"t{moves}")]) == 0
    return runs, worlds


@pytest.fixture(scope="session")
def diagonal_maps_run(tmp_path_factory):
    """``steerable train maps --moves 8 --episodes 100 --seed 0``: the run directory ``m8``, alone in its folder."""
    run = tmp_path_factory.mktemp("diagonal-runs") / "m8"
    assert main(["train", "maps", "--moves", "8", "--out", str(run), "--episodes", "100", "--seed", "0"]) == 0
    return run


@pytest.fixture(scope="session")
def effects_served(tmp_path_factory):
    """``(runs, worlds)``: ``train terrain`` on the shipped map ``bridge.map`` in the shipped world ``thaw``
    (a swamp bridge between two lakes, a ledge on the way round; 3,000 steps at most, stopped when learned), the
    run ``bridge``, and a folder holding the world ``thaw``."""
    from steerable.envs.terrain import shipped_map_path
    from steerable.envs.world import shipped_world_path

    root = tmp_path_factory.mktemp("effects")
    worlds = root / "worlds"
    worlds.mkdir()
    (worlds / "thaw.json").write_text(shipped_world_path("thaw").read_text("utf-8"))
    argv = ["train", "terrain", "--map", str(shipped_map_path("bridge.map")), "--world", "thaw", "--start", "1,3"]
    assert main([*argv, "--steps", "3000", "--out", str(root / "runs" / "bridge")]) == 0
    return root / "runs", worlds
