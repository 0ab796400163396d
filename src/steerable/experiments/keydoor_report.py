"""The key-door reproduction's report: results.json, the paper's Fig. 8 per stage, and report.md.

Everything here is computed from the data `steerable.experiments.keydoor.reproduce_keydoor` returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from steerable.evaluation.drawing import draw_keydoor_stages, format_value
from steerable.evaluation.protocol import mean_of
from steerable.evaluation.scenarios import load_keydoor_scenarios
from steerable.experiments.figures import format_spread, shaping_verdict
from steerable.experiments.keydoor import HELD_OUT, VARIANT_LABELS, keydoor_summary
from steerable.experiments.report import Report
from steerable.maps.stages import Stage, default_stages
from steerable.words import phrases, render, row, table


def _policy_paths(trial: dict[str, Any], stages: Sequence[Stage]) -> list[list[tuple[int, int]] | None]:
    """The greedy policy's walk, split per stage (a stage it never reached: None). The walk lists states, so a
    stage the policy left ends on the cell before its door; the door is drawn as the last cell."""
    walked: dict[int, list[tuple[int, int]]] = {}
    for x, y, stage in trial["greedy_policy"]["path"]:
        walked.setdefault(stage, []).append((x, y))
    for k in range(len(stages) - 1):
        if k in walked and k + 1 in walked:
            walked[k].append(stages[k].door)
    return [walked.get(k) for k in range(len(stages))]


def _pick_trials(trials: list[dict[str, Any]]) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """(a trial whose policy cleared all four stages, the failed trial that got furthest), either may be None."""
    cleared = [t for t in trials if t["cleared_all"]]
    failed = [t for t in trials if not t["cleared_all"]]
    best_failed = max(failed, key=lambda t: (t["greedy_policy"]["stages_cleared"], -t["trial"]), default=None)
    return (cleared[0] if cleared else None), best_failed


def keydoor_markdown(results: dict[str, Any]) -> str:
    """The table against the paper, one row per sub-goal network, and one row per trial (their text is
    ``data/reports/keydoor-tables.md``)."""
    s = keydoor_summary(results["trials"])
    n, failed, reached = s["trials"], s["policy_failed_trials"], s["reached_all_stages_trials"]
    names = list(s["variants"])
    variant_rows = [
        row(
            [
                f"{VARIANT_LABELS[name]} (`{name}`)",
                f"{entry['all_scenarios_trials']} of {n} trials",
                f"{entry['all_scenarios_in_reached_trials']} of {len(reached)}",
                f"{entry['all_scenarios_in_failed_trials']} of {len(failed)}",
                format_spread(entry.get("held_out_success_rate", []), ".0%"),
                format_spread(entry.get("held_out_subgoal_hit_rate", []), ".0%"),
                results["paper"]["subgoal"] if name == "last300" else "-",
            ]
        )
        for name, entry in s["variants"].items()
    ]
    trial_rows = []
    for t in results["trials"]:
        ours = t.get("ours_train", {})
        walked = f"{_stage_steps(ours.get('stage_first_steps'))} ({format_value(ours.get('env_steps'), ',')})"
        cells = [t["trial"], walked, _stage_steps(t["train"].get("stage_first_steps"))]
        trial_rows.append(row([*cells, t["greedy_policy"]["stages_cleared"], *(_steered(t, name) for name in names)]))
    return render(
        "keydoor-tables",
        s=s,
        n=n,
        paper=results["paper"],
        any_cleared=sum(1 for e in s["episodes_cleared"] if e),
        ours_all=_all_stages(s, "ours_stage_first_steps"),
        ours_steps=format_spread(s["ours_env_steps"], ",.0f"),
        ours_seconds=format_spread(s["ours_train_seconds"], ".1f"),
        paper_all=_all_stages(s, "stage_first_steps"),
        reached=len(reached),
        failed=len(failed),
        variant_rows="\n".join(variant_rows),
        names=" | ".join(f"`{name}`" for name in names),
        rules="---|" * len(names),
        trial_rows="\n".join(trial_rows),
    ).rstrip("\n")


def _steered(trial: dict[str, Any], name: str) -> str:
    """A trial's sub-goal network ``name``: shipped scenarios steered of 2, and the held-out share steered."""
    variant = trial["variants"][name]
    shipped = sum(1 for r in variant["evaluation"]["scenarios"] if r["success"])
    return f"{shipped}/2, {format_value(variant.get('held_out', {}).get('summary', {}).get('success_rate'), '.0%')}"


def _all_stages(summary: dict[str, Any], key: str) -> int:
    """Trials whose walks stood in every stage (``key``: whose steps to each stage)."""
    return sum(1 for steps in summary[key] if steps is not None and all(v is not None for v in steps))


def _stage_steps(steps: Sequence[int | None] | None) -> str:
    """Env steps to each stage, as "0 / 4,400 / 5,328 / -"."""
    if steps is None:
        return "-"
    return " / ".join("-" if v is None else f"{v:,}" for v in steps)


def exploration_markdown(runs: dict[str, tuple[dict[str, Any], str]]) -> str:
    """Explorations side by side (label -> (results.json data, the sub-goal variant its walks feed)): how many
    trials' walks reached all four stages, whose greedy policy cleared them (the paper's agent's), and how the
    shortest paths of those walks steer."""
    header = (
        "exploration; walks reached stage 4; the paper's agent's greedy policy clears all four; shortest paths of "
        "the walks: both shipped scenarios; held-out scenarios steered"
    )
    rows = []
    for label, (results, name) in runs.items():
        s = keydoor_summary(results["trials"])
        n, variant = s["trials"], s["variants"][name]
        reached = _all_stages(s, "ours_stage_first_steps") if name == "memory" else len(s["reached_all_stages_trials"])
        cleared, steered = s["policy_cleared_all"], variant["all_scenarios_trials"]
        held = format_spread(variant.get("held_out_success_rate", []), ".0%")
        rows.append([label, f"{reached} of {n} trials", f"{cleared} of {n}", f"{steered} of {n}", held])
    return table(header.split("; "), rows)


