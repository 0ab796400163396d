"""The reports' own tables and figures (spreads over seeds, heat maps, training curves, paths on real maps); reads
results, never trains. What steering itself looks like is `steerable.evaluation.drawing`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from steerable.evaluation.drawing import draw_map, format_value, new_figure, save_figure
from steerable.evaluation.protocol import mean_of
from steerable.maps.grid_map import GridMap


def format_spread(values: Sequence[float | None], spec: str) -> str:
    """The mean over seeds or trials, with the range in brackets when there are several."""
    known = [v for v in values if v is not None]
    mean = format_value(mean_of(known), spec)
    if len(values) == 1 or not known:
        return mean
    return f"{mean} ({format_value(min(known), spec)}-{format_value(max(known), spec)})"


def steered_paths(scenarios: Sequence[dict[str, Any]]) -> tuple[list[Any], list[str]]:
    """The paths of steered scenarios (their results' JSON), and a label each: its steps, and whether it failed."""
    labels = [f"{s['steps']} steps" + ("" if s["success"] else " (failed)") for s in scenarios]
    return [s["path"] for s in scenarios], labels


def shaping_verdict(with_shaping: float, without: float) -> str:
    """Whether the paper's "shaping shortens paths" holds, from steps/optimal with and without it, and why not
    when both already walk shortest paths."""
    verdict = "holds" if with_shaping < without - 0.005 else "does not hold"
    reason = (
        ": the pairs SIL reaches are those where it already walks a shortest path, so shaping has nothing to "
        "remove, and the ones behind walls it does not reach either way."
    )
    return f"The paper's claim that shaping shortens paths {verdict} here" + (
        reason if max(with_shaping, without) < 1.01 else "."
    )


def draw_heatmaps(panels: Sequence[tuple[str, GridMap, np.ndarray]], out: str | Path) -> Path:
    """Visit-count heat maps side by side, blue (rarely) to red (often), log-scaled (the paper's Fig. 4)."""
    fig = new_figure(figsize=(3.6 * len(panels), 3.8))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (title, grid_map, counts) in zip(axes, panels, strict=True):
        draw_map(ax, grid_map, heat=np.log1p(np.asarray(counts, dtype=float)))
        ax.set_title(title, fontsize=8)
    fig.tight_layout()
    return save_figure(fig, out)


def draw_training_curves(runs: Sequence[Sequence[dict[str, float]]], out: str | Path) -> Path:
    """Success rate, episode length and inverse-module accuracy against episodes, one line per seed."""
    fig = new_figure(figsize=(11, 3.2))
    axes = fig.subplots(1, 3)
    keys = (
        ("charts/success_rate", "success rate (last 100 episodes)"),
        ("charts/episodic_length", "episode length"),
        ("inverse/accuracy", "inverse module accuracy (held out)"),
    )
    for ax, (key, label) in zip(axes, keys, strict=True):
        for seed, rows in enumerate(runs):
            ax.plot([r["episodes"] for r in rows], [r[key] for r in rows], linewidth=1, label=f"seed {seed}")
        ax.set_xlabel("episodes", fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, out)


MapPaths = tuple[GridMap, str, Sequence[Sequence[Sequence[int]]]]
"""A map, its title, and paths of ``[x, y]`` cells over it."""


def draw_paths_on_maps(panels: Sequence[MapPaths], out: str | Path) -> Path:
    """One panel a map: its walls, and paths of ``[x, y]`` cells over them (a green start, a red end)."""
    fig = new_figure((4 * len(panels), 4.3))
    for ax, (grid_map, title, paths) in zip(fig.subplots(1, len(panels), squeeze=False)[0], panels, strict=True):
        ax.imshow(grid_map.wall_mask, cmap="Greys", interpolation="nearest")
        for path in paths:
            xs, ys = zip(*path, strict=True)
            ax.plot(xs, ys, linewidth=1.2)
            ax.plot([xs[0]], [ys[0]], "o", markersize=3, color="green")
            ax.plot([xs[-1]], [ys[-1]], "s", markersize=3, color="red")
        ax.set_title(f"{title} ({grid_map.width} x {grid_map.height})", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    return save_figure(fig, out)


def draw_benchmark_paths(maps_dir: Path, shown: Sequence[tuple[str, Sequence[Any]]], out: str | Path) -> Path | None:
    """`draw_paths_on_maps` over the benchmark maps of ``maps_dir``: a panel each ``(name, paths)`` of ``shown``
    that has paths (None where none has)."""
    panels = [(GridMap.from_file(maps_dir / f"{name}.map"), name, paths) for name, paths in shown if paths]
    return draw_paths_on_maps(panels, out) if panels else None
