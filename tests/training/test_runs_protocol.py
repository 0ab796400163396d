"""Both kinds of run, the paper's method's and the map-conditioned one's, are a `SteerableRun`: every caller
steers them through the same members, and each answers them in its own way."""

import inspect
from pathlib import Path

import pytest

from steerable.config import MapsConfig, TrainConfig
from steerable.envs.registry import default_map
from steerable.envs.vector import as_task
from steerable.errors import InputError
from steerable.evaluation.steerable_run import SteerableRun
from steerable.evaluation.steering import steer_scenarios
from steerable.training.loop import train
from steerable.training.maps import train_maps
from steerable.training.maps_run import MapsRun, save_maps_run
from steerable.training.run_kinds import open_run
from steerable.training.runs import Run, save_run

PROTOCOL = [name for name in vars(SteerableRun) if not name.startswith("_")] + ["path"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    grid = train(TrainConfig(episodes=30, seed=0, subgoal_updates_after=50), as_task(default_map()))
    save_run(grid, root / "grid")
    save_maps_run(train_maps(MapsConfig(episodes=20, seed=0)), root / "maps")
    return open_run(root / "grid"), open_run(root / "maps")


def test_open_run_reads_either_kind(runs):
    grid, maps = runs
    assert isinstance(grid, Run) and isinstance(maps, MapsRun)
    assert (grid.kind, maps.kind) == ("grid", "maps")


@pytest.mark.parametrize("member", sorted(set(PROTOCOL)))
def test_both_kinds_offer_every_member_of_the_protocol(runs, member):
    for run in runs:
        assert hasattr(run, member), f"{type(run).__name__} lacks {member}"
        if callable(getattr(SteerableRun, member, None)):
            ours = inspect.signature(getattr(SteerableRun, member)).parameters
            theirs = inspect.signature(getattr(type(run), member)).parameters
            assert list(ours) == list(theirs), f"{type(run).__name__}.{member}"


def test_each_kind_answers_where_it_steers(runs, tmp_path):
    grid, maps = runs
    assert grid.layout is grid.grid_map and grid.where == "20x20 map with 0 walls"
    assert maps.layout is None and maps.where == "any map"
    other = tmp_path / "other.txt"
    other.write_text("S..\n...\n..G\n")
    with pytest.raises(InputError, match="not the map the run was trained on"):
        grid.steering_map(other)
    assert grid.steering_map(None) is grid.grid_map
    assert maps.steering_map(None) is None and maps.steering_map(other).width == 3
    assert maps.default_budget(default_map()) == max(100, len(default_map().free_cells))
    assert grid.default_budget(default_map()) == 100
    assert grid.visit_counts("subgoal") is grid.visits_subgoal and grid.visit_counts("policy") is None
    assert maps.visit_counts("subgoal") is None
    with pytest.raises(InputError, match="sub-goal network"):
        maps.controller("policy", default_map())


def test_steering_needs_no_question_of_which_kind(runs):
    for run in runs:
        report = steer_scenarios("grid-26", run=run, label="grid-26")
        assert len(report.scenarios) == 26
        described = run.describe()
        assert described["task"] == run.kind and described["seed"] == run.seed == 0
        assert len(described["visits"]) == described["height"]


def test_no_caller_asks_which_kind_of_run_it_holds():
    src = Path(__file__).resolve().parents[2] / "src" / "steerable"
    asking = [
        f"{path.relative_to(src)}:{n}"
        for path in src.rglob("*.py")
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if "isinstance(run, MapsRun)" in line or "isinstance(run, Run)" in line
    ]
    assert not asking, asking
