"""The grid reproduction's report: ``report.md``, ``figures/*.png`` and ``results.json`` from results data."""

from __future__ import annotations

import os
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from steerable.envs.registry import default_map
from steerable.evaluation.scenarios import ScenarioSet, load_scenarios
from steerable.experiments.figures import draw_heatmaps, draw_scenario_set, draw_training_curves, format_value
from steerable.experiments.grid import ABLATIONS, LATE_EPISODES, PAPER_GRID, SET_KEYS
from steerable.files import write_json_atomic, write_text_atomic

LABELS = {
    "policy": "policy network alone",
    "shared": "policy network trained on D_s too (shared)",
    "shared_matched": "shared, with the sub-goal network's width and D_s update settings",
    "forward": "sub-goal network, forward editing only",
    "bidirectional": "sub-goal network, bi-directional",
    "bidirectional_shaped": "sub-goal network, bi-directional + shaping",
    "forward_all": "forward only, D_s from every episode",
    "bidirectional_shaped_all": "bi-directional + shaping, D_s from every episode",
    "paths": "sub-goal network, shortest paths of the walks (ours)",
    "paths_all": "shortest paths of the walks (ours), D_s from every episode",
    "bidirectional_pair_inverse": "bi-directional, the inverse module on the paper's inputs [s, s']",
}
# The scenarios shown for the failure modes (the paper's Fig. 6).
FIG6_SCENARIOS = ("swap-direct", "round-trip-top-right", "unvisited-bottom-left", "border-walk-right")


def _cell(entry: dict[str, Any], metric: str, spec: str, seeds: int) -> str:
    mean = entry.get(metric)
    if seeds <= 1:
        return format_value(mean, spec)
    values = [v for v in entry.get(f"{metric}_seeds", []) if v is not None]
    if not values:
        return "-"
    return f"{format_value(mean, spec)} ({format_value(min(values), spec)}-{format_value(max(values), spec)})"


def ablation_markdown(results: dict[str, Any]) -> str:
    seeds = results["budget"]["seeds"]
    header = (
        "| ablation | paper | training target reached | grid-26 success | grid-26 sub-goals hit | "
        "grid-26 steps/optimal | grid-20 success | grid-20 mean steps | grid-20 steps/optimal |"
    )
    lines = [header, "|" + "---|" * 9]
    for name in ABLATIONS:
        entry = results["ablations"].get(name)
        if entry is None:
            continue
        g26, g20 = entry["grid26"], entry["grid20"]
        reached = entry["train_target_reached_seeds"]
        lines.append(
            f"| {LABELS[name]} (`{name}`) | {PAPER_GRID[name]} | {sum(reached)}/{len(reached)} | "
            f"{_cell(g26, 'success_rate', '.2f', seeds)} | {_cell(g26, 'subgoal_hit_rate', '.2f', seeds)} | "
            f"{_cell(g26, 'mean_optimal_ratio', '.3f', seeds)} | {_cell(g20, 'success_rate', '.2f', seeds)} | "
            f"{_cell(g20, 'mean_steps', '.2f', seeds)} | {_cell(g20, 'mean_optimal_ratio', '.3f', seeds)} |"
        )
    return "\n".join(lines)


def contrasts(results: dict[str, Any]) -> list[str]:
    """The paper's contrasts, each stated as holding or not in our numbers."""
    table = results["ablations"]
    out = []

    def success(name: str, key: str) -> float:
        return float(table[name][key]["success_rate"])

    bi, fw = success("bidirectional", "grid26"), success("forward", "grid26")
    verdict = "holds" if bi > fw else "does NOT hold"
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
    if "paths" in table:
        out.append(
            "Ours, the shortest paths of the walks (`paths`, the default objective), on the open grid: grid-26 "
            f"success {success('paths', 'grid26'):.2f}, grid-20 {success('paths', 'grid20'):.2f} from the last "
            f"episodes, against the paper's bi-directional SIL at {success('bidirectional', 'grid26'):.2f} and "
            f"{success('bidirectional', 'grid20'):.2f}. It is built for walled maps (`steerable reproduce walls`)."
        )
    if "shared" in table:
        cfg = results["config"]
        sh = success("shared", "grid26")
        verdict = "holds" if bi > sh else "does NOT hold"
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
                f"{sum(table['shared_matched']['train_target_reached_seeds'])} of {len(reached)} seeds."
                if "shared_matched" in table
                else ""
            )
        )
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
            f"(against {bi:.2f}), grid-20 at {success('bidirectional_pair_inverse', 'grid20'):.2f}."
        )
    pol = success("policy", "grid26")
    out.append(
        f"The policy network alone reaches the training target in "
        f"{sum(table['policy']['train_target_reached_seeds'])} of {len(table['policy']['train_target_reached_seeds'])} "
        f"seeds, and cannot be steered (grid-26 success {pol:.2f}): it ignores the goals it is given."
    )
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
    return out


