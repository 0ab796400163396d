"""The grid report's findings: the paper's contrasts stated in our numbers, each checked against the seeds'
spread, and how far the numbers move under another CPU's float kernels (`kernel_spread_markdown`)."""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from steerable.evaluation.drawing import format_value
from steerable.experiments.grid import LABELS, LATE_EPISODES


def versus(table: dict[str, Any], better: str, worse: str, key: str = "grid26") -> str:
    """Whether ablation ``better`` steers ``key`` more often than ``worse``, and whether the difference stands
    outside the seeds' spread (every seed of one above every seed of the other). Differences within the spread
    move with the float kernels of another CPU (see `kernel_spread_markdown`), so only those outside it are
    findings."""
    high = [v for v in table[better][key].get("success_rate_seeds", []) if v is not None]
    low = [v for v in table[worse][key].get("success_rate_seeds", []) if v is not None]
    if len(high) < 2 or len(low) < 2:
        higher = table[better][key]["success_rate"] > table[worse][key]["success_rate"]
        return ("holds" if higher else "does NOT hold") + " (one seed: its spread unknown)"
    if min(high) > max(low):
        return "holds, every seed above every seed"
    if float(np.mean(high)) > float(np.mean(low)):
        return "within the seeds' spread (higher in the mean only: no finding)"
    return "does NOT hold"


def _success(table: dict[str, Any], name: str, key: str) -> float:
    return float(table[name][key]["success_rate"])


def contrasts(results: dict[str, Any]) -> list[str]:
    """The paper's contrasts, each stated as holding or not in our numbers, and whether outside the spread."""
    table = results["ablations"]
    out: list[str] = []
    for contrast in (_editing_contrast, _paths_contrast, _shared_contrast, _inverse_contrast, _policy_contrast):
        contrast(table, results, out)
    _shaping_contrast(table, results, out)
    return out


def _editing_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """Bi-directional against forward-only editing, and under Algorithm 1 (every episode)."""
    success = partial(_success, table)
    bi, fw = success("bidirectional", "grid26"), success("forward", "grid26")
    verdict = versus(table, "bidirectional", "forward")
    last = results["budget"].get("late_episodes", LATE_EPISODES)
    sentence = (
        f"Bi-directional beats forward-only editing: {verdict} with D_s from the converged policy's last {last} "
        f"episodes (grid-26 success {bi:.2f} against {fw:.2f}; grid-20 {success('bidirectional', 'grid20'):.2f} "
        f"against {success('forward', 'grid20'):.2f}; both without shaping)"
    )
    if "forward_all" in table:
        fa = success("forward_all", "grid26")
        sentence += (
            f", a window of our choosing: the paper gives {last} episodes only for key-door, and its Algorithm 1 "
            f"edits every episode. Under Algorithm 1 (`forward_all`) forward-only editing steers grid-26 at "
            f"{fa:.2f}"
            + (
                ", as well as bi-directional, which qualifies the paper's central contrast: RND's exploration "
                "early in training walks every direction, which is what the reverse trajectories supply later."
                if fa >= bi
                else f", below bi-directional's {bi:.2f}."
            )
        )
    else:
        sentence += "."
    out.append(sentence)


def _paths_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """Ours (`paths`) beside the paper's bi-directional SIL."""
    success = partial(_success, table)
    if "paths" in table:
        out.append(
            "Ours, the shortest paths of the walks (`paths`, the default objective), on the open grid: grid-26 "
            f"success {success('paths', 'grid26'):.2f}, grid-20 {success('paths', 'grid20'):.2f} from the last "
            f"episodes, against the paper's bi-directional SIL at {success('bidirectional', 'grid26'):.2f} and "
            f"{success('bidirectional', 'grid20'):.2f}. It is built for walled maps (`steerable reproduce walls`)."
        )


def _shared_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """The shared network against the dedicated one, and with matched settings."""
    success = partial(_success, table)
    bi = success("bidirectional", "grid26")
    if "shared" in table:
        cfg = results["config"]
        sh = success("shared", "grid26")
        verdict = versus(table, "bidirectional", "shared")
        reached = table["shared"]["train_target_reached_seeds"]
        out.append(
            f"The shared network is worse than the dedicated one: {verdict} (grid-26 success {sh:.2f} against "
            f"{bi:.2f}). The paper also finds the shared network fails the training task; here it still reached "
            f"the training target greedily in {sum(reached)} of {len(reached)} seeds: what it loses is "
            "steerability, not the training task."
            + (
                f" With the dedicated network's width ({cfg['subgoal_hidden']}), value coefficient "
                f"({cfg['subgoal_value_coef']}), learning rate ({cfg['subgoal_learning_rate']:g}) and clipping for "
                "its D_s updates (`shared_matched`, the sharing the only difference): grid-26 "
                f"success {success('shared_matched', 'grid26'):.2f}, the training target reached in "
                f"{sum(table['shared_matched']['train_target_reached_seeds'])} of {len(reached)} seeds; against "
                f"`shared` ({sh:.2f}), shared beats it: {versus(table, 'shared', 'shared_matched')}."
                if "shared_matched" in table
                else ""
            )
        )


