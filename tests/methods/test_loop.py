"""The learning system end to end on a small grid: learning, determinism, checkpoints, reverse actions."""

import numpy as np
import pytest
import torch

import steerable.subgoals.learner as learner_module
from steerable.config import TrainConfig
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.scenarios import parse_scenarios
from steerable.maps.grid_map import GridMap, tabulate
from steerable.methods.paper.controllers import PolicyController, SubgoalController
from steerable.methods.paper.run import paper_run
from steerable.methods.paper.train import train
from steerable.methods.registry import load_run, save_run
from steerable.subgoals.editing import edit_walks, wrong_moves

SMALL_MAP = GridMap.open(8, 8, start=(7, 7), target=(0, 0))
# The paper's loop: SIL on the edited D_s (the default objective, "paths", is tested in tests/subgoals/test_paths.py)
SMALL = TrainConfig(episodes=800, max_steps=64, subgoal_updates_after=600, seed=0, subgoal_objective="sil")
# Start and target swapped against training, a round trip, corners, and moves right and down, which a policy
# trained to go up and left never makes.
SCENARIOS = parse_scenarios(
    {
        "map": ["........"] * 8,
        "scenarios": [
            {"name": "swap", "start": [0, 0], "subgoals": [[7, 0]], "target": [7, 7]},
            {"name": "round-trip", "start": [7, 7], "subgoals": [[0, 0]], "target": [7, 7]},
            {"name": "corners", "start": [0, 7], "subgoals": [[7, 0], [0, 0]], "target": [7, 7]},
            {"name": "right", "start": [0, 3], "subgoals": [[7, 3]], "target": [4, 7]},
            {"name": "down", "start": [3, 0], "subgoals": [[3, 7]], "target": [6, 1]},
            {"name": "square", "start": [2, 2], "subgoals": [[5, 2], [5, 5], [2, 5]], "target": [2, 2]},
        ],
    }
)


@pytest.fixture(scope="module")
def small_run():
    return train(SMALL, SMALL_MAP)


def _subgoal_report(result):
    return evaluate(SubgoalController(result.nets.subgoal, SMALL_MAP), SCENARIOS)


@pytest.mark.slow
def test_small_grid_learns_to_be_steered(small_run):
    assert small_run.summary["policy_reaches_target"]
    report = _subgoal_report(small_run)
    assert report.summary.success_rate >= 5 / 6
    assert report.summary.mean_optimal_ratio <= 1.2
    assert small_run.summary["inverse_accuracy"] >= 0.99
    assert small_run.summary["wrong_reverse"] <= 0.01 * small_run.summary["reverse_steps"]


@pytest.mark.slow
def test_broken_backward_editing_fails_the_threshold(monkeypatch):
    """The threshold above is one a broken editing step does not pass: here reversed steps keep the forward
    actions instead of the inverse module's (so 'undo a step left' is learned as 'go left')."""

    def broken(segments, **kwargs):
        if kwargs.get("inverse_actions") is not None:
            kwargs["inverse_actions"] = segments.actions
        return edit_walks(segments, **kwargs)

    monkeypatch.setattr(learner_module, "edit_walks", broken)
    report = _subgoal_report(train(SMALL, SMALL_MAP))
    assert report.summary.success_rate < 5 / 6


def test_same_seed_same_numbers():
    config = TrainConfig(episodes=150, max_steps=32, subgoal_updates_after=20, log_every=2, seed=3)
    grid_map = GridMap.open(6, 6, start=(5, 5), target=(0, 0))
    a, b = train(config, grid_map), train(config, grid_map)
    drop = {"charts/sps"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in a.metrics] == [
        {k: v for k, v in r.items() if k not in drop} for r in b.metrics
    ]
    for name, module in a.nets.modules().items():
        other = b.nets.modules()[name].state_dict()
        for key, tensor in module.state_dict().items():
            assert torch.equal(tensor, other[key]), (name, key)
    c = train(config.replace(seed=4), grid_map)
    assert [r["losses/policy"] for r in c.metrics] != [r["losses/policy"] for r in a.metrics]


def test_save_and_load_give_identical_actions(small_run, tmp_path):
    save_run(paper_run(small_run), tmp_path / "run")
    run = load_run(tmp_path / "run")
    assert run.config == small_run.config and run.grid_map == SMALL_MAP
    assert (run.visits_subgoal == small_run.visits_subgoal).all()
    cells = SMALL_MAP.free_cells
    before = SubgoalController(small_run.nets.subgoal, SMALL_MAP)
    after = SubgoalController(run.nets.subgoal, SMALL_MAP)
    assert [before.act(p, g) for p in cells for g in cells[::7]] == [after.act(p, g) for p in cells for g in cells[::7]]
    pol_a, pol_b = PolicyController(small_run.nets.policy, SMALL_MAP), PolicyController(run.nets.policy, SMALL_MAP)
    assert [pol_a.act(p, p) for p in cells] == [pol_b.act(p, p) for p in cells]


def test_inverse_module_reverse_actions_agree_with_the_env(small_run):
    inverse = small_run.nets.inverse
    width = SMALL_MAP.width
    table = tabulate(SMALL_MAP)
    obs = torch.from_numpy(table.obs.copy())
    pairs = [
        (c, int(table.next_cell[c, a]))
        for c in range(width * SMALL_MAP.height)
        for a in range(4)
        if not table.leaves[c, a]
    ]
    here = np.array([p[0] for p in pairs])
    there = np.array([p[1] for p in pairs])
    with torch.no_grad():
        undo = inverse(obs[there], obs[here]).argmax(-1).numpy()  # swapped: the action taking s' back to s
    positions = np.stack([np.stack([there % width, there // width], 1), np.stack([here % width, here // width], 1)], 1)
    wrong = [wrong_moves(positions[k], undo[k : k + 1], SMALL_MAP)[0] for k in range(len(pairs))]
    assert np.mean(wrong) <= 0.02


def test_visit_counts_cover_the_trajectories_behind_ds(small_run):
    assert small_run.visits_subgoal.shape == (8, 8)
    assert small_run.visits_subgoal[7, 7] == SMALL.episodes  # every episode starts there
    assert (small_run.visits_all >= small_run.visits_subgoal).all()


@pytest.mark.parametrize(("schedule", "last"), [("during", 0), ("after", 50), ("after", 0)])
def test_schedules_and_episode_selection(schedule, last):
    config = TrainConfig(
        episodes=120,
        max_steps=32,
        subgoal_schedule=schedule,
        subgoal_objective="sil" if schedule == "during" else "paths",
        subgoal_last_episodes=last,
        subgoal_updates_after=5,
        subgoal_batch=64,
    )
    grid_map = GridMap.open(6, 6, start=(5, 5), target=(0, 0))
    result = train(config, grid_map)
    expected_episodes = last or config.episodes
    assert result.summary["edited_episodes"] == expected_episodes
    assert result.visits_subgoal[5, 5] == expected_episodes
    assert result.summary["subgoal_updates"] >= 5
