"""The effects reproduction's report (`steerable.experiments.effects`): what was learned of each kind beside the
truth, every controller's rollouts on the learned maps and the transfer maps, and a figure of rollouts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from steerable.experiments.effects import CONTROLLERS, WORLD
from steerable.files import write_json_atomic

SUCCESS_BAR, RATIO_BAR = 0.99, 1.03
"""Ours where the optimal policy is sure to arrive: success at least this, mean cost over the optimal expected
cost at most this."""


def _kinds(row: dict[str, Any]) -> str:
    parts = []
    for label, kind in row["kinds"].items():
        true = kind["true"]
        said = [f"cost {kind['cost']:.2f} ({true['cost']:g})" if kind["cost"] is not None else "never stepped on"]
        if kind["slip"] is not None:
            said.append(f"slip {kind['slip']:.2f} ({true['slip']:g})")
        if kind["hazard"] or true["hazard"]:
            said.append(f"hazard {'yes' if kind['hazard'] else 'no'} ({'yes' if true['hazard'] else 'no'})")
        if kind["one_way"] or true["one_way"]:
            said.append(f"one way {kind['one_way'] or '-'} ({true['one_way'] or '-'})")
        parts.append(f"`{label}` " + ", ".join(said))
    return "; ".join(parts)


def learning_markdown(results: dict[str, Any]) -> str:
    """Per learned map: the walk's steps and deaths, and each kind as learned (the truth in brackets)."""
    lines = [
        "| map | env steps (per free cell) | deaths | learn s | each kind as learned (the truth) |",
        "|---|---|---|---|---|",
    ]
    for row in results["rows"]:
        lines.append(
            f"| {row['map']} | {row['env_steps']:,} ({row['steps_per_free_cell']:.2f}) | {row['deaths']} | "
            f"{row['train_seconds']:.1f} | {_kinds(row)} |"
        )
    return "\n".join(lines)


def _cell(v: dict[str, Any]) -> str:
    share, ratio, hazard = v["success_share"], v["mean_cost_ratio"], v["hazard_share"]
    return (
        (f"{share:.1%}" if share is not None else "-")
        + f" | {hazard:.1%} | "
        + (f"{ratio:.4f}" if ratio is not None else "-")
        + f" | {v['ms_per_rollout']:.1f}"
    )


def rollouts_markdown(results: dict[str, Any]) -> str:
    """Every controller on every map, learned and never stepped on: success where the optimal policy is sure to
    arrive, the share that met a hazard, mean cost over the optimal expected cost, time a rollout."""
    lines = [
        "| map | steered by | success (where the optimum is sure) | met a hazard | cost / optimal expected "
        "| ms a rollout |",
        "|---|---|---|---|---|---|",
    ]
    cases = [(row["map"], row["steered"]) for row in results["rows"]]
    cases += [(f"{t['learned_on']} -> {t['map']} (never stepped on)", t["steered"]) for t in results["transfer"]]
    for name, steered in cases:
        for key, v in steered.items():
            lines.append(f"| {name} | {CONTROLLERS[key]} | {_cell(v)} |")
    return "\n".join(lines)


def effects_bars(results: dict[str, Any]) -> dict[str, bool]:
    """Ours on every learned map and every transfer map: success >= 99% where the optimum is sure to arrive,
    and mean cost <= 1.03 x the optimal expected cost."""

    def met(cases: list[dict[str, Any]]) -> bool:
        ours = [c["steered"]["ours"] for c in cases]
        return bool(ours) and all(
            o["success_share"] is not None
            and o["success_share"] >= SUCCESS_BAR
            and o["mean_cost_ratio"] is not None
            and o["mean_cost_ratio"] <= RATIO_BAR
            for o in ours
        )

    return {"learned": met(results["rows"]), "transfer": met(results["transfer"])}


def effects_headline(results: dict[str, Any]) -> dict[str, float]:
    """Ours' worst success and mean cost ratio over every map, beside A* over the learned costs' worst."""
    cases = [r["steered"] for r in results["rows"]] + [t["steered"] for t in results["transfer"]]
    return {
        "ours_success": min(c["ours"]["success_share"] for c in cases),
        "ours_ratio": max(c["ours"]["mean_cost_ratio"] for c in cases),
        "costs_success": max(c["costs"]["success_share"] for c in cases),
        "no_slip_success": max(c["no_slip"]["success_share"] for c in cases),
        "steps_per_cell": max(r["steps_per_free_cell"] for r in results["rows"]),
        "deaths": max(r["deaths"] for r in results["rows"]),
    }