def _inverse_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """The inverse module on the paper's inputs against ours."""
    success = partial(_success, table)
    bi = success("bidirectional", "grid26")
    if "bidirectional_pair_inverse" in table:
        inverse = [seed["inverse"] for seed in results["seeds"]]
        pair, offset = (float(np.mean([i[f"{k}_accuracy"] for i in inverse])) for k in ("pair", "offset"))
        same = sum(i["same_walks"] for i in inverse)

        def wrong(name: str) -> float:
            stats = [seed["variants"][name]["edit_stats"] for seed in results["seeds"]]
            return float(np.mean([st["wrong_reverse"] / max(st["reverse_steps"], 1) for st in stats]))

        out.append(
            "The inverse module on the paper's inputs `[s, s']` (`bidirectional_pair_inverse`): held-out accuracy "
            f"{pair:.3f} against {offset:.3f} on ours, `[s, s' - s]` in cells, which makes the action plain to "
            f"read; the walks were the same in {same} of {len(inverse)} seeds, so only the reverse walks differ. "
            f"Yet it names a move the env contradicts for {wrong('bidirectional_pair_inverse'):.0%} of the reversed "
            f"steps (ours: {wrong('bidirectional'):.0%}): the held-out moves are real ones, in the directions the "
            "policy walks, and a reversed walk asks for the opposite ones, which `[s, s']` does not generalise to. "
            f"Bi-directional SIL steers grid-26 at {success('bidirectional_pair_inverse', 'grid26'):.2f} with it "
            f"(against {bi:.2f}: {versus(table, 'bidirectional', 'bidirectional_pair_inverse')}), grid-20 at "
            f"{success('bidirectional_pair_inverse', 'grid20'):.2f}."
        )


def _policy_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """The policy network alone cannot be steered."""
    success = partial(_success, table)
    pol = success("policy", "grid26")
    out.append(
        f"The policy network alone reaches the training target in "
        f"{sum(table['policy']['train_target_reached_seeds'])} of {len(table['policy']['train_target_reached_seeds'])} "
        f"seeds, and cannot be steered (grid-26 success {pol:.2f}): it ignores the goals it is given."
    )


def _shaping_contrast(table: dict[str, Any], results: dict[str, Any], out: list[str]) -> None:
    """Reward shaping against none, beside the paper's numbers."""
    plain, shaped = (
        table["bidirectional"]["grid20"]["mean_steps"],
        table["bidirectional_shaped"]["grid20"]["mean_steps"],
    )
    if plain and shaped:
        change = 100 * (plain - shaped) / plain
        ratio = table["bidirectional"]["grid20"]["mean_optimal_ratio"]
        verdict = "holds" if shaped < plain - 0.005 else "does not hold"
        out.append(
            f"Reward shaping shortens paths: {verdict} here (grid-20 mean steps {plain:.2f} without, {shaped:.2f} "
            f'with, {change:+.1f}%). The paper, on its own 20 scenarios: 411.45 without and 338.25 with, "the '
            'rewards shaping can shorten the number of steps to arrive at the destination by 21.6" (411.45 / '
            "338.25 = 1.216; as a share of the steps without shaping, 17.8% fewer). "
            + (
                "Without shaping our sub-goal network already walks "
                f"{ratio:.3f} x the shortest path, so shaping has almost nothing left to remove."
                if ratio is not None and ratio < 1.02
                else ""
            )
        )


def kernel_spread_markdown(results: dict[str, Any], other: dict[str, Any]) -> str:
    """Grid-26 success per ablation from two runs of the same reproduction that differ only in numpy's BLAS
    kernels (``other["kernels"]``, an OpenBLAS core type): how far a number moves on another CPU."""
    mine, theirs = results["ablations"], other["ablations"]
    lines = [
        f"| ablation | this machine's kernels | {other['kernels']} kernels | seeds here | seeds there |",
        "|---|---|---|---|---|",
    ]
    for name in (n for n in LABELS if n in mine and n in theirs):
        here, there = mine[name]["grid26"], theirs[name]["grid26"]

        def seeds(entry: dict[str, Any]) -> str:
            return ", ".join(format_value(v, ".2f") for v in entry.get("success_rate_seeds", []))

        lines.append(
            f"| `{name}` | {format_value(here['success_rate'], '.2f')} | {format_value(there['success_rate'], '.2f')} "
            f"| {seeds(here)} | {seeds(there)} |"
        )
    return "\n".join(lines)


SPREAD_CONTRASTS = (
    ("bidirectional", "forward"),
    ("bidirectional", "shared"),
    ("bidirectional", "bidirectional_pair_inverse"),
    ("shared", "shared_matched"),
    ("paths", "forward"),
)
"""The differences between ablations that the report states, checked on both kernels."""


def spread_section(results: dict[str, Any], spread: dict[str, Any]) -> list[str]:
    return [
        "## How far the numbers move on another CPU",
        "",
        f"The same reproduction (`{spread['command']}`), with numpy's BLAS on {spread['kernels']} kernels instead of "
        "this machine's: the float arithmetic of the hand-written networks rounds differently, as on another CPU. "
        "grid-26 success:",
        "",
        kernel_spread_markdown(results, spread),
        "",
        "The fully trained sub-goal networks do not move. The partly trained ablations do, by as much as their "
        "seeds differ: so the contrasts above count as findings only where every seed of one variant lies above "
        "every seed of the other. Each contrast on both kernels:",
        "",
        *[
            f"- `{better}` above `{worse}`: here {versus(results['ablations'], better, worse)}; on "
            f"{spread['kernels']} {versus(spread['ablations'], better, worse)}."
            for better, worse in SPREAD_CONTRASTS
            if all(name in results["ablations"] and name in spread["ablations"] for name in (better, worse))
        ],
        "",
    ]
