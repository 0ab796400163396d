"""The key-door reproduction's report: results.json, the paper's Fig. 8 per stage, and report.md.

Everything here is computed from the data `steerable.experiments.keydoor.reproduce_keydoor` returns.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from steerable.envs.keydoor import Stage, default_stages
from steerable.evaluation.scenarios import load_keydoor_scenarios
from steerable.experiments.figures import draw_keydoor_stages
from steerable.experiments.keydoor import VARIANT_LABELS
from steerable.files import write_json_atomic, write_text_atomic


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
    """The table against the paper, and one row per trial."""
    s = results["summary"]
    n = s["trials"]
    any_cleared = sum(1 for e in s["episodes_cleared"] if e)
    lines = [
        "| claim | ours | paper |",
        "|---|---|---|",
        f"| ASIL + RND clears all four stages (greedy policy after training) | {s['policy_cleared_all']} of {n} "
        f"trials | {results['paper']['trials_cleared']} |",
        f"| ... any training episode cleared all four | {any_cleared} of {n} trials | - |",
    ]
    for name, entry in s["variants"].items():
        for scenario, counts in entry["scenarios"].items():
            paper = results["paper"]["subgoal"] if name == "last300" else "-"
            lines.append(
                f"| {VARIANT_LABELS[name]}, scenario `{scenario}`: through the last door / every sub-goal, key and "
                f"door in order | {counts['final_door_trials']} / {counts['success_trials']} of {n} trials | {paper} |"
            )
    header = " | ".join(f"`{name}`: scenarios, sub-goals hit" for name in s["variants"])
    lines += [
        "",
        "| trial | furthest stage in training | episodes that cleared all | greedy policy: stages cleared | "
        f"{header} |",
        "|---|---|---|---|" + "---|" * len(s["variants"]),
    ]
    for t in results["trials"]:
        cells = []
        for name in s["variants"]:
            summary = t["variants"][name]["evaluation"]["summary"]
            cells.append(f"{summary['success_rate']:.0%}, {summary['subgoal_hit_rate']:.0%}")
        lines.append(
            f"| {t['trial']} | {int(t['train']['max_stage_reached']) + 1} | {t['train']['episodes_cleared']} | "
            f"{t['greedy_policy']['stages_cleared']} | {' | '.join(cells)} |"
        )
    return "\n".join(lines)


def write_keydoor_report(results: dict[str, Any], out_dir: str | Path, *, command: str) -> Path:
    """Write results.json, figures/ and report.md into ``out_dir``; returns the report's path."""
    out_dir = Path(out_dir)
    figures = out_dir / "figures"
    stages = default_stages()
    trials = results["trials"]
    cleared, failed = _pick_trials(trials)
    rows = []
    if cleared is not None:
        rows.append((f"(a) policy network, trial {cleared['trial']} (cleared)", _policy_paths(cleared, stages), ()))
    if failed is not None:
        rows.append((f"(b) policy network, trial {failed['trial']} (failed)", _policy_paths(failed, stages), ()))
    draw_keydoor_stages(stages, figures / "fig8ab_policy.png", rows=rows)
    steered = failed or cleared
    scenario_set = load_keydoor_scenarios("keydoor", stages=stages)
    sub_rows = []
    letters = iter("cdefgh")
    for name in ("last300", "sampled_masked"):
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
    write_json_atomic(out_dir / "results.json", results, indent=None)
    budget = results["budget"]
    lines = [
        "# Reproduction: the key-door domain",
        "",
        f"Command: `{command}`. Budget: {budget['trials']} trial(s) x {budget['episodes']:,} episodes of at most "
        f"{results['config']['max_steps']} steps; sub-goal networks ({budget['subgoal_updates']} updates each) "
        "from each trial's last 300 episodes and from every 10th episode of the run. "
        f"Wall time {results['wall_seconds']:.0f} s on "
        f"{results['machine']['cpus']} CPU cores ({results['machine']['machine']}, Python "
        f"{results['machine']['python']})"
        + (f"; {results['resumed_trials']} trial(s) read back from an earlier run" if results["resumed_trials"] else "")
        + (
            f"; {results['reused_policy_runs']} policy run(s) reused from an earlier run"
            if results.get("reused_policy_runs")
            else ""
        )
        + ". The four stages are pictured in docs/keydoor.png.",
        "",
        keydoor_markdown(results),
        "",
        "Reading the table: the policy network's numbers are the paper's experiment on our stages. The sub-goal "
        "networks are steered greedily by the paper's protocol: one goal at a time, 100 steps each, and a stage "
        "whose door is not passed ends the run. In these walled rooms they walk towards the given goal and stop "
        "against a wall or step back and forth beside it until the budget runs out (figures/fig8_subgoal.png), "
        "with the wall mask too; this is where they fall short of the paper's claim.",
        "",
        "## Figures",
        "",
        "- `figures/fig8ab_policy.png`: the greedy policy network per stage (a: a trial that cleared all "
        "four, if any; b: the failed trial that got furthest).",
        "- `figures/fig8_subgoal.png`: the sub-goal networks of that failed trial (c, d: the paper's last 300 "
        "episodes; e, f: every 10th episode, wall mask) steered through both scenarios (numbered: the user's "
        "sub-goals).",
        "",
    ]
    report = out_dir / "report.md"
    write_text_atomic(report, "\n".join(lines))
    return report
