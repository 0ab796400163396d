import numpy as np

from steerable.envs import GridEnv, GridMap
from steerable.envs.vector import VectorGrid


def test_vector_grid_matches_grid_env_move_for_move():
    grid_map = GridMap.from_rows(["S.#..", ".....", "..#.G", "....."])
    venv = VectorGrid(grid_map, num_envs=3, max_steps=12, goal_reward=30.0)
    envs = [GridEnv(grid_map=grid_map, max_steps=12) for _ in range(3)]
    for env in envs:
        env.reset()
    rng = np.random.default_rng(0)
    venv.reset()
    for _ in range(300):
        actions = rng.integers(4, size=3)
        out = venv.step(actions)
        for i, env in enumerate(envs):
            _, reward, terminated, truncated, info = env.step(actions[i])
            x, y = info["position"]
            assert out.cells[i] == y * grid_map.width + x
            assert (out.rewards[i], out.terminated[i], out.truncated[i], out.left_grid[i]) == (
                reward,
                terminated,
                truncated,
                info["left_grid"],
            )
            if terminated or truncated:
                env.reset()
                assert venv.cells[i] == venv.start_cell
