"""The benchmark's plumbing (the numbers themselves live in BENCHMARKS.md, never in a test)."""

import json

from steerable.bench.run import write_bench
from steerable.bench.tables import bench_markdown
from steerable.bench.throughput import env_limit, forward_limit
from steerable.machine import machine


def test_limits_measure_something():
    assert env_limit(num_envs=4, seconds=0.05) > 1000
    assert forward_limit(num_envs=4, hidden=16, seconds=0.05) > 1000


def test_bench_files_have_the_contract_keys(tmp_path):
    results = {
        "quick": True,
        "machine": machine(),
        "throughput": {
            "steerable": 1.0,
            "steerable_end_to_end": 1.0,
            "sb3_a2c": 2.0,
            "sb3_ppo": 0.5,
            "env_limit": 2.0,
            "forward_limit": 3.0,
        },
        "ratios": {"steerable_over_sb3_a2c": 0.5, "steerable_over_sb3_ppo": 2.0},
        "throughput_rounds": {"steerable": [0.9, 1.0, 1.2], "sb3_a2c": [2.0, 2.1, 1.9]},
        "training": {
            "episodes": 1.0,
            "env_steps": 2.0,
            "policy_seconds": 0.3,
            "edit_seconds": 0.1,
            "train_seconds": 0.5,
        },
        "time_to_steer": {
            "threshold": 0.95,
            "cap_seconds": 45.0,
            "check_every": 10240,
            "held_out": {"count": 40, "seed": 1000},
            "search": {
                "cap_seconds": 15.0,
                "base": {"learning_rate": 0.001},
                "runs": [
                    {
                        "change": {},
                        "grid-26": {
                            "reached": False,
                            "env_steps": 20480,
                            "seconds": 15.0,
                            "success_rate": 0.31,
                            "mean_optimal_ratio": None,
                        },
                    },
                    {
                        "change": {"learning_rate": 0.002},
                        "grid-26": {
                            "reached": True,
                            "env_steps": 10240,
                            "seconds": 9.5,
                            "success_rate": 0.96,
                            "mean_optimal_ratio": 1.0,
                        },
                    },
                ],
                "best": {"learning_rate": 0.002},
            },
            "steerable": {
                "summary": {
                    "grid-26": {
                        "reached_seeds": 3,
                        "seeds": 3,
                        "seconds": {"median": 1.0, "min": 0.8, "max": 1.5},
                        "env_steps": {"median": 10240, "min": 10240, "max": 20480},
                        "best_success_rates": [1.0, 1.0, 1.0],
                    },
                },
                "runs": [{}, {}, {}],
            },
            "sb3_dqn_her": {
                "summary": {
                    "grid-26": {
                        "reached_seeds": 0,
                        "seeds": 3,
                        "seconds": None,
                        "env_steps": None,
                        "best_success_rates": [0.5, 0.25, 0.75],
                    },
                },
                "runs": [{}, {}, {}],
            },
        },
        "updates": {
            "rounds": 3,
            "implementations": {
                "numpy": {
                    "seconds_per_update": 0.001,
                    "warmup_seconds": 0.1,
                    "over_numpy": 1.0,
                    "projected_loop_seconds": 10.0,
                    "loop_over_numpy": 1.0,
                },
                "torch_eager": {
                    "seconds_per_update": 0.003,
                    "warmup_seconds": 0.2,
                    "over_numpy": 3.0,
                    "projected_loop_seconds": 16.0,
                    "loop_over_numpy": 1.6,
                },
            },
            "loop": {"policy_seconds": 10.0, "updates": 3000},
        },
        "memory": {"peak_rss_mib_train_grid": 100.0},
        "seconds": 1.0,
    }
    md = write_bench(results, tmp_path, command="steerable bench --out X --quick")
    data = json.loads((tmp_path / "bench.json").read_text())
    assert {"steerable", "sb3_a2c", "sb3_ppo", "env_limit", "forward_limit"} <= set(data["throughput"])
    assert {"steerable", "sb3_dqn_her"} <= set(data["time_to_steer"])
    text = md.read_text()
    assert text == bench_markdown(results, command="steerable bench --out X --quick")
    assert "`steerable bench --out X --quick`" in text and "(ours / A2C: 0.50)" in text
    assert "| ours / A2C, Python env (DummyVecEnv), round by round | 0.45, 0.48, 0.63 |" in text
    assert "the median of 3 rounds" in text and "policy network 0.3 s, editing 0.1 s, 0.5 s in all" in text
    assert "grid-26: Stable-Baselines3 DQN + HER (the search's best settings) | 0 of 3 seeds within 45 s (best " in text
    assert "3 of 3 seeds; median 1.0 s (0.8-1.5), 10,240 env steps (10,240-20,480)" in text
    assert "| learning_rate 0.002 | 0.96 at 10,240 env steps, 9.5 s |" in text
    assert "| (the base) | not reached (best 0.31 at 20,480 env steps) |" in text
    assert "torch eager | 3.00 ms (3.00 x numpy); the training loop with it: 16.0 s (1.60 x numpy's) |" in text
    assert "the closest, torch eager, makes the loop 1.60 x as long), so the hand-written passes stay." in text


def test_bench_without_its_extra_is_one_line_naming_the_extra(tmp_path, capsys, monkeypatch):
    import importlib.util

    from steerable.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "stable_baselines3" else real(name, *a)
    )
    assert main(["bench", "--out", str(tmp_path / "b"), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "'.[bench]'" in err and "stable_baselines3" in err
    assert not (tmp_path / "b").exists()
