"""Write BENCHMARKS.md from a bench.json (default: results/bench/bench.json, the latest full run)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from steerable.bench.tables import bench_markdown

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ROOT / "results" / "bench" / "bench.json"
WEB = ROOT / "results" / "bench" / "web.json"
SWEEP = ROOT / "results" / "bench" / "sweep.json"
PLANNING = ROOT / "results" / "bench" / "planning.json"
EVALUATE = ROOT / "results" / "bench" / "evaluate.json"
WEIGHTED = ROOT / "results" / "bench" / "weighted.json"
ASTAR_HISTORY = ROOT / "results" / "bench" / "astar_history.md"
"""Written by hand, not by a benchmark: how the A* got fast, with the figures measured along the way."""

HEADER = """Rerun on your machine: `pip install -e '.[bench]'` (the peers, Stable-Baselines3), then
`steerable bench --out DIR` (about {minutes} minutes here; `--quick` about 5), then copy
`DIR/bench.json` to `results/bench/bench.json` and run `make benchmarks` to rewrite this file from it.

"""


def render(source: Path = SOURCE) -> str:
    results = json.loads(source.read_text())
    header = HEADER.format(minutes=round(results["seconds"] / 60))
    text = bench_markdown(results, command="steerable bench --out DIR").replace("\n\n", "\n\n" + header, 1)
    text += web_markdown(json.loads(WEB.read_text())) if WEB.exists() else ""
    text += sweep_markdown(json.loads(SWEEP.read_text())) if SWEEP.exists() else ""
    text += planning_markdown(json.loads(PLANNING.read_text())) if PLANNING.exists() else ""
    text += evaluate_markdown(json.loads(EVALUATE.read_text())) if EVALUATE.exists() else ""
    text += weighted_markdown(json.loads(WEIGHTED.read_text())) if WEIGHTED.exists() else ""
    return text + ("\n" + ASTAR_HISTORY.read_text() if ASTAR_HISTORY.exists() else "")


def _mb(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def evaluate_markdown(bench: dict) -> str:
    """`steerable evaluate --scen` as a whole on 1024 x 1024 maps (results/bench/evaluate.json, from
    `python scripts/evaluate_bench.py`)."""
    m = bench["machine"]
    side = bench["side"]
    lines = [
        "",
        f"## `steerable evaluate --scen` as a whole, {side} x {side}",
        "",
        f"Command: `{bench['command']}` ({m['cpus']} CPUs, Python {m['python']}). Four {side} x {side} maps built "
        "by the script (random obstacles at 20%; maze512-32-0, 32room_000 and Berlin_1_256 tiled), 100 random "
        "queries each with their 8-move optimum from our A*. Each `train maps` run (seed 0) steers a whole file "
        "in a fresh process: ms a query is the process's wall time over the queries (start-up, map, move model, "
        "queries, yardstick, JSON); start-up is a one-query process's; a further query is the difference over "
        "the other 99. pyastar2d plans the same queries in one process, its weights made once per map (its 8 "
        "moves cut corners and cost 1 a diagonal: not the benchmark's, so with 8 moves the ratio sets our problem "
        "against an easier one; its 4 are the same problem). Peak memory: the whole process's "
        "resident peak, and a one-query process's on the same map"
        + (
            f"; on a 32 x 32 map the process peaks at {max(bench['baseline_peak_mb'].values()):.0f} MB (Python, numpy, "
            "numba: steering a `train maps` run imports no torch), so the rest is the map's"
            if bench.get("baseline_peak_mb") and None not in bench["baseline_peak_mb"].values()
            else ""
        )
        + ".",
        "",
        "| map | moves | ms a query, whole | start-up s | ms a further query | pyastar2d ms a query | whole / "
        "pyastar2d | further / pyastar2d | peak MB (one query) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for family, e in bench["maps"].items():
        for moves in (4, 8):
            theirs = e[f"pyastar2d_ms_{moves}"]
            lines.append(
                f"| {family} | {moves} | {e[f'whole_ms_{moves}']:.1f} | {e[f'start_up_s_{moves}']:.2f} | "
                f"{e[f'marginal_ms_{moves}']:.1f} | {theirs:.1f} | {e[f'whole_ms_{moves}'] / theirs:.1f} x | "
                f"{e[f'marginal_ms_{moves}'] / theirs:.1f} x | {_mb(e[f'peak_mb_{moves}'])} "
                f"({_mb(e[f'start_up_peak_mb_{moves}'])}) |"
            )
    return "\n".join([*lines, ""])


def planning_markdown(planning: dict) -> str:
    """A query's cost per map family (results/bench/planning.json, from `python scripts/planning_bench.py`)."""
    first = next(iter(planning["moves"]["4"].values()))
    m = first["machine"]
    lines = [
        "",
        "## Planning a query on real maps",
        "",
        f"Command: `{planning['command']}` (`steerable train maps` runs with their defaults, seed 0, with 4 moves "
        f"and with the benchmark's 8; `steerable bench planning` on one Moving AI map of each family, the first "
        f"{planning['queries']} queries of its scenario file; {m['cpus']} CPUs, Python {m['python']}). Mean ms a "
        "query, each planner over the same queries in turn (as a process that runs one): ours is A* over the "
        "move model the run learned (its lookup over the map, once per map, in the last column); A* the same "
        "search on the true walls; pyastar2d compiled A* (with 8 moves its own rule: a diagonal costs 1 and "
        "cuts corners, so its costs differ and only its time is comparable); BFS a whole-map BFS from the "
        "goal (Dijkstra with 8 moves); value iteration the run's own, to its fixed point (every query up to "
        "64 x 64, the first 10 up to 256 x 256, none beyond). The costs column counts the queries where ours "
        "equals A* on the true walls.",
        "",
        "| family | map | moves | ours | A* | pyastar2d | ours / pyastar2d | BFS | value iteration | "
        "costs = A* (ours) | model lookup |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for family in planning["moves"]["4"]:
        for moves in ("4", "8"):
            entry = planning["moves"][moves][family]
            s = entry["summary"]
            iteration = f"{s['value_iteration']['mean_ms']:.1f}" if "value_iteration" in s else "-"
            lines.append(
                f"| {family} | {entry['name']} ({entry['width']} x {entry['height']}) | {moves} | "
                f"{s['ours']['mean_ms']:.3f} | {s['astar']['mean_ms']:.3f} | {s['pyastar2d']['mean_ms']:.3f} | "
                f"{s['ours_over_pyastar2d']:.2f} x | {s['bfs']['mean_ms']:.3f} | {iteration} | "
                f"{s['ours']['costs_equal_astar']}/{s['ours']['queries']} | {1000 * entry['model_seconds']:.0f} ms |"
            )
    return "\n".join([*lines, ""])


def weighted_markdown(bench: dict) -> str:
    """A query over per-cell costs, ours beside pyastar2d (results/bench/weighted.json, from
    `python scripts/weighted_bench.py`, which runs `steerable bench planning --world`)."""
    side = bench["side"]
    first = next(iter(next(iter(bench["maps"].values())).values()))
    m = first["machine"]
    lines = [
        "",
        f"## Planning over costs, {side} x {side}",
        "",
        f"Command: `{bench['command']}` ({m['cpus']} CPUs, Python {m['python']}), each case one `steerable bench "
        "planning --map MAP --world WORLD --moves M` process. Every Moving AI map of at least 512 a side, tiled to "
        f"{side} x {side} and painted with kinds of ground (`maps terrain`'s painter, seed 1), in the shipped "
        "worlds `lakes` (costs 1 to 6) and `roads` (0.5 to 8: a kind cheaper than ground), and `smooth`, a cost "
        f"grid in [1, 6] changing cell by cell; {bench['queries']} random queries in the largest region (seed 1), "
        "ours (`steerable.planning.weighted`: A* whose heuristic is the octile or Manhattan distance times the "
        "least cost) and pyastar2d taking turns query by query, its weights the costs over their least (it needs "
        "at least 1). With 4 moves its rule is ours (a move pays the cell it enters) and every one of its costs "
        "was checked equal to ours; with 8 its diagonals pay the cell alone and cut corners, a different problem, "
        "so only the times compare. Mean and median ms a query; the ratio is ours over pyastar2d's mean.",
        "",
        "| map | world | moves | ours mean ms | pyastar2d mean ms | ours median ms | pyastar2d median ms | "
        "ours / pyastar2d |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ratios = []
    for name, cases in bench["maps"].items():
        for case, d in cases.items():
            world, moves = case.split("/")
            ratios.append((moves, d["ratio_mean"]))
            lines.append(
                f"| {name} | {world} | {moves} | {d['ours_mean_ms']:.2f} | {d['pyastar2d_mean_ms']:.2f} | "
                f"{d['ours_median_ms']:.2f} | {d['pyastar2d_median_ms']:.2f} | {d['ratio_mean']:.2f} x |"
            )
    four = [r for moves, r in ratios if moves == "4"]
    lines += ["", f"With 4 moves, ours over pyastar2d: {min(four):.2f} to {max(four):.2f} x (the bar: at most 2 x)."]
    return "\n".join([*lines, ""])


def web_markdown(web: dict) -> str:
    """The web API's latency, fairness and soak (results/bench/web.json, from `python scripts/web_bench.py`)."""
    seq, burst, m = web["sequential"], web["concurrent"], web["machine"]
    lines = [
        "",
        "## The web API",
        "",
        f"Command: `python scripts/web_bench.py --soak` (a `steerable train grid` run with its defaults, served by "
        f"`steerable serve` in a process of its own with its default workers, one a core; {m['cpus']} CPUs, "
        f"Python {m['python']}; the clients run on the same machine). A one-scenario request steers 3 sub-goals on "
        f"the 20 x 20 grid ({web['steps_per_request']} steps); every such answer is checked against the first.",
        "",
        "| measurement | value |",
        "|---|---|",
        f"| `POST /api/steer`, one request at a time ({seq['requests']}) | p50 {seq['p50_ms']:.1f} ms, "
        f"p99 {seq['p99_ms']:.1f} ms |",
        f"| {burst['requests']} one-scenario requests at once | {burst['answered_correctly']} of "
        f"{burst['requests']} answered correctly in {burst['wall_seconds']:.2f} s; p50 {burst['p50_ms']:.0f} ms, "
        f"p99 {burst['p99_ms']:.0f} ms |",
    ]
    fair = web.get("fairness")
    if fair:
        lines.append(
            f"| fairness: for {fair['seconds']:.0f} s one client sends {fair['largest_scenarios']}-scenario requests "
            f"(the limit) back to back ({fair['large_requests']}, {fair['large_mean_seconds']:.2f} s each), another "
            f"a one-scenario request every 50 ms ({fair['small_requests']}) | the small ones' p50 "
            f"{fair['small']['p50_ms']:.0f} ms, p99 {fair['small']['p99_ms']:.0f} ms (goal: p99 at most 100 ms); "
            f"{fair['not_200_or_wrong']} answers not a correct 200 |"
        )
    soak = web.get("soak")
    if soak:
        requests = sum(soak["requests"].values())
        grown = soak["resident_mb_at_the_end"] / soak["resident_mb_after_a_minute"] - 1
        lines.append(
            f"| soak: {soak['seconds'] / 60:.0f} minutes of mixed requests from 4 clients ({requests:,}: steering "
            f"1, 5 and 50 scenarios, the run listing and page data) | resident memory of the server and its "
            f"workers {soak['resident_mb_after_a_minute']:.0f} MB after the first minute, "
            f"{soak['resident_mb_at_the_end']:.0f} MB at the end ({grown:+.1%}; goal: within 10%); "
            f"{sum(soak['errors'].values())} answers not a 200 |"
        )
    return "\n".join([*lines, ""])


def sweep_markdown(sweep: dict) -> str:
    """Ray against the local pool on one sweep (results/bench/sweep.json, from `python scripts/sweep_bench.py`)."""
    local, ray, m = sweep["backends"]["local"], sweep["backends"]["ray"], sweep["machine"]
    spec = sweep["spec"]
    return "\n".join(
        [
            "",
            "## Sweeps: the local pool against Ray",
            "",
            f"Command: `python scripts/sweep_bench.py` (the `ray` extra; {m['cpus']} CPUs, Python {m['python']}). "
            f"The same sweep on both backends, 2 workers each: {sweep['trials']} trials of `train grid` "
            f"({spec['base']['episodes']:,} episodes, {len(spec['grid']['subgoal_objective'])} sub-goal objectives x "
            f"{spec['seeds']} seeds, steered on grid-26). Ray's wall time counts starting a local Ray "
            f"(`ray.init`, 2 CPUs, no dashboard). Start-up: seconds from submitting the jobs to the first "
            "line of the first two trials (the first on each worker: a fresh process and its imports; Ray starts "
            "its worker processes during `ray.init`, which its own column counts). Numbers the same "
            f"seed for seed on both: {'yes' if sweep['same_numbers'] else 'NO'}.",
            "",
            "| backend | wall time | of which starting Ray | first trials' start-up | mean trial |",
            "|---|---|---|---|---|",
            f"| local process pool | {local['wall_seconds']:.1f} s | - | {local['first_trials_seconds']:.1f} s | "
            f"{local['trial_seconds']:.1f} s |",
            f"| Ray, local | {ray['wall_seconds']:.1f} s | {ray['init_seconds']:.1f} s | "
            f"{ray['first_trials_seconds']:.1f} s | {ray['trial_seconds']:.1f} s |",
            "",
            f"Ray costs {ray['wall_seconds'] - local['wall_seconds']:+.1f} s on this sweep "
            f"({ray['wall_seconds'] / local['wall_seconds']:.2f} x the local pool's wall time).",
            "",
        ]
    )


if __name__ == "__main__":
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else SOURCE
    (ROOT / "BENCHMARKS.md").write_text(render(source))
    sys.stdout.write("updated BENCHMARKS.md\n")
