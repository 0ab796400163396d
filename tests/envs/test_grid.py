import gymnasium as gym
import numpy as np
import pytest

import steerable  # noqa: F401
from steerable.envs import GRID
from steerable.envs.grid import GridEnv
from steerable.errors import InputError
from steerable.maps.grid_map import Actions, GridMap


def test_defaults_match_spec():
    env = gym.make("steerable/Grid-v0").unwrapped
    obs, info = env.reset(seed=0)
    assert (env.grid_map.width, env.grid_map.height) == (20, 20)
    assert info["position"] == (19, 19) and env.target == (0, 0)
    assert obs.dtype == np.float32 and obs.tolist() == [1.0, 1.0]
    assert env.max_steps == 200 and env.goal_reward == 30.0
    assert not env.grid_map.walls


def test_actions_move_as_spec_says():
    env = GridEnv()
    env.reset(options={"start": [5, 5]})
    expected = {Actions.UP: (5, 4), Actions.DOWN: (5, 6), Actions.LEFT: (4, 5), Actions.RIGHT: (6, 5)}
    for action, pos in expected.items():
        env.reset(options={"start": [5, 5]})
        obs, reward, terminated, truncated, info = env.step(action)
        assert info["position"] == pos
        assert obs.tolist() == pytest.approx([pos[0] / 19, pos[1] / 19])
        assert (reward, terminated, truncated) == (0.0, False, False)


def test_reaching_the_target_pays_30_and_terminates():
    env = GridEnv()
    env.reset(options={"start": [1, 0]})
    _, reward, terminated, truncated, info = env.step(Actions.LEFT)
    assert (reward, terminated, truncated, info["is_success"]) == (30.0, True, False, True)


@pytest.mark.parametrize(
    ("start", "action"),
    [((0, 5), Actions.LEFT), ((19, 5), Actions.RIGHT), ((5, 0), Actions.UP), ((5, 19), Actions.DOWN)],
)
def test_leaving_the_grid_terminates_with_zero(start, action):
    env = GridEnv()
    env.reset(options={"start": start})
    obs, reward, terminated, truncated, info = env.step(action)
    assert (reward, terminated, truncated, info["left_grid"]) == (0.0, True, False, True)
    assert info["position"] == start and env.observation_space.contains(obs)


def test_wall_bump_stays_put():
    env = GridEnv(grid_map=["S#G", "..."])
    env.reset()
    _, reward, terminated, _, info = env.step(Actions.RIGHT)
    assert info["position"] == (0, 0) and not terminated and not info["left_grid"] and reward == 0.0


def test_truncation_after_max_steps():
    env = GridEnv(max_steps=3)
    env.reset(options={"start": [10, 10]})
    flags = [env.step(a)[2:4] for a in (Actions.UP, Actions.DOWN, Actions.UP)]
    assert flags == [(False, False), (False, False), (False, True)]


def test_ascii_map_with_walls_and_marks():
    env = GridEnv(grid_map=["S..#", "..##", "...G"])
    obs, info = env.reset()
    assert info["position"] == (0, 0) and env.target == (3, 2)
    assert env.grid_map.walls == frozenset({(3, 0), (2, 1), (3, 1)})
    assert obs.tolist() == [0.0, 0.0]
    text = GridEnv(grid_map=["S..#", "..##", "...G"], render_mode="ansi")
    text.reset()
    assert text.render() == "A..#\n..##\n...G\n"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"grid_map": ["S..", ".."]}, "row 1 has 2 cells"),
        ({"grid_map": ["S.x", "..G"]}, "'x'"),
        ({"grid_map": ["...", "..."]}, "needs a start"),
        ({"grid_map": ["SS.", "..G"]}, "at most one S"),
        ({"start": (20, 3)}, "off the map"),
        ({"grid_map": ["S#G"], "target": (1, 0)}, "on a wall"),
        ({"max_steps": 0}, "max_steps"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_construction_is_a_clear_input_error(kwargs, message):
    with pytest.raises(InputError, match=message):
        GridEnv(**kwargs)


def test_reset_option_off_the_map_is_refused():
    env = GridEnv()
    with pytest.raises(InputError, match="off the map"):
        env.reset(options={"start": [20, 0]})


def test_map_round_trips_through_rows():
    rows = ["S.#.", "....", ".#.G"]
    grid_map = GridMap.from_rows(rows)
    assert grid_map.to_rows() == rows
    assert GridMap.from_rows(grid_map.to_rows(marks=False)).same_layout(grid_map)
    assert not grid_map.same_layout(GridMap.open(4, 3))


def test_default_table_is_the_single_source():
    env = GridEnv()
    assert (env.grid_map.width, env.grid_map.height, env.start, env.target) == (
        GRID.width,
        GRID.height,
        GRID.start,
        GRID.target,
    )
