"""KeyDoor-v0's rules on a hand-made two-stage map, played move by move; the shipped stages are clearable."""

import numpy as np
import pytest

from steerable.envs.keydoor import KeyDoorEnv
from steerable.errors import InputError
from steerable.maps.grid_map import Actions
from steerable.maps.stages import default_stages, parse_stages
from steerable.planning.bfs import UNREACHABLE, distance_field

U, D, L, R = Actions.UP, Actions.DOWN, Actions.LEFT, Actions.RIGHT
# Stage 1: S K P D in a row. Stage 2: start at the left, door first, key last.
TWO = "SKPD.\n.....\n\nS.DK#\n...P."


def _play(env, actions):
    out = []
    for a in actions:
        _, reward, terminated, _, info = env.step(a)
        out.append((reward, terminated, info["stage"], info["has_key"], info["position"]))
    return out


def test_key_once_penalty_each_entry_door_with_key_next_stage():
    env = KeyDoorEnv(stages=TWO)
    obs, info = env.reset(seed=0)
    assert obs.tolist() == [0.0, 0.0, 0.0, 0.0] and info["stage"] == 0
    steps = _play(env, [R, L, R, R, L, R, R])
    assert steps == [
        (10.0, False, 0, True, (1, 0)),  # key: +10, held
        (0.0, False, 0, True, (0, 0)),
        (0.0, False, 0, True, (1, 0)),  # the key again: nothing (once per stage)
        (-10.0, False, 0, True, (2, 0)),  # penalty
        (0.0, False, 0, True, (1, 0)),
        (-10.0, False, 0, True, (2, 0)),  # penalty on every entry
        (100.0, False, 1, False, (0, 0)),  # door with the key: next stage, at its start, no key
    ]
    assert env._obs().tolist() == [0.0, 0.0, 1.0, 0.0]


def test_door_without_key_is_floor_and_the_last_door_ends_the_episode():
    env = KeyDoorEnv(stages=TWO)
    env.reset(options={"stage": 1})
    steps = _play(env, [R, R, R, L])
    assert steps == [
        (0.0, False, 1, False, (1, 0)),
        (0.0, False, 1, False, (2, 0)),  # the door without the key: an ordinary cell
        (10.0, False, 1, True, (3, 0)),
        (100.0, True, 1, True, (2, 0)),  # the fourth (here: last) door ends the episode
    ]


def test_wall_bumps_are_not_entries_and_leaving_ends_the_episode():
    env = KeyDoorEnv(stages="S.#\n.PK\n..D")
    env.reset()
    assert _play(env, [R, R]) == [(0.0, False, 0, False, (1, 0)), (0.0, False, 0, False, (1, 0))]
    env.reset()
    assert _play(env, [D, R, U]) == [
        (0.0, False, 0, False, (0, 1)),
        (-10.0, False, 0, False, (1, 1)),
        (0.0, False, 0, False, (1, 0)),
    ]
    env.reset()
    _, reward, terminated, _, info = env.step(L)
    assert (reward, terminated, info["left_grid"]) == (0.0, True, True)


def test_truncation():
    env = KeyDoorEnv(stages=TWO, max_steps=2)
    env.reset()
    assert [env.step(a)[3] for a in (D, U)] == [False, True]


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("S.D\n.P.", "exactly one K"), ("SKPD\n....\n\nSKPD.\n.....", "same size"), ("SKPDx", "'x'"), ("", "no stages")],
)
def test_bad_maps_are_refused(text, fragment):
    with pytest.raises(InputError, match=fragment):
        parse_stages(text)


def test_shipped_stages_are_clearable_with_the_key_off_the_direct_route():
    stages = default_stages()
    assert len(stages) == 4
    for k, stage in enumerate(stages):
        from_start = distance_field(stage.grid_map, stage.start)
        from_key = distance_field(stage.grid_map, stage.key)
        key_x, key_y = stage.key
        door_x, door_y = stage.door
        assert from_start[key_y, key_x] != UNREACHABLE and from_key[door_y, door_x] != UNREACHABLE, k
        detour = from_start[key_y, key_x] + from_key[door_y, door_x] - from_start[door_y, door_x]
        assert detour >= 4, f"stage {k + 1}: the key is only {detour} steps off the direct route"
        px, py = stage.penalty
        assert abs(px - key_x) + abs(py - key_y) <= 2, f"stage {k + 1}: the penalty is not near the key"


def test_default_env_observation_and_render():
    env = KeyDoorEnv(render_mode="ansi")
    obs, _ = env.reset(seed=1)
    assert obs.shape == (4,) and obs[2] == 0.0 and obs[3] == 0.0
    text = env.render()
    assert text.count("A") == 1 and "K" in text and "P" in text and "D" in text
    assert np.asarray(KeyDoorEnv(render_mode="rgb_array").reset()[0]).shape == (4,)
