import numpy as np
import pytest

from steerable.envs import GridEnv
from steerable.envs.keydoor import KeyDoorEnv
from steerable.envs.vector import VectorTask, grid_task, keydoor_task
from steerable.maps.grid_map import GridMap


def _position(task, state):
    cell = int(task.cell_of(state))
    return cell % task.grid_map.width, cell // task.grid_map.width


@pytest.mark.parametrize("name", ["grid", "keydoor"])
def test_vector_task_matches_its_env_move_for_move(name):
    if name == "grid":
        grid_map = GridMap.from_rows(["S.#..", ".....", "..#.G", "....."])
        task = grid_task(grid_map, 30.0)

        def make():
            return GridEnv(grid_map=grid_map, max_steps=12)

        max_steps = 12
    else:
        task = keydoor_task()
        max_steps = 400

        def make():
            return KeyDoorEnv(max_steps=max_steps)

    venv = VectorTask(task, num_envs=3, max_steps=max_steps)
    envs = [make() for _ in range(3)]
    for env in envs:
        env.reset()
    rng = np.random.default_rng(0)
    venv.reset()
    checked_stage_change = False
    for _ in range(3000):
        actions = rng.integers(4, size=3)
        out = venv.step(actions)
        for i, env in enumerate(envs):
            obs, reward, terminated, truncated, info = env.step(actions[i])
            assert _position(task, out.states[i]) == info["position"]
            np.testing.assert_array_equal(task.obs[out.states[i]], obs)
            assert int(task.stage_of(out.states[i])) == info.get("stage", 0)
            checked_stage_change |= info.get("stage", 0) > 0
            assert (out.rewards[i], out.terminated[i], out.truncated[i], out.left_grid[i]) == (
                reward,
                terminated,
                truncated,
                info["left_grid"],
            )
            if terminated or truncated:
                env.reset()
                assert venv.states[i] == venv.start_state
    if name == "keydoor":
        assert checked_stage_change, "random walks should clear stage 1 at least once in 3000 steps"


def test_keydoor_task_door_step_enters_the_door_and_lands_on_the_next_start():
    task = keydoor_task()
    env = KeyDoorEnv()
    stage = env.stages[0]
    width = task.grid_map.width
    door = stage.door
    # Stand left of the door holding the key (group 1 = stage 0 with key) and step right.
    state = 1 * task.num_cells + door[1] * width + door[0] - 1
    action = 3
    assert task.entered[state, action] == door[1] * width + door[0]
    nxt = task.next_state[state, action]
    assert int(task.stage_of(nxt)) == 1
    assert _position(task, nxt) == env.stages[1].start
    assert task.reward[state, action] == 100.0
    # Without the key the door is floor.
    assert int(task.stage_of(task.next_state[state - task.num_cells, action])) == 0


@pytest.mark.parametrize("kind", ["obs", "one_hot", "state"])
def test_rnd_inputs_tell_the_states_apart_as_documented(kind):
    from steerable.agent.networks import rnd_input
    from steerable.config import default_config

    task = keydoor_task()
    x = rnd_input(default_config("keydoor").replace(rnd_input=kind), task)
    assert len(x) == task.num_states and len(np.unique(x, axis=0)) == task.num_states, "no two states alike"
    if kind == "state":
        assert (x.sum(1) == 1).all() and x.shape[1] == task.num_states, "one state, one column"
    if kind == "one_hot":
        assert (x.sum(1) == 3).all(), "its column, its row and its stage with the key"
