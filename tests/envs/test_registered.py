"""Every registered env: Gymnasium's checker, seeded determinism, render modes, pickling."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import steerable  # noqa: F401  (registers the envs)
from steerable.envs import ENVS

ENV_IDS = [entry.id for entry in ENVS]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env(env_id):
    env = gym.make(env_id).unwrapped
    check_env(env, skip_render_check=False)


def _rollout(env_id, seed, steps=300):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append((obs, reward, terminated, truncated, info["position"]))
        if terminated or truncated:
            obs, _ = env.reset()
            trace.append(obs)
    return trace


def _flatten(trace):
    out = []
    for item in trace:
        for part in item if isinstance(item, tuple) else (item,):
            if isinstance(part, dict):
                out.extend(np.asarray(v).tolist() for _, v in sorted(part.items()))
            else:
                out.append(np.asarray(part).tolist())
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_rollout_is_deterministic(env_id):
    assert _flatten(_rollout(env_id, 3)) == _flatten(_rollout(env_id, 3))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_modes(env_id):
    for mode in ("rgb_array", "ansi"):
        env = gym.make(env_id, render_mode=mode)
        env.reset(seed=0)
        frame = env.render()
        if mode == "rgb_array":
            assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
            assert frame.shape[0] > 0 and frame.shape[1] > 0
        else:
            rows = frame.strip("\n").split("\n")
            assert frame.count("A") == 1 and len(rows) >= 1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip_keeps_state(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=5)
    env.step(0)
    clone = pickle.loads(pickle.dumps(env))
    for action in (2, 2, 0):
        a = env.step(action)
        b = clone.step(action)
        assert _flatten([a]) == _flatten([b])


def test_import_steerable_first_registers_when_gymnasium_is_imported():
    """``import steerable`` loads no Gymnasium (the CLI's steering never makes an env), and the ids are there
    the moment Gymnasium is imported after it."""
    import subprocess
    import sys

    code = (
        "import sys, steerable, steerable.cli, steerable.evaluation.steering\n"
        "assert 'gymnasium' not in sys.modules, 'steering imported gymnasium'\n"
        "import gymnasium as gym\n"
        "env = gym.make('steerable/KeyDoor-v0')\n"
        "print(sorted(k for k in gym.registry if k.startswith('steerable/')), env.reset(seed=0)[0].shape)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    ids = sorted(entry.id for entry in ENVS)
    assert done.stdout.startswith(str(ids))
