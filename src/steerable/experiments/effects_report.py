"""The effects reproduction's report (`steerable.experiments.effects`): what was learned of each kind beside the
truth, every controller's rollouts on the learned maps and the transfer maps, and a figure of rollouts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from steerable.evaluation.drawing import format_value, new_figure, save_figure
from steerable.experiments.effects import CONTROLLERS, WORLD
from steerable.experiments.report import Report
from steerable.experiments.terrain_report import maps_named, painted_panels
from steerable.words import met, table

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
    return table(
        ["map", "env steps (per free cell)", "deaths", "learn s", "each kind as learned (the truth)"],
        (
            (
                r["map"],
                f"{r['env_steps']:,} ({r['steps_per_free_cell']:.2f})",
                r["deaths"],
                f"{r['train_seconds']:.1f}",
                _kinds(r),
            )
            for r in results["rows"]
        ),
    )


def _cell(v: dict[str, Any]) -> str:
    share, ratio = format_value(v["success_share"], ".1%"), format_value(v["mean_cost_ratio"], ".4f")
    return f"{share} | {v['hazard_share']:.1%} | {ratio} | {v['ms_per_rollout']:.1f}"


def rollouts_markdown(results: dict[str, Any]) -> str:
    """Every controller on every map, learned and never stepped on: success where the optimal policy is sure to
    arrive, the share that met a hazard, mean cost over the optimal expected cost, time a rollout."""
    cases = [(row["map"], row["steered"]) for row in results["rows"]]
    cases += [(f"{t['learned_on']} -> {t['map']} (never stepped on)", t["steered"]) for t in results["transfer"]]
    header = "map, steered by, success (where the optimum is sure), met a hazard, cost / optimal expected, ms a rollout"
    rows = ((name, CONTROLLERS[key], _cell(v)) for name, steered in cases for key, v in steered.items())
    return table(header.split(", "), rows)


def _at_steps(curve: list[dict[str, Any]], steps: int) -> dict[str, Any]:
    """SB3's evaluation at the first point with at least ``steps`` env steps (its last where none has)."""
    return next((c for c in curve if c["env_steps"] >= steps), curve[-1])


def _share_cost(v: dict[str, Any]) -> str:
    ratio = v.get("cost_ratio")
    return f"{v['success_share']:.0%} ({v['hazard_share']:.0%} drowned)" + (f", x{ratio:.3f}" if ratio else "")


def small_world_markdown(results: dict[str, Any]) -> str:
    """Ours beside SB3 DQN on the small world: the env steps and deaths each took, and how each task went, at
    SB3's best and at the steps ours took."""
    small = results["small_world"]
    ours, sb3, budget = small["ours"], small["sb3_dqn"], small["budget"]["sb3_steps"]
    at = [_at_steps(t["curve"], ours["env_steps"]) for t in sb3]
    each = " + ".join(f"{t['steps_to_best']:,}" for t in sb3)
    best = f"{sum(t['steps_to_best'] for t in sb3):,} ({each})"
    at_steps = " / ".join(f"{a['env_steps']:,}" for a in at)
    deaths = [
        sum(t["deaths_to_best"] for t in sb3),
        sum(a["deaths"] for a in at),
        sum(t["final"]["deaths"] for t in sb3),
    ]
    rows = [
        ("ours (one walk; one policy steers both tasks)", f"{ours['env_steps']:,}", ours["deaths"], ours["tasks"]),
        ("SB3 DQN at its best (a model a task)", best, f"{deaths[0]:,}", [t["best"] for t in sb3]),
        ("SB3 DQN at ours' steps (a model a task)", at_steps, f"{deaths[1]:,}", at),
        (f"SB3 DQN after {budget:,} steps a task", f"{2 * budget:,}", f"{deaths[2]:,}", [t["final"] for t in sb3]),
    ]
    header = ["learner", "env steps", "deaths on the way"]
    header += [f"{t['task']}: success (drowned), cost / optimal expected" for t in ours["tasks"]]
    return table(header, ([label, steps, died, *map(_share_cost, shares)] for label, steps, died, shares in rows))


def draw_small_world(results: dict[str, Any], out: Path) -> Path:
    """SB3 DQN's success by env steps on each task of the small world, beside ours' (one walk, both tasks)."""
    small = results["small_world"]
    fig = new_figure((7, 4))
    ax = fig.subplots()
    for task, colour in zip(small["sb3_dqn"], ("tab:blue", "tab:orange"), strict=False):
        curve = task["curve"]
        ax.plot(
            [c["env_steps"] for c in curve],
            [c["success_share"] for c in curve],
            color=colour,
            label=f"SB3 DQN, {task['task']}",
        )
    ours = small["ours"]
    for task, marker in zip(ours["tasks"], ("o", "s"), strict=False):
        ax.plot(ours["env_steps"], task["success_share"], marker, color="black", ms=8, label=f"ours, {task['task']}")
    ax.set_xscale("log")
    ax.set_xlabel("env steps (log)")
    ax.set_ylabel("success share of rollouts")
    ax.set_title(f"{small['map']} in {WORLD}: ice-like swamp between lakes, a ledge on the way round", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out, dpi=100)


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
    row, names = results["rows"][0], ("ours", "no_slip", "costs")
    _, fig, axes = painted_panels(out_dir, row["map"], len(names))
    for ax, name in zip(axes, names, strict=True):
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
    fig.suptitle(f"{row['map']} in world {WORLD}: {len(shown['rollouts'])} rollouts each (red: met a hazard)")
    fig.tight_layout()
    return save_figure(fig, out, dpi=100)


def effects_markdown(results: dict[str, Any]) -> str:
    """The tables docs/results.md shows."""
    return learning_markdown(results) + "\n\n" + rollouts_markdown(results) + "\n\n" + small_world_markdown(results)


def _fill(results: dict[str, Any], figures: Path, *, out: Path) -> dict[str, Any]:
    """Draws the figures (over the painted map in ``out``); the effects template's values."""
    figure = draw_rollouts(results, out, figures / "rollouts.png")
    small_figure = draw_small_world(results, figures / "small-world.png")
    held = effects_bars(results)
    return {
        **maps_named(results),
        "world_name": WORLD,
        "world_line": ", ".join(
            f"`{k}` cost {v['cost']:g}"
            + (f" slip {v['slip']:g}" if v.get("slip") else "")
            + (" hazard" if v.get("hazard") else "")
            + (f" one way {v['one_way']}" if v.get("one_way") else "")
            for k, v in results["world"]["terrain"].items()
        ),
        "noise": results["world"].get("noise", 0),
        "learning": learning_markdown(results),
        "rollouts": rollouts_markdown(results),
        "success_bar": SUCCESS_BAR,
        "ratio_bar": RATIO_BAR,
        "learned_met": met(held["learned"]),
        "transfer_met": met(held["transfer"]),
        "figure": figure.name,
        "small": small_world_markdown(results),
        "small_figure": small_figure.name,
    }


EFFECTS_REPORT = Report("effects", _fill)
"""The effects reproduction's report."""
