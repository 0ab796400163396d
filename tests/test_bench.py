"""The benchmark's plumbing (the numbers themselves live in BENCHMARKS.md, never in a test)."""

import json

from steerable.bench import bench_markdown, env_limit, forward_limit, machine, write_bench


def test_limits_measure_something():
    assert env_limit(num_envs=4, seconds=0.05) > 1000
    assert forward_limit(num_envs=4, hidden=16, seconds=0.05) > 1000


def test_bench_files_have_the_contract_keys(tmp_path):
    results = {
        "quick": True,
        "machine": machine(),
        "throughput": {"steerable": 1.0, "steerable_end_to_end": 1.0, "env_limit": 2.0, "forward_limit": 3.0},
        "training": {"episodes": 1.0, "env_steps": 2.0, "train_seconds": 0.5},
        "memory": {"peak_rss_mib_train_grid": 100.0},
        "seconds": 1.0,
    }
    md = write_bench(results, tmp_path, command="steerable bench --out X --quick")
    data = json.loads((tmp_path / "bench.json").read_text())
    assert {"steerable", "env_limit", "forward_limit"} <= set(data["throughput"])
    assert md.read_text() == bench_markdown(results, command="steerable bench --out X --quick")
    assert "`steerable bench --out X --quick`" in md.read_text()
