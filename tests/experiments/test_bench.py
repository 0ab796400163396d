"""The benchmark's plumbing (the numbers themselves live in BENCHMARKS.md, never in a test)."""

import json

from steerable.experiments.bench import bench_markdown, env_limit, forward_limit, machine, write_bench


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
            "steerable": {
                "reached": True,
                "env_steps": 100,
                "seconds": 1.0,
                "success_rate": 1.0,
                "mean_optimal_ratio": 1.0,
                "checks": [],
            },
            "sb3_dqn_her": {
                "reached": False,
                "env_steps": 60,
                "seconds": 45.0,
                "success_rate": 0.0,
                "mean_optimal_ratio": None,
                "checks": [],
            },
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
    assert "| ours / A2C, round by round | 0.45, 0.48, 0.63 |" in text
    assert "the median of 3 rounds" in text and "policy network 0.3 s, editing 0.1 s, 0.5 s in all" in text
    assert "not reached within 45 s" in text and "1.0 s, 100 env steps, steps/optimal 1.000" in text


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