def late_markdown(results: dict[str, Any], name: str) -> str:
    late = results["late"][name]
    parts = []
    for k, (visited, total, hits) in enumerate(
        zip(late["cells_visited_seeds"], late["unvisited_subgoals_seeds"], late["unvisited_reached_seeds"], strict=True)
    ):
        parts.append(
            f"seed {k}: {visited} of {results['late']['cells_free']} cells visited; {total} sub-goals of "
            f"grid-26 and grid-20 in cells never visited, {hits} of them reached"
        )
    return "; ".join(parts) + "."


def unvisited_details(seed: dict[str, Any], name: str) -> list[str]:
    """Per scenario set, the never-visited sub-goal cells of a variant and whether each was reached."""
    lines = []
    for set_name in SET_KEYS:
        cells = []
        subgoals_of = {s.name: s.subgoals for s in load_scenarios(set_name).scenarios}
        for scenario in seed["variants"][name][set_name]["scenarios"]:
            flags = zip(
                subgoals_of[scenario["name"]],
                scenario["subgoals_visited_in_training"],
                scenario["reached"],
                strict=True,
            )
            cells += [f"{list(goal)} {'reached' if hit else 'MISSED'}" for goal, visited, hit in flags if not visited]
        lines.append(f"- {set_name} ({len(cells)}): " + (", ".join(cells) if cells else "none"))
    return lines


def without_later_paths(results: dict[str, Any], set_names: Sequence[str]) -> dict[str, Any]:
    """results.json keeps every number, but the steered paths of seed 0 only (the figures' seed): megabytes
    otherwise. ``set_names``: the keys of each variant's scenario sets."""
    import copy

    trimmed = copy.deepcopy(results)
    for seed in trimmed["seeds"]:
        if seed["seed"] == 0:
            continue
        for variant in seed["variants"].values():
            for key in set_names:
                for scenario in variant.get(key, {}).get("scenarios", []):
                    scenario.pop("path", None)
                    scenario.pop("goals_given", None)
    return trimmed


def write_grid_report(results: dict[str, Any], out_dir: str | Path, *, command: str) -> Path:
    """Write results.json, the figures and report.md into ``out_dir``; returns the report's path."""
    out_dir = Path(out_dir)
    draw_grid_figures(results, out_dir / "figures")
    write_json_atomic(out_dir / "results.json", without_later_paths(results, list(SET_KEYS)), indent=None)
    return write_text_atomic(out_dir / "report.md", grid_report_markdown(results, command=command))


def _scenario_paths(seed: dict[str, Any], variant: str, set_name: str) -> tuple[list[Any], list[str]]:
    """A variant's paths on a scenario set, and their labels (steps, and whether it failed)."""
    scenarios = seed["variants"][variant][set_name]["scenarios"]
    labels = [f"{s['steps']} steps" + ("" if s["success"] else " (failed)") for s in scenarios]
    return [s["path"] for s in scenarios], labels


def draw_grid_figures(results: dict[str, Any], figures: Path) -> None:
    """The paper's Figs. 4 to 7 from seed 0, and every seed's training curves."""
    seed0 = results["seeds"][0]
    grid_map = default_map()
    panels = [("policy network alone: visits while training", grid_map, np.array(seed0["visits_all"]))]
    if "visits_shared" in seed0:
        panels.append(("policy network trained on D_s too (shared)", grid_map, np.array(seed0["visits_shared"])))
    draw_heatmaps(panels, figures / "fig4_heatmaps.png")
    grid26, grid20 = load_scenarios("grid-26"), load_scenarios("grid-20")

    _draw_failures(seed0, grid26, figures / "fig6_failures.png")
    for fig, scenario_set, set_name in (("fig5", grid26, "grid-26"), ("fig7", grid20, "grid-20")):
        for variant, tag in (("bidirectional", "unshaped"), ("bidirectional_shaped", "shaped")):
            p, labels = _scenario_paths(seed0, variant, set_name)
            draw_scenario_set(
                scenario_set,
                figures / f"{fig}_{set_name}_{tag}.png",
                paths=p,
                labels=labels,
                title=f"{set_name}: {LABELS[variant]}",
            )
    draw_training_curves([seed["metrics"] for seed in results["seeds"]], figures / "training_curves.png")


