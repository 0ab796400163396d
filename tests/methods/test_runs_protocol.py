"""Every method's run is a `SteerableRun`, and says what more it can do by the protocols it implements
(`MapSteering`, `StageSteering`, `CostSteering`, `ModelSteering`): every caller steers them through those, each
answers in its own way, and no run carries a member that only refuses."""

import ast
import inspect
import textwrap

import pytest

from steerable.config import TrainConfig
from steerable.envs.registry import default_map
from steerable.envs.vector import as_task
from steerable.errors import InputError
from steerable.evaluation.steerable_run import (
    CostSteering,
    MapSteering,
    ModelSteering,
    StageSteering,
    SteerableRun,
    SubgoalDiagnosis,
)
from steerable.evaluation.steering import steer_scenarios
from steerable.methods.maps.config import MapsConfig
from steerable.methods.maps.run import MapsRun
from steerable.methods.maps.train import train_maps
from steerable.methods.paper.run import GridRun, KeyDoorRun, paper_run
from steerable.methods.paper.train import train
from steerable.methods.registry import load_run, save_run
from steerable.methods.terrain.run import TerrainRun

PROTOCOLS = (SteerableRun, MapSteering, StageSteering, CostSteering, ModelSteering, SubgoalDiagnosis)
RUNS = {
    GridRun: (MapSteering, SubgoalDiagnosis),
    KeyDoorRun: (StageSteering, SubgoalDiagnosis),
    MapsRun: (ModelSteering,),
    TerrainRun: (CostSteering,),
}
"""Each run class and the protocols it implements (with those they extend)."""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    grid = train(TrainConfig(episodes=30, seed=0, subgoal_updates_after=50), as_task(default_map()))
    save_run(paper_run(grid), root / "grid")
    save_run(MapsRun.of_result(train_maps(MapsConfig(episodes=20, seed=0))), root / "maps")
    return load_run(root / "grid"), load_run(root / "maps")


def test_load_run_reads_either_kind(runs):
    grid, maps = runs
    assert isinstance(grid, GridRun) and isinstance(maps, MapsRun)
    assert (grid.kind, maps.kind) == ("grid", "maps")


@pytest.mark.parametrize("cls", list(RUNS), ids=lambda c: c.__name__)
def test_each_run_implements_its_protocols_with_their_signatures(cls):
    fields = set(getattr(cls, "__dataclass_fields__", {}))
    for protocol in RUNS[cls]:
        for base in (b for b in protocol.__mro__ if b in PROTOCOLS):
            for member in (m for m in vars(base) if not m.startswith("_")):
                assert hasattr(cls, member) or member in fields, f"{cls.__name__} lacks {base.__name__}.{member}"
                ours = vars(base)[member]
                if inspect.isfunction(ours):
                    theirs = inspect.signature(getattr(cls, member)).parameters
                    assert list(inspect.signature(ours).parameters) == list(theirs), f"{cls.__name__}.{member}"


def test_a_run_is_only_what_it_implements(runs):
    grid, maps = runs
    assert isinstance(grid, MapSteering) and not isinstance(grid, StageSteering | CostSteering)
    assert isinstance(maps, MapSteering) and not isinstance(maps, CostSteering | SubgoalDiagnosis)


def test_no_run_carries_a_member_that_only_refuses():
    refusing = []
    for cls in RUNS:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef):
                body = [b for b in node.body if not (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant))]
                if len(body) == 1 and isinstance(body[0], ast.Raise):
                    refusing.append(f"{cls.__name__}.{node.name}")
    assert not refusing, refusing


def test_the_check_for_refusing_members_would_catch_one():
    code = 'class R:\n    def terrain_map(self, f):\n        """No."""\n        raise InputError(\'no costs\')\n'
    node = next(n for n in ast.walk(ast.parse(code)) if isinstance(n, ast.FunctionDef))
    body = [b for b in node.body if not (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant))]
    assert len(body) == 1 and isinstance(body[0], ast.Raise)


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
        assert len(described["map"]) == described["height"]
