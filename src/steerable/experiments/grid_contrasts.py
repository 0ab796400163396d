"""The grid report's findings: the paper's contrasts stated in our numbers, each checked against the seeds'
spread, and how far the numbers move under another CPU's float kernels (`kernel_spread_markdown`)."""

from __future__ import annotations

from functools import partial
from typing import Any

import numpy as np

from steerable.evaluation.drawing import format_value
from steerable.experiments.grid import LABELS, LATE_EPISODES
from steerable.words import phrases, table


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


def _success(table: dict[str, Any], name: str, key: str = "grid26") -> float:
    return float(table[name][key]["success_rate"])


def contrasts(results: dict[str, Any]) -> list[str]:
    """The paper's contrasts, each stated as holding or not in our numbers, and whether outside the spread
    (the sentences are ``data/reports/grid-contrasts.md``'s)."""
    table, say = results["ablations"], phrases("grid-contrasts")
    success = partial(_success, table)
    bi, bi20 = success("bidirectional"), success("bidirectional", "grid20")
    last = results["budget"].get("late_episodes", LATE_EPISODES)
    fw, fw20 = success("forward"), success("forward", "grid20")
    verdict = versus(table, "bidirectional", "forward")
    editing = say["editing"].format(verdict=verdict, last=last, bi=bi, fw=fw, bi20=bi20, fw20=fw20)
    if "forward_all" in table:
        fa = success("forward_all")
        editing += say["editing_all"].format(last=last, fa=fa)
        editing += say["editing_all_as_well"] if fa >= bi else say["editing_all_below"].format(bi=bi)
    out = [editing if "forward_all" in table else editing + "."]
    if "paths" in table:
        out.append(say["paths"].format(paths=success("paths"), paths20=success("paths", "grid20"), bi=bi, bi20=bi20))
    seeds = len(table["policy"]["train_target_reached_seeds"])
    if "shared" in table:
        sh = success("shared")
        shared = say["shared"].format(
            verdict=versus(table, "bidirectional", "shared"),
            sh=sh,
            bi=bi,
            reached=sum(table["shared"]["train_target_reached_seeds"]),
            seeds=seeds,
        )
        if "shared_matched" in table:
            shared += " " + say["shared_matched"].format(
                config=results["config"],
                matched=success("shared_matched"),
                matched_reached=sum(table["shared_matched"]["train_target_reached_seeds"]),
                seeds=seeds,
                sh=sh,
                matched_verdict=versus(table, "shared", "shared_matched"),
            )
        out.append(shared)
    if "bidirectional_pair_inverse" in table:
        out.append(_inverse_sentence(say["inverse"], results, bi))
    reached = sum(table["policy"]["train_target_reached_seeds"])
    out.append(say["policy"].format(reached=reached, seeds=seeds, pol=success("policy")))
    plain, shaped = (table[name]["grid20"]["mean_steps"] for name in ("bidirectional", "bidirectional_shaped"))
    if plain and shaped:
        verdict = "holds" if shaped < plain - 0.005 else "does not hold"
        change = 100 * (plain - shaped) / plain
        ratio = table["bidirectional"]["grid20"]["mean_optimal_ratio"]
        left = say["shaping_nothing_left"].format(ratio=ratio) if ratio is not None and ratio < 1.02 else ""
        out.append(say["shaping"].format(verdict=verdict, plain=plain, shaped=shaped, change=change) + " " + left)
    return out


def _inverse_sentence(sentence: str, results: dict[str, Any], bi: float) -> str:
    """The inverse module on the paper's inputs against ours: accuracy, wrong reversed moves, steering."""
    table, seeds = results["ablations"], results["seeds"]
    inverse = [seed["inverse"] for seed in seeds]

    def wrong(name: str) -> float:
        stats = [seed["variants"][name]["edit_stats"] for seed in seeds]
        return float(np.mean([st["wrong_reverse"] / max(st["reverse_steps"], 1) for st in stats]))

    return sentence.format(
        pair=float(np.mean([i["pair_accuracy"] for i in inverse])),
        offset=float(np.mean([i["offset_accuracy"] for i in inverse])),
        same=sum(i["same_walks"] for i in inverse),
        seeds=len(inverse),
        wrong_pair=wrong("bidirectional_pair_inverse"),
        wrong=wrong("bidirectional"),
        pair_success=_success(table, "bidirectional_pair_inverse"),
        bi=bi,
        verdict=versus(table, "bidirectional", "bidirectional_pair_inverse"),
        pair_success20=_success(table, "bidirectional_pair_inverse", "grid20"),
    )


def kernel_spread_markdown(results: dict[str, Any], other: dict[str, Any]) -> str:
    """Grid-26 success per ablation from two runs of the same reproduction that differ only in numpy's BLAS
    kernels (``other["kernels"]``, an OpenBLAS core type): how far a number moves on another CPU."""
    mine, theirs = results["ablations"], other["ablations"]

    def seeds(entry: dict[str, Any]) -> str:
        return ", ".join(format_value(v, ".2f") for v in entry.get("success_rate_seeds", []))

    header = ["ablation", "this machine's kernels", f"{other['kernels']} kernels", "seeds here", "seeds there"]
    rows = []
    for name in (n for n in LABELS if n in mine and n in theirs):
        here, there = mine[name]["grid26"], theirs[name]["grid26"]
        rates = [format_value(entry["success_rate"], ".2f") for entry in (here, there)]
        rows.append([f"`{name}`", *rates, seeds(here), seeds(there)])
    return table(header, rows)


SPREAD_CONTRASTS = (
    ("bidirectional", "forward"),
    ("bidirectional", "shared"),
    ("bidirectional", "bidirectional_pair_inverse"),
    ("shared", "shared_matched"),
    ("paths", "forward"),
)
"""The differences between ablations that the report states, checked on both kernels."""


def spread_section(results: dict[str, Any], spread: dict[str, Any]) -> list[str]:
    say = phrases("grid-contrasts")
    return [
        "## How far the numbers move on another CPU",
        "",
        say["spread"].format(**spread),
        "",
        kernel_spread_markdown(results, spread),
        "",
        say["spread_after"],
        "",
        *[
            say["spread_contrast"].format(
                better=better,
                worse=worse,
                here=versus(results["ablations"], better, worse),
                kernels=spread["kernels"],
                there=versus(spread["ablations"], better, worse),
            )
            for better, worse in SPREAD_CONTRASTS
            if all(name in results["ablations"] and name in spread["ablations"] for name in (better, worse))
        ],
        "",
    ]