def _draw_failures(seed: dict[str, Any], grid26: ScenarioSet, out: Path) -> None:
    """Fig. 6: the shared network's and forward-only editing's paths on a few grid-26 scenarios."""
    picked = ScenarioSet(tuple(s for s in grid26.scenarios if s.name in FIG6_SCENARIOS), grid26.grid_map)
    index = [k for k, s in enumerate(grid26.scenarios) if s.name in FIG6_SCENARIOS]
    fig6_paths, fig6_labels = [], []
    for variant in ("shared", "forward"):
        if variant not in seed["variants"]:
            continue
        all_paths, all_labels = _scenario_paths(seed, variant, "grid-26")
        fig6_paths += [all_paths[k] for k in index]
        fig6_labels += [f"{variant}: {all_labels[k]}" for k in index]
    if fig6_paths:
        doubled = ScenarioSet(picked.scenarios * (len(fig6_paths) // len(picked.scenarios)), grid26.grid_map)
        draw_scenario_set(
            doubled,
            out,
            paths=fig6_paths,
            labels=fig6_labels,
            title="shared network (top) and forward-only editing (bottom)",
            columns=len(index),
        )


def grid_report_markdown(results: dict[str, Any], *, command: str) -> str:
    """report.md: the budget, the ablation table, the paper's contrasts, unvisited sub-goals, the figures."""
    seed0 = results["seeds"][0]
    budget = results["budget"]
    lines = [
        "# Reproduction: the 2D grid experiment",
        "",
        f"Command: `{command}`. Budget: {budget['episodes']} training episodes per seed, {budget['seeds']} seed(s), "
        f"{budget['subgoal_updates']} sub-goal network updates per variant. Wall time {results['wall_seconds']:.0f} s "
        f"on {os.cpu_count()} CPU cores ({platform.machine()}, Python {platform.python_version()}).",
        "",
        "Training task: the 20 x 20 grid, start [19, 19], target [0, 0], +30 at the target (SPEC). Test sets: "
        "`grid-26` and `grid-20` (shipped with steerable, designed by us: the paper shows its scenarios only as "
        "pictures). Every variant of a seed is learned from the same policy run's trajectories.",
        "",
        "## Results" + (" (mean over seeds, range in brackets)" if budget["seeds"] > 1 else ""),
        "",
        ablation_markdown(results),
        "",
        "Steps/optimal divides the steps taken by the BFS oracle's steps under the same protocol (1.000 is the "
        "physical limit); mean steps and steps/optimal average the successful scenarios.",
        "",
        "## The paper's contrasts in our numbers",
        "",
        *[f"- {line}" for line in contrasts(results)],
        "",
        "## Sub-goals in cells never visited",
        "",
        f"The sub-goal networks above (`forward`, `bidirectional`, `bidirectional_shaped`) learn only from the last "
        f"{results['late']['bidirectional_shaped']['episodes']} training episodes, after the policy has converged "
        "and its trajectories run up and left from the start to the target (D_s from the policy's trajectories, as "
        "in the paper). "
        f"`bidirectional_shaped`: {late_markdown(results, 'bidirectional_shaped')} The `*_all` rows learn from "
        f"every episode, RND's early exploration included: {late_markdown(results, 'bidirectional_shaped_all')}",
        "",
        "Sub-goal cells never visited by the last episodes, seed 0 (`bidirectional_shaped`):",
        "",
        *unvisited_details(seed0, "bidirectional_shaped"),
        "",
        "## Figures",
        "",
        "Visit heat maps of the policy network without and with sub-goal learning (the paper's Fig. 4):",
        "",
        "![heat maps](figures/fig4_heatmaps.png)",
        "",
        "Paths of the shared network and of forward-only editing on test scenarios (Fig. 6):",
        "",
        "![failures](figures/fig6_failures.png)",
        "",
        "grid-26 without and with reward shaping (Fig. 5):",
        "",
        "![grid-26 unshaped](figures/fig5_grid-26_unshaped.png)",
        "![grid-26 shaped](figures/fig5_grid-26_shaped.png)",
        "",
        "grid-20 without and with reward shaping, steps on each panel (Fig. 7):",
        "",
        "![grid-20 unshaped](figures/fig7_grid-20_unshaped.png)",
        "![grid-20 shaped](figures/fig7_grid-20_shaped.png)",
        "",
        "Training curves:",
        "",
        "![training](figures/training_curves.png)",
        "",
    ]
    return "\n".join(lines)
