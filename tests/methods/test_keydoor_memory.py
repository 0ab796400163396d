"""Key-door in every trial: ours explores with memory over (cell, stage, key), D_s holds every walk that taught
the memory something, and the sub-goal network (the ``paths`` objective, told when the key is held) steers
every stage whatever the policy network learned; the oracle it is held to goes round the door once the key is
held."""

import numpy as np
import pytest

from steerable.agent.belief import BLOCKED, ENDED, UNTRIED, remember
from steerable.config import default_config
from steerable.envs.vector import keydoor_task
from steerable.errors import InputError
from steerable.evaluation.controllers import OracleController
from steerable.evaluation.protocol import evaluate_keydoor, run_keydoor_scenario
from steerable.evaluation.random_scenarios import random_keydoor_scenarios
from steerable.evaluation.scenarios import load_keydoor_scenarios
from steerable.experiments.keydoor import PAPER_AGENT
from steerable.maps.stages import default_stages, parse_stages
from steerable.methods.paper.controllers import subgoal_stages
from steerable.methods.paper.train import train
from steerable.planning.bfs import distance_field
from steerable.subgoals.walks import Trajectory, pack_walks, unpack_walks

STAGES = default_stages()
TASK = keydoor_task(STAGES)

SMALL = """
######
#S...#
#.##.#
#K#..#
#P..D#
######

######
#D..S#
#.#..#
#.##.#
#.K.P#
######
"""
"""Two 6 x 6 stages, each key in a pocket off the way from the start to the door."""


def _ours(stages=STAGES, **changes):
    config = default_config("keydoor").replace(seed=0, episodes=3000, **changes)
    return train(config, keydoor_task(stages))


def test_remember_writes_the_move_back_only_within_a_state_group():
    known = np.full((6, 4), UNTRIED, dtype=np.int64)
    states, actions, entered = np.array([0, 1]), np.array([3, 3]), np.array([1, 5])  # 1 -> 5 changes group
    remember(known, states, actions, entered, np.array([False, False]), np.array([True, False]))
    assert known[0, 3] == 1 and known[1, 2] == 0, "a move within a group tells the move back"
    assert known[1, 3] == 5 and known[5, 2] == UNTRIED, "taking the key is not undone by stepping back"
    remember(known, np.array([5]), np.array([0]), np.array([5]), np.array([True]))
    assert known[5, 0] == BLOCKED


def test_memory_reaches_every_stage_and_stops_when_nothing_is_left_to_try():
    result = _ours(editing="none")
    steps = result.summary["stage_first_steps"]
    assert all(s is not None for s in steps) and steps == sorted(steps), steps
    assert result.summary["episodes"] < 3000, "training ends once no move is left to try"
    assert (result.transitions != UNTRIED).all(axis=1)[result.first_visit >= 0].all()
    last_door = TASK.next_state[TASK.success]  # the state the last door leads to: never acted from
    assert (result.transitions[np.unique(last_door)] == ENDED).all()
    # every walk that tried a move the memory had not is behind D_s, beside every 10th episode
    assert len(result.trajectories) > result.summary["episodes"] // 10 * 4
    assert result.summary["policy_greedy_stages_cleared"] < 4, "the policy network is not what steers"


def test_ours_steers_both_shipped_scenarios_and_held_out_ones_while_its_policy_clears_nothing():
    """`train keydoor`'s defaults at --episodes 3000: the walks reach every stage whatever the policy does, and
    the sub-goal network learned from them steers every sub-goal, key and door in order."""
    result = _ours()
    assert result.summary["policy_greedy_stages_cleared"] < 4
    controllers = subgoal_stages(result.nets.subgoal, STAGES)
    shipped = evaluate_keydoor(controllers, load_keydoor_scenarios("keydoor", stages=STAGES))
    assert [s.stages_cleared for s in shipped.scenarios] == [4, 4]
    assert shipped.summary.success_rate == 1.0 and shipped.summary.mean_optimal_ratio <= 1.02
    held = evaluate_keydoor(controllers, random_keydoor_scenarios(STAGES, count=40, seed=5))
    assert held.summary.success_rate >= 0.975 and held.summary.mean_optimal_ratio <= 1.03


def test_a_small_layout_is_learned_end_to_end():
    stages = parse_stages(SMALL)
    result = _ours(stages)
    controllers = subgoal_stages(result.nets.subgoal, stages)
    held = evaluate_keydoor(controllers, random_keydoor_scenarios(stages, count=20, seed=3, subgoals=(1, 2)))
    assert held.summary.success_rate >= 0.95, held.summary


def test_the_paper_agent_with_few_episodes_never_reaches_the_last_stage():
    """What ours fixes: the paper's agent's walks reach a stage only where its policy got there."""
    config = default_config("keydoor").replace(**PAPER_AGENT, seed=0, episodes=300, editing="none")
    steps = train(config, TASK).summary["stage_first_steps"]
    assert steps[-1] is None, steps


def test_the_oracle_goes_round_the_door_once_the_key_is_held():
    """Stage 4 of held-out scenario 33 (seed 1000): the key is stood on early, on the way to a sub-goal, and the
    shortest way to the next sub-goal runs through the door, which now ends the stage."""
    scenario = next(s for s in random_keydoor_scenarios(STAGES, count=40, seed=1000).scenarios if s.name == "random-33")
    result = run_keydoor_scenario(lambda k: OracleController(STAGES[k].grid_map), scenario, STAGES)
    assert result.success and result.stages_cleared == 4
    last = result.stages[3]
    door = STAGES[3].door
    assert [tuple(p) for p in last.path].count(door) == 1 and tuple(last.path[-1]) == door
    # it is longer than the shortest way that crosses the door
    goal = scenario.stages[3].subgoals[2]
    field = distance_field(STAGES[3].grid_map, goal)
    assert last.steps > field[STAGES[3].start[1], STAGES[3].start[0]]


def test_walks_keep_whether_they_cleared_their_stage():
    walks = [Trajectory(np.zeros((2, 2), np.int64), np.zeros(1, np.int64), False, 1, True)]
    walks.append(walks[0]._replace(cleared=False))
    assert [w.cleared for w in unpack_walks(pack_walks(walks))] == [True, False]
    arrays = pack_walks(walks)
    del arrays["cleared"]  # a file written before walks said so
    assert [w.cleared for w in unpack_walks(arrays)] == [False, False]


def test_novel_episodes_need_the_memory():
    with pytest.raises(InputError, match="needs explore_memory"):
        default_config("keydoor").replace(explore_memory=False, stop_when_explored=False)
