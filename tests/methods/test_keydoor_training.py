"""Key-door beyond the env's rules: episodes split per stage, editing within a stage, the given-order evaluator,
training and its run directory, and resuming an interrupted reproduction."""

import json

import numpy as np
import pytest
import torch

from steerable.cli import main
from steerable.config import default_config
from steerable.envs.vector import keydoor_task
from steerable.errors import InputError
from steerable.evaluation.controllers import OracleController, StepByStep, oracle_stages
from steerable.evaluation.protocol import evaluate_keydoor
from steerable.evaluation.scenarios import load_keydoor_scenarios, parse_keydoor_scenarios
from steerable.experiments.keydoor import (
    LATE_EPISODES,
    PAPER_AGENT,
    reproduce_keydoor,
    trial_training,
)
from steerable.experiments.parallel import Budget
from steerable.maps.stages import default_stages
from steerable.methods.paper.rollout import Episode, split_stages
from steerable.methods.paper.train import train
from steerable.planning.bfs import next_action
from steerable.subgoals.learn import learn_subgoals
from steerable.subgoals.walks import read_walks, write_walks

TASK = keydoor_task()
STAGES = default_stages()


def _play(task, moves_to):
    """Walk the task from its start through ``moves_to`` (a list of (stage, goal) BFS legs); returns what
    `split_stages` needs: states at each step's start, the cells entered, the actions."""
    state = task.start_state
    states, entered, actions = [], [], []
    for stage, goal in moves_to:
        grid_map = STAGES[stage].grid_map
        while True:
            cell = int(task.cell_of(state))
            pos = (cell % 10, cell // 10)
            if int(task.stage_of(state)) != stage or pos == goal:
                break
            action = next_action(grid_map, pos, goal)
            states.append(state)
            entered.append(int(task.entered[state, action]))
            actions.append(action)
            state = int(task.next_state[state, action])
    return np.array(states), np.array(entered), np.array(actions)


def _episode(states, entered, actions):
    return Episode(states, entered, actions, np.zeros(len(actions), np.float32), left_grid=False, success=False)


def _through_door_one_and_on():
    s1 = STAGES[0]
    away = (8, 1)  # a cell of stage 2 the stage-1 walk never touches
    return _play(TASK, [(0, s1.key), (0, s1.door), (1, away)]), away


def test_an_episode_is_split_at_the_door_into_walks_that_end_on_it():
    (states, entered, actions), away = _through_door_one_and_on()
    walks = split_stages(TASK, _episode(states, entered, actions))
    assert [w.stage for w in walks] == [0, 1]
    assert tuple(walks[0].positions[0]) == STAGES[0].start
    assert tuple(walks[0].positions[-1]) == STAGES[0].door, "stage 1's walk ends on its door"
    assert tuple(walks[1].positions[0]) == STAGES[1].start, "stage 2's walk starts at its start"
    assert tuple(walks[1].positions[-1]) == away
    assert sum(len(w.actions) for w in walks) == len(actions)
    for walk in walks:  # every step of a walk is one move on its own stage's map
        grid_map = STAGES[walk.stage].grid_map
        for t, action in enumerate(walk.actions):
            assert grid_map.step(tuple(walk.positions[t]), int(action))[0] == tuple(walk.positions[t + 1])


def test_editing_never_produces_a_goal_from_another_stage():
    (states, entered, actions), away = _through_door_one_and_on()
    walks = split_stages(TASK, _episode(states, entered, actions))
    config = default_config("keydoor").replace(goals_per_step=8, subgoal_objective="sil")
    learner = learn_subgoals(
        walks, inverse=_perfect_inverse(), config=config.replace(subgoal_updates_after=1), task=TASK
    )
    keys = learner.replay.keys[: len(learner.replay)]
    assert set(np.unique(keys[:, 0])) == {0, 1}
    for walk in walks:
        cells = set(STAGES[walk.stage].grid_map.cells_of(walk.positions).tolist())
        rows = keys[keys[:, 0] == walk.stage]
        assert set(rows[:, 1].tolist()) <= cells and set(rows[:, 2].tolist()) <= cells, walk.stage
    away_cell = away[1] * 10 + away[0]
    assert away_cell not in set(keys[keys[:, 0] == 0, 2].tolist()), "a stage-2 cell became a stage-1 goal"
    door_cell = STAGES[0].door[1] * 10 + STAGES[0].door[0]
    assert door_cell in set(keys[keys[:, 0] == 0, 2].tolist()), "stage 1's door is a goal of stage 1"
    paths = learn_subgoals(
        walks,
        inverse=_perfect_inverse(),
        config=config.replace(subgoal_objective="paths", paths_assume_free=False),
        task=TASK,
    )
    labelled = paths.labels()
    for walk in walks:  # the default objective's pairs from the walks' own moves keep to their stage as well
        cells = set(STAGES[walk.stage].grid_map.cells_of(walk.positions).tolist())
        rows = labelled["stage"] == walk.stage
        assert set(labelled["cells"][rows].tolist()) | set(labelled["goals"][rows].tolist()) <= cells, walk.stage
    assert learner.stats["wrong_reverse"] == 0


def _perfect_inverse():
    """An inverse module trained briefly on real moves (its reverse actions are checked in the editing test)."""
    config = default_config("keydoor").replace(episodes=60, editing="none", subgoal_last_episodes=0)
    return train(config, TASK).nets.inverse


def test_oracle_steers_both_shipped_scenarios_in_optimal_steps():
    scenario_set = load_keydoor_scenarios("keydoor")
    assert len(scenario_set) == 2
    report = evaluate_keydoor(oracle_stages(scenario_set.stages), scenario_set)
    for result in report.scenarios:
        assert result.success and result.stages_cleared == 4
        assert result.subgoals_reached == result.subgoals_total == 12
        assert result.steps == result.optimal_steps
        assert [stage.goals_given[-2:] for stage in result.stages] == [[s.key, s.door] for s in STAGES]


class _Scripted(StepByStep):
    def __init__(self, grid_map, legs):
        self.grid_map, self.legs = grid_map, list(legs)

    def act(self, position, goal):
        while self.legs and position == self.legs[0]:
            self.legs.pop(0)
        return next_action(self.grid_map, position, self.legs[0] if self.legs else goal)


def test_the_door_with_the_key_ends_the_stage_even_when_a_sub_goal_is_pending():
    stage = STAGES[0]
    scenario_set = parse_keydoor_scenarios(
        {"env": "keydoor", "scenarios": [{"name": "x", "stages": [{"subgoals": [[8, 1], [1, 8]]}] + [{}] * 3}]}
    )

    def controllers(k):
        if k == 0:  # key first, then the door: sub-goals 1 and 2 are never stood on
            return _Scripted(stage.grid_map, [stage.key, stage.door])
        return OracleController(STAGES[k].grid_map)

    result = evaluate_keydoor(controllers, scenario_set).scenarios[0]
    first = result.stages[0]
    assert first.reached == [False, False, True] and tuple(first.path[-1]) == stage.door
    assert result.stages_cleared == 4, "the env moved on, so the run goes on in stage 2"
    assert not result.success and result.subgoals_reached == result.subgoals_total - 2


def test_without_the_key_the_door_is_floor_and_the_run_stops_at_that_stage():
    stage = STAGES[0]
    scenario_set = parse_keydoor_scenarios({"env": "keydoor", "scenarios": [{"name": "x", "stages": [{}] * 4}]})

    class DoorOnly(StepByStep):  # straight to the door, never the key, then pushes against the wall beside it
        def act(self, position, goal):
            return 3 if position == stage.door else next_action(stage.grid_map, position, stage.door)

    def controllers(k):
        return DoorOnly() if k == 0 else OracleController(STAGES[k].grid_map)

    result = evaluate_keydoor(controllers, scenario_set).scenarios[0]
    assert result.stages_cleared == 0 and len(result.stages) == 1 and not result.success


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"env": "keydoor", "scenarios": [{"name": "a", "stages": [{}] * 3}]}, "must list all 4 stages"),
        (
            {"env": "keydoor", "scenarios": [{"name": "a", "stages": [{"subgoals": [[3, 3]]}, {}, {}, {}]}]},
            r"stage 1: scenario 'a/stage 1' \(#0\): field 'subgoals\[0\]': \[3, 3\] is on a wall",
        ),
        (
            {"env": "keydoor", "scenarios": [{"name": "a", "stages": [{"subgoals": [[30, 3]]}, {}, {}, {}]}]},
            "off the 10x10 map",
        ),
        ({"env": "keydoor", "order": "nearest", "scenarios": []}, "unknown key in a key-door file"),
        ({"env": "keydoor", "scenarios": [{"name": "a", "stages": [{"goals": []}, {}, {}, {}]}]}, "only 'subgoals'"),
    ],
)
def test_bad_keydoor_scenario_files_name_the_place(data, match):
    with pytest.raises(InputError, match=match):
        parse_keydoor_scenarios(data, source="f.json")


