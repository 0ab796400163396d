"""`steerable bench`'s markdown: the table `BENCHMARKS.md` holds, from the results `run_bench` returns."""

from __future__ import annotations

from typing import Any

from steerable.bench.steer import CHECK_EVERY, HELD_OUT
from steerable.bench.throughput import PEERS
from steerable.config import TrainConfig
from steerable.words import labels, phrases, render


def bench_markdown(results: dict[str, Any], *, command: str) -> str:
    rows = [*_steer_rows(results["time_to_steer"]), *_update_rows(results)]
    return render(
        "bench",
        results,
        command=command,
        size="quick" if results["quick"] else "full",
        peer_rows="".join(f"{row}\n" for row in [*_peer_rows(results), *_round_rows(results)]),
        num_envs=TrainConfig().num_envs,
        steer_rows="".join(f"{row}\n" for row in rows),
        rounds=_rounds(results),
        check_every=CHECK_EVERY,
        last_seed=len(results["time_to_steer"]["steerable"]["runs"]) - 1,
        held_out=HELD_OUT,
        notes="".join(f"\n{line}" for line in [*_search_rows(results["time_to_steer"]), *_update_note(results)]),
    )


UPDATE_LABELS = labels("bench")["updates"]
"""Each implementation of the policy network's update, in the table's words."""


def _update_rows(results: dict[str, Any]) -> list[str]:
    updates = results.get("updates")
    if not updates:
        return []
    rows = []
    for name, entry in updates["implementations"].items():
        loop = (
            f"; the training loop with it: {entry['projected_loop_seconds']:.1f} s "
            f"({entry['loop_over_numpy']:.2f} x numpy's)"
            if "projected_loop_seconds" in entry
            else ""
        )
        rows.append(
            f"| policy network's update per rollout, {UPDATE_LABELS[name]} | "
            f"{1000 * entry['seconds_per_update']:.2f} ms ({entry['over_numpy']:.2f} x numpy){loop} |"
        )
    return rows


def _update_note(results: dict[str, Any]) -> list[str]:
    updates = results.get("updates")
    if not updates:
        return []
    loop, say = updates.get("loop", {}), phrases("phrases")
    note = say["bench_updates"].format(
        rounds=updates["rounds"],
        warmup=updates["implementations"].get("torch_compile", {}).get("warmup_seconds", float("nan")),
        policy_seconds=loop.get("policy_seconds", float("nan")),
        updates=loop.get("updates", 0),
    )
    return ["", note + " " + _update_verdict(updates, say)]


def _update_verdict(updates: dict[str, Any], say: dict[str, str]) -> str:
    """Whether a torch path comes within 20% of numpy's training loop (the bar for dropping the hand-written
    gradients)."""
    others = {n: e.get("loop_over_numpy", float("inf")) for n, e in updates["implementations"].items() if n != "numpy"}
    close = [UPDATE_LABELS[name] for name, ratio in others.items() if ratio <= 1.2]
    if close:
        return say["bench_updates_close"].format(close=", ".join(close))
    ratio, name = min((ratio, name) for name, ratio in others.items())
    return say["bench_updates_far"].format(closest=UPDATE_LABELS[name], ratio=ratio)


def _peer_rows(results: dict[str, Any]) -> list[str]:
    t, work = results["throughput"], results.get("work_per_step", {})
    num_envs = TrainConfig().num_envs
    rows = []
    if "steerable" in work:
        rows.append(f"| work per env step, ours | {work['steerable']} |")
    for peer, label in PEERS.items():
        if peer not in t:
            continue
        algo = label.split(",")[0]
        rows.append(
            f"| Stable-Baselines3 {label}, MlpPolicy, {num_envs} envs | {t[peer]:,.0f} env steps/s "
            f"(ours / {algo}: {results['ratios'][f'steerable_over_{peer}']:.2f}) |"
        )
    for algo in ("a2c", "ppo"):
        if f"sb3_{algo}" in work:
            rows.append(f"| work per env step, SB3 {algo.upper()} | {work[f'sb3_{algo}']} |")
    return rows


def _round_rows(results: dict[str, Any]) -> list[str]:
    """Each round's ratios, so that the spread behind the medians shows."""
    rounds = results.get("throughput_rounds", {})
    rows = []
    for peer, label in PEERS.items():
        if rounds.get("steerable") and rounds.get(peer):
            ratios = ", ".join(f"{a / b:.2f}" for a, b in zip(rounds["steerable"], rounds[peer], strict=True))
            rows.append(f"| ours / {label}, round by round | {ratios} |")
    return rows


def _rounds(results: dict[str, Any]) -> int:
    return len(results.get("throughput_rounds", {}).get("steerable", [])) or 1


def _steer_rows(tts: dict[str, Any]) -> list[str]:
    rows = []
    for key, label in (
        ("steerable", "steerable (sub-goal network, during training)"),
        ("sb3_dqn_her", "Stable-Baselines3 DQN + HER (the search's best settings)"),
    ):
        for name, entry in tts[key]["summary"].items():
            where = "grid-26" if name == "grid-26" else f"{tts['held_out']['count']} held-out scenarios"
            reached = f"{entry['reached_seeds']} of {entry['seeds']} seeds"
            if entry["seconds"] is None:
                best = ", ".join(f"{r:.2f}" for r in entry["best_success_rates"])
                verdict = f"{reached} within {tts['cap_seconds']:.0f} s (best check per seed: {best})"
            else:
                sec, steps = entry["seconds"], entry["env_steps"]
                verdict = (
                    f"{reached}; median {sec['median']:.1f} s ({sec['min']:.1f}-{sec['max']:.1f}), "
                    f"{steps['median']:,.0f} env steps ({steps['min']:,.0f}-{steps['max']:,.0f})"
                )
            rows.append(f"| time to steer {tts['threshold']:.0%} of {where}: {label} | {verdict} |")
    return rows


def _search_rows(tts: dict[str, Any]) -> list[str]:
    """The DQN + HER search, one row per setting tried."""
    search = tts.get("search")
    if not search:
        return []
    base = ", ".join(f"{k} {v}" for k, v in search["base"].items())
    header = phrases("phrases")["bench_search"].format(
        cap=search["cap_seconds"], check_every=tts["check_every"], base=base
    )
    rows = ["", header, "", "| change from the base | grid-26 |", "|---|---|"]
    for run in search["runs"]:
        change = ", ".join(f"{k} {v}" for k, v in run["change"].items()) or "(the base)"
        r = run["grid-26"]
        verdict = (
            f"{r['success_rate']:.2f} at {r['env_steps']:,} env steps, {r['seconds']:.1f} s"
            if r["reached"]
            else f"not reached (best {r['success_rate']:.2f} at {r['env_steps']:,} env steps)"
        )
        rows.append(f"| {change} | {verdict} |")
    return rows