def draw_rollouts(results: dict[str, Any], out_dir: Path, out: Path) -> Path:
    """The first learned map in colour, with the first scenario's rollouts drawn faint: ours beside A* over the
    learned costs and the learned model planned as if nothing slipped."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from steerable.experiments.terrain import PAINT_SEED
    from steerable.maps.terrain import read_terrain

    row = results["rows"][0]
    terrain = read_terrain(out_dir / "maps" / f"{row['map']}-terrain-{PAINT_SEED}.map")
    names = ("ours", "no_slip", "costs")
    fig, axes = plt.subplots(1, len(names), figsize=(6 * len(names), 6))
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        ax.imshow(terrain.colours, interpolation="nearest")
        shown = row["steered"][name]["shown"][0]
        for rollout in shown["rollouts"]:
            path = np.asarray(rollout["path"])
            colour = "navy" if rollout["success"] else "crimson"
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.0, alpha=0.25)
            if not rollout["success"]:
                ax.plot(path[-1, 0], path[-1, 1], "x", color="crimson", ms=6)
        for x, y in shown["goals"]:
            ax.plot(x, y, "o", color="gold", ms=6, mec="black")
        ax.plot(*shown["start"], "s", color="white", ms=6, mec="black")
        ax.set_title(f"{CONTROLLERS[name].split(':')[0]}: {shown['success_share']:.0%} arrive", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(f"{row['map']} in world {WORLD}: {len(shown['rollouts'])} rollouts each (red: met a hazard)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def effects_markdown(results: dict[str, Any]) -> str:
    """The tables docs/results.md shows."""
    return learning_markdown(results) + "\n\n" + rollouts_markdown(results)


def write_effects_report(results: dict[str, Any], out_dir: str | Path, *, command: str) -> Path:
    """Write results.json, the figure and report.md into ``out_dir``; returns the report's path."""
    out_dir = Path(out_dir)
    write_json_atomic(out_dir / "results.json", results, indent=None)
    figure = draw_rollouts(results, out_dir, out_dir / "figures" / "rollouts.png")
    budget, met = results["budget"], effects_bars(results)
    world = ", ".join(
        f"`{k}` cost {v['cost']:g}"
        + (f" slip {v['slip']:g}" if v.get("slip") else "")
        + (" hazard" if v.get("hazard") else "")
        + (f" one way {v['one_way']}" if v.get("one_way") else "")
        for k, v in results["world"]["terrain"].items()
    )
    lines = [
        "# Reproduction: worlds that push back, learned and steered by a policy",
        "",
        f"Command: `{command}`. Maps: {', '.join(budget['learn_maps'])} (learned), "
        f"{', '.join(budget['transfer_maps'])} (never stepped on), from the Moving AI benchmark with kinds of "
        f"ground painted (`steerable maps terrain`, seed 1; transfer maps seed 2), in the world `{WORLD}`: "
        f"{world}, noise {results['world'].get('noise', 0):g}. {budget['scenarios']} held-out scenarios a map "
        f"(0-2 sub-goals, a fifth round trips, on cells that do not kill), each played {budget['rollouts']} "
        f"times with the world's chance, 4 moves. Wall time {results['wall_seconds']:.0f} s on "
        f"{results['machine'].get('cpus', '?')} CPU cores.",
        "",
        "What is learned: per kind of ground, its cost (the mean of its steps' observed costs), its slip chance "
        "(its slips over its moves), whether it kills (a step onto it ended the run) and the one way it is "
        "entered (a straight move refused, one entered). The agent sees the map, where it stands, where each "
        "move landed and what it cost, never the world. What the planner adds: per leg, the policy of least "
        "expected cost over that model (value iteration over the cells the leg can need), kept to cells from "
        "which the goal is reached with certainty; it acts from wherever the agent lands. The optimal policy "
        "over the true world is what a user with the world file would run (the physical limit).",
        "",
        "## Learning",
        "",
        learning_markdown(results),
        "",
        "## Steering, over rollouts",
        "",
        "Success: the mean share of rollouts that reach every goal with no hazard entered, over the scenarios "
        "whose optimal policy is sure to arrive. Cost / optimal expected: each scenario's mean cost over its "
        "successful rollouts, over the optimal policy's expected cost, averaged.",
        "",
        rollouts_markdown(results),
        "",
        f"Ours at success >= {SUCCESS_BAR:.0%} and mean cost <= {RATIO_BAR} x the optimal expected cost: "
        f"learned maps {'met' if met['learned'] else 'NOT met'}, maps never stepped on "
        f"{'met' if met['transfer'] else 'NOT met'}.",
        "",
        "Not measured here: SB3 (PPO or DQN with HER) on the same env (`steerable/Terrain-v0` plays these worlds).",
        "",
        f"![rollouts](figures/{figure.name})",
        "",
    ]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines), encoding="utf-8")
    return report