def test_bad_keydoor_scenario_file_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"env": "keydoor", "scenarios": [{"name": "a", "stages": [{}] * 2}]}))
    assert main(["evaluate", "--oracle", "--scenarios", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must list all 4 stages" in err[0]


def test_train_keydoor_writes_a_run_that_evaluate_steers(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "keydoor", "--out", str(run), "--episodes", "120", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "stages" in out and "wrote" in out
    header = json.loads((run / "config.json").read_text())
    assert header["config"]["task"] == "keydoor" and header["config"]["max_steps"] == 200
    assert len(header["stages"]) == 4
    visits = json.loads((run / "visits.json").read_text())
    assert np.asarray(visits["all"]).shape == (4, 10, 10)
    report = tmp_path / "r.json"
    assert main(["evaluate", str(run), "--scenarios", "keydoor", "--json", str(report)]) == 0
    data = json.loads(report.read_text())
    assert data["order"] == "given" and data["summary"]["n"] == 2
    assert all(len(s["path"][0]) == 3 for s in data["scenarios"]), "key-door paths are [x, y, stage]"
    assert main(["evaluate", str(run), "--scenarios", "grid-26"]) == 2  # a grid file on a key-door run
    assert main(["evaluate", str(run), "--scenarios", "keydoor", "--order", "nearest"]) == 2
    capsys.readouterr()
    # steer takes grid waypoints: a key-door run refuses them in one line, not a shape error from its network
    assert main(["steer", str(run), "--start", "1,1", "--target", "2,2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stage by stage" in err[0]


def test_keydoor_learning_clears_the_first_stage():
    """The paper's agent (no memory), fixed seed, small budget: the policy learns to fetch stage 1's key and pass
    its door in most late training episodes, and the sub-goal network from the last 300 episodes reaches the
    first user sub-goal of stage 1 in both scenarios (an untrained network stands still or wanders off). Whether
    the greedy policy also clears stage 1 after 3,000 episodes is a coin flip per seed (2 of 8 seeds measured),
    so it is not asserted."""
    config = default_config("keydoor").replace(**PAPER_AGENT, episodes=3000, seed=1, subgoal_updates_after=1000)
    result = train(config, TASK)
    assert result.summary["max_stage_reached"] >= 1
    assert result.metrics[-1]["charts/last_stage"] >= 0.9, "late episodes end in stage 2 or later"
    from steerable.methods.paper.controllers import subgoal_stages

    scenario_set = load_keydoor_scenarios("keydoor")
    report = evaluate_keydoor(subgoal_stages(result.nets.subgoal, STAGES), scenario_set)
    for scenario in report.scenarios:
        assert scenario.stages[0].reached[0], scenario.name


def test_trajectories_round_trip_and_damage_is_refused(tmp_path):
    (states, entered, actions), _ = _through_door_one_and_on()
    walks = split_stages(TASK, _episode(states, entered, actions))
    path = tmp_path / "t.safetensors"
    write_walks(path, walks)
    back = read_walks(path)
    assert [w.stage for w in back] == [w.stage for w in walks]
    for a, b in zip(back, walks, strict=True):
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.actions, b.actions)
    path.write_bytes(b"garbage")
    with pytest.raises(InputError, match="corrupt"):
        read_walks(path)


def test_an_interrupted_reproduction_resumes_without_redoing_finished_trials(tmp_path):
    budget = Budget(trials=2, episodes=80, subgoal_updates=20, held_out=4)
    first = reproduce_keydoor(tmp_path / "a", budget=budget, workers=1)
    # Interrupted: trial 0 finished (its result marked, to see that it is read back, not recomputed); trial 1
    # killed after its policy run was saved; in a second folder, killed before anything of trial 1 was saved.
    out = tmp_path / "a"
    done0 = out / "trials" / "trial-0" / "result.json"
    marked = json.loads(done0.read_text())
    marked["marker"] = "finished earlier"
    done0.write_text(json.dumps(marked))
    (out / "trials" / "trial-1" / "result.json").unlink()
    lines: list[str] = []
    resumed = reproduce_keydoor(out, budget=budget, workers=1, resume=True, log=lines.append)
    assert resumed["resumed_trials"] == 1
    assert resumed["trials"][0].get("marker") == "finished earlier"
    assert any("trial 0: finished earlier" in line for line in lines)
    assert _numbers(resumed["trials"][1]) == _numbers(first["trials"][1]), "reusing the saved policy run"

    # Killed while training, after a checkpoint: resumes from it and ends with the same numbers.
    import shutil

    folder = out / "trials" / "trial-1"
    shutil.rmtree(folder)
    config = default_config("keydoor").replace(episodes=budget.episodes, subgoal_updates_after=20, seed=1)
    policy_config, saved = trial_training(config, folder)

    def stop_at_checkpoint(steps, nets):
        return saved.path.exists()

    # As the trial trains (keeping the late episodes' walks), killed after its first checkpoint.
    train(policy_config, TASK, checkpoint=saved, keep_last=LATE_EPISODES, callback=stop_at_checkpoint, callback_every=1)
    assert saved.path.exists() and not (folder / "result.json").exists()
    lines.clear()
    again = reproduce_keydoor(out, budget=budget, workers=1, resume=True, log=lines.append)
    assert _numbers(again["trials"][1]) == _numbers(first["trials"][1]), "resumed mid-training: same numbers"
    assert not saved.path.exists(), "the checkpoint is removed once the trial's policy run is saved"


def test_training_resumed_from_a_checkpoint_ends_with_the_numbers_of_an_uninterrupted_run(tmp_path):
    from steerable.files import read_arrays, write_arrays
    from steerable.methods.paper.checkpoint import STATE_FORMAT, Checkpointing

    config = default_config("keydoor").replace(
        **PAPER_AGENT,
        episodes=300,
        seed=2,
        editing="none",
        subgoal_last_episodes=0,
        subgoal_episode_stride=3,
        log_every=5,
    )
    straight = train(config, TASK, keep_last=40)
    saved = Checkpointing(tmp_path / "state.safetensors", every=120)
    cut = train(
        config, TASK, keep_last=40, checkpoint=saved, callback=lambda s, n: saved.path.exists(), callback_every=1
    )
    assert cut.summary["episodes"] < config.episodes, "stopped right after the first checkpoint, as if killed"
    resumed = train(config, TASK, keep_last=40, checkpoint=saved)
    for name, module in straight.nets.modules().items():
        for key, value in module.state_dict().items():
            assert torch.equal(value, resumed.nets.modules()[name].state_dict()[key]), (name, key)
    untimed = [{k: v for k, v in row.items() if k != "charts/sps"} for row in straight.metrics]
    np.testing.assert_equal(untimed, [{k: v for k, v in row.items() if k != "charts/sps"} for row in resumed.metrics])
    for a, b in (
        (straight.trajectories, resumed.trajectories),
        (straight.last_trajectories, resumed.last_trajectories),
    ):
        assert len(a) == len(b) and all(np.array_equal(x.positions, y.positions) for x, y in zip(a, b, strict=True))
    untimed_summary = {k: v for k, v in straight.summary.items() if "second" not in k}
    assert untimed_summary == {k: v for k, v in resumed.summary.items() if "second" not in k}
    saved.path.write_bytes(b"damaged")
    with pytest.raises(InputError, match="corrupt"):
        train(config, TASK, checkpoint=saved)
    with pytest.raises(InputError, match="another config"):
        saved.path.unlink()
        train(config, TASK, checkpoint=saved, callback=lambda s, n: saved.path.exists(), callback_every=1)
        train(config.replace(seed=3), TASK, checkpoint=saved)
    arrays, meta = read_arrays(saved.path, kind=STATE_FORMAT)  # as an older version wrote it: one more optimizer group
    arrays["adam/m2"], arrays["adam/v2"] = arrays["adam/m1"][:5], arrays["adam/v1"][:5]
    adam = {**meta["adam"], "steps": [*meta["adam"]["steps"], 1]}
    write_arrays(saved.path, arrays, {**meta, "adam": adam}, kind=STATE_FORMAT)
    with pytest.raises(InputError, match="another steerable version"):
        train(config, TASK, checkpoint=saved)
    del meta["layout"]  # as versions before the loop's pieces wrote it
    write_arrays(saved.path, arrays, meta, kind=STATE_FORMAT)
    with pytest.raises(InputError, match="another steerable version"):
        train(config, TASK, checkpoint=saved)


def _numbers(trial):
    return (
        trial["train"]["env_steps"],
        trial["train"]["max_stage_reached"],
        trial["greedy_policy"],
        {name: v["evaluation"]["summary"] for name, v in trial["variants"].items()},
    )


def test_reproduce_keydoor_refuses_an_existing_folder_without_resume_or_force(tmp_path, capsys):
    (tmp_path / "trials").mkdir()
    assert main(["reproduce", "keydoor", "--out", str(tmp_path)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["reproduce", "grid", "--out", str(tmp_path / "g"), "--trials", "2"]) == 2
    assert main(["reproduce", "keydoor", "--out", str(tmp_path / "k"), "--seeds", "2", "--trials", "3"]) == 2


def test_the_wall_mask_never_chooses_a_move_into_a_wall():
    from steerable.methods.paper.controllers import SubgoalController

    class PrefersUp(torch.nn.Module):  # logits: up strongly, then down, left, right
        def forward(self, features):
            return torch.tensor([[5.0, 1.0, 0.5, 0.0]]).expand(len(features), 4), torch.zeros(len(features))

    grid_map = STAGES[0].grid_map
    below_wall = (4, 4)  # (4, 3) is wall
    assert grid_map.step(below_wall, 0)[0] == below_wall
    plain = SubgoalController(PrefersUp(), grid_map, stage=0, num_stages=4)
    masked = SubgoalController(PrefersUp(), grid_map, stage=0, num_stages=4, mask_walls=True)
    assert plain.act(below_wall, (1, 1)) == 0, "unmasked: pushes into the wall"
    assert masked.act(below_wall, (1, 1)) == 1, "masked: the best move that moves"
    assert masked.act((1, 2), (1, 1)) == 0, "where up is free the mask changes nothing"