def keydoor_diagnosis_markdown(results: dict[str, Any]) -> str:
    """Per sub-goal network and stage, over every (cell, goal) pair: pairs steered to, and D_s's coverage."""
    s = keydoor_summary(results["trials"])
    variants = {n: v for n, v in s["variants"].items() if "diagnosis" in v}
    if not variants:
        return ""
    stages = len(next(iter(variants.values()))["diagnosis"])
    rows = [
        [f"`{name}`"]
        + [
            f"{format_value(mean_of(d['reached']), '.0%')} ({format_value(mean_of(d['shortest_coverage']), '.0%')})"
            for d in entry["diagnosis"]
        ]
        for name, entry in variants.items()
    ]
    header = [f"stage {k + 1}: reached (D_s holds a shortest move)" for k in range(stages)]
    return table(["sub-goal network", *header], rows)


def shaping_line(results: dict[str, Any]) -> str:
    """The paper's shaping claim on key-door: SIL from the last 300 episodes with and without shaping."""
    s = keydoor_summary(results["trials"])["variants"]
    if "last300" not in s or "last300_unshaped" not in s or "diagnosis" not in s["last300"]:
        return ""

    def ratio(name: str) -> float | None:
        return mean_of([v for d in s[name]["diagnosis"] for v in d["mean_ratio"]])

    with_shaping, without = ratio("last300"), ratio("last300_unshaped")
    if with_shaping is None or without is None:
        return "Shaping: SIL reached no pair, so the steps it saves cannot be measured."
    steps = [format_spread(s[name]["mean_steps"], ".1f") for name in ("last300", "last300_unshaped")]
    sentence = phrases("phrases")["keydoor_shaping"].format(with_shaping=with_shaping, without=without, steps=steps)
    return sentence + " " + shaping_verdict(with_shaping, without)


def _held_out_without_paths(results: dict[str, Any]) -> dict[str, Any]:
    """results.json with the held-out scenarios' numbers but not their paths (tens of megabytes on 10 trials)."""
    trials = []
    for trial in results["trials"]:
        variants = {}
        for name, variant in trial["variants"].items():
            if "held_out" in variant:
                held = variant["held_out"]
                scenarios = [{k: v for k, v in r.items() if k not in ("stages", "path")} for r in held["scenarios"]]
                variant = {**variant, "held_out": {**held, "scenarios": scenarios}}
            variants[name] = variant
        trials.append({**trial, "variants": variants})
    return {**results, "summary": keydoor_summary(trials), "trials": trials}


def draw_keydoor_figures(results: dict[str, Any], figures: Path) -> None:
    """The greedy policy per stage (the paper's Fig. 8a-b) and the sub-goal networks steered (Fig. 8c-f)."""
    stages = default_stages()
    trials = results["trials"]
    cleared, failed = _pick_trials(trials)
    picked = {"cleared": cleared, "failed": failed}
    rows = [
        (f"({letter}) policy network, trial {trial['trial']} ({how})", _policy_paths(trial, stages), ())
        for letter, (how, trial) in zip("ab", picked.items(), strict=True)
        if trial is not None
    ]
    draw_keydoor_stages(stages, figures / "fig8ab_policy.png", rows=rows)
    steered = failed or cleared
    scenario_set = load_keydoor_scenarios("keydoor", stages=stages)
    sub_rows = []
    letters = iter("cdefgh")
    for name in ("last300", "memory"):
        if steered is None:
            break
        evaluation = steered["variants"][name]["evaluation"]
        for scenario, result in zip(scenario_set.scenarios, evaluation["scenarios"], strict=True):
            paths = [[tuple(p) for p in stage["path"]] for stage in result["stages"]]
            user = [stage.subgoals[:-1] for stage in scenario.stages]
            outcome = "steered" if result["success"] else f"failed, {result['stages_cleared']} stages cleared"
            label = (
                f"({next(letters)}) {name}, trial {steered['trial']}, scenario {scenario.name}: "
                f"{outcome}, {result['steps']} steps (optimal {result['optimal_steps']})"
            )
            sub_rows.append((label, paths, user))
    if sub_rows:
        draw_keydoor_stages(stages, figures / "fig8_subgoal.png", rows=sub_rows)


def _fill(results: dict[str, Any], figures: Path, **_: Any) -> dict[str, Any]:
    """Draws the figures; the key-door template's values: the tables, the diagnostic, shaping."""
    draw_keydoor_figures(results, figures)
    resumed, reused = results["resumed_trials"], results.get("reused_policy_runs")
    return {
        "resumed": f"; {resumed} trial(s) read back from an earlier run" if resumed else "",
        "reused": f"; {reused} policy run(s) reused from an earlier run" if reused else "",
        "tables": keydoor_markdown(results),
        "held_out": results["budget"].get("held_out", HELD_OUT["count"]),
        "held_out_seed": HELD_OUT["seed"],
        "diagnosis": keydoor_diagnosis_markdown(results),
        "shaping": shaping_line(results),
    }


KEYDOOR_REPORT = Report("keydoor", _fill, kept=_held_out_without_paths)
"""The key-door reproduction's report; results.json keeps the held-out scenarios' numbers, not their paths."""
