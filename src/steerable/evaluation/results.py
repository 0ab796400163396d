"""A steered scenario's result, the one type every way of steering answers with, and the summaries over them.

`ScenarioResult` is one scenario steered by one controller, in one of three shapes: walked once by the test
protocol (a row of ``steerable evaluate``), through key-door stages one after the other (``stages``: a result a
stage), or played many times with a world's chance (``rollouts``). `EvalReport` holds the rows and their summary
(`EvalSummary`, or `RolloutSummary` over rollouts); its ``to_json`` is the ``evaluate --json`` file and the
answer of the page's ``POST /api/steer``. Each shape writes exactly the keys docs/protocol.md names for it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np

from steerable.evaluation.planning import Order
from steerable.maps.grid_map import Pos

WALK_KEYS = (
    "name",
    "success",
    "subgoals_reached",
    "subgoals_total",
    "steps",
    "optimal_steps",
    "optimal_ratio",
    "optimal_tour_steps",
    "path",
    "left_grid",
    "reached",
    "goals_given",
    "subgoals_visited_in_training",
    "reason",
    "cost",
    "optimal_cost",
)
"""A walked row's JSON keys, in the order they are written (the last three only where they say something)."""


@dataclass(frozen=True)
class RolloutPlay:
    """One play of a scenario with the world's chance: every cell stood on (a bump: the same cell twice), whether
    it succeeded, its true cost, whether it ended on a hazard, and how many sub-goals it reached in order."""

    path: list[Pos]
    success: bool
    cost: float
    hazard: bool
    subgoals_reached: int

    def to_json(self) -> dict[str, Any]:
        return {"path": [list(p) for p in self.path], "success": self.success, "cost": self.cost}


@dataclass(frozen=True)
class RolloutStats:
    """What a scenario played many times adds to its result: the plays, and whether the optimal policy over the
    world's truth is sure to arrive (where it is not, the result has no optimal expected cost)."""

    plays: list[RolloutPlay]
    optimal_success: bool

    @property
    def success_share(self) -> float:
        return sum(p.success for p in self.plays) / len(self.plays)

    @property
    def hazard_share(self) -> float:
        return sum(p.hazard for p in self.plays) / len(self.plays)

    def arrived_costs(self) -> np.ndarray:
        """The true costs of the plays that succeeded."""
        return np.array([p.cost for p in self.plays if p.success])

    @property
    def cost_std(self) -> float | None:
        costs = self.arrived_costs()
        return float(costs.std()) if len(costs) else None


@dataclass(frozen=True)
class ScenarioResult:
    """One scenario steered by one controller (the module's doc: walked once, through stages, or played many
    times). Over rollouts, ``steps`` and ``cost`` are the means of the plays that succeeded (None where none
    did), ``optimal_cost`` the least expected cost over the true world, ``optimal_ratio`` their ratio, and the
    sub-goals reached those every play reached."""

    name: str
    success: bool
    """Target reached, and every sub-goal reached on the way (through stages: every stage cleared; over
    rollouts: every play)."""
    subgoals_reached: int
    subgoals_total: int
    steps: float | None
    """Steps walked (a whole number, but over rollouts)."""
    optimal_steps: int | None
    """Steps of the BFS oracle under the same protocol and order: the physical limit through that order (None
    when no path answers the scenario, or nothing walked it: a benchmark query's 8 moves, rollouts)."""
    optimal_ratio: float | None
    """``steps / optimal_steps`` (with 0 optimal steps, ``steps + 1``), or of costs where moves differ in cost."""
    optimal_tour_steps: int | None
    """BFS length through the best order of sub-goals (with none, the oracle's steps: with 8 moves, those of
    its least-cost path)."""
    path: list[Pos]
    """Every cell stood on from the start (through stages, one stage's after another's; over rollouts, the start:
    each play has its own)."""
    left_grid: bool
    reached: list[bool]
    """Per sub-goal, in listed order."""
    goals_given: list[Pos]
    """Every goal the controller was given, in order (the target last, if it was given)."""
    subgoals_visited_in_training: list[bool] | None = None
    """Per sub-goal: was the cell visited in the trajectories the controller learned from (None: unknown)."""
    reason: str | None = None
    """Why the scenario was not steered: no path joins its cells (None: it was steered)."""
    cost: float | None = None
    """The path's cost, every move's cost added (a benchmark query's, a terrain run's in a world, 8 moves)."""
    optimal_cost: float | None = None
    """The optimum's cost (a benchmark query's: the scenario file's for 8 moves, BFS for 4; None: no path)."""
    stages: list[ScenarioResult] | None = None
    """Key-door: the stages played, a result each (a stage not cleared is the last)."""
    stages_cleared: int | None = None
    """Key-door: the stages whose door was entered holding its key."""
    rollouts: RolloutStats | None = None
    """Played many times with the world's chance: the plays."""

    def to_json(self) -> dict[str, Any]:
        """The row as docs/protocol.md names its keys (walked, through stages, or over rollouts)."""
        if self.stages is not None:
            return self._stages_json(self.stages)
        if self.rollouts is not None:
            return self._rollouts_json(self.rollouts)
        # key by key (asdict deep-copies every cell of a path: 0.4 s for 100 long benchmark paths)
        data = {key: getattr(self, key) for key in WALK_KEYS}
        data["path"] = [list(p) for p in self.path]
        data["goals_given"] = [list(p) for p in self.goals_given]
        data["reached"] = list(self.reached)
        if self.subgoals_visited_in_training is not None:
            data["subgoals_visited_in_training"] = list(self.subgoals_visited_in_training)
        for key in ("reason", "cost", "optimal_cost"):
            if data[key] is None and not (key == "optimal_cost" and self.cost is not None):
                del data[key]  # only where they say something
        return data

    def _stages_json(self, stages: list[ScenarioResult]) -> dict[str, Any]:
        return {
            "name": self.name,
            "success": self.success,
            "stages_cleared": self.stages_cleared,
            "subgoals_reached": self.subgoals_reached,
            "subgoals_total": self.subgoals_total,
            "steps": self.steps,
            "optimal_steps": self.optimal_steps,
            "optimal_ratio": self.optimal_ratio,
            "stages": [r.to_json() for r in stages],
            "path": [[*p, k] for k, r in enumerate(stages) for p in r.path],  # [x, y, stage]
        }

    def _rollouts_json(self, rollouts: RolloutStats) -> dict[str, Any]:
        goals = [list(g) for g in self.goals_given]
        return {
            "name": self.name,
            "success": self.success,
            "subgoals_total": self.subgoals_total,
            "steps": self.steps,
            "goals_given": goals,
            "start": list(self.path[0]),
            "goals": goals,
            "success_share": rollouts.success_share,
            "hazard_share": rollouts.hazard_share,
            "mean_cost": self.cost,
            "cost_std": rollouts.cost_std,
            "optimal_expected_cost": self.optimal_cost,
            "optimal_success": rollouts.optimal_success,
            "cost_ratio": self.optimal_ratio,
            "rollouts": [p.to_json() for p in rollouts.plays],
        }


@dataclass(frozen=True)
class EvalSummary:
    """Aggregates over the scenarios of one evaluation.

    ``mean_steps`` and ``mean_optimal_ratio`` average the successful scenarios only (None when none succeeded),
    since a run cut short by leaving the grid has few steps without being efficient.
    """

    n: int
    success_rate: float
    subgoal_hit_rate: float
    mean_steps: float | None
    mean_optimal_ratio: float | None

    @classmethod
    def of(cls, results: Sequence[ScenarioResult]) -> EvalSummary:
        wins = [r for r in results if r.success]
        total_subgoals = sum(r.subgoals_total for r in results)
        hits = sum(r.subgoals_reached for r in results)
        ratios = [r.optimal_ratio for r in wins if r.optimal_ratio is not None]  # none without the yardstick
        steps = [r.steps for r in wins if r.steps is not None]
        return cls(
            n=len(results),
            success_rate=len(wins) / len(results) if results else 0.0,
            subgoal_hit_rate=hits / total_subgoals if total_subgoals else 1.0,
            mean_steps=float(np.mean(steps)) if steps else None,
            mean_optimal_ratio=float(np.mean(ratios)) if ratios else None,
        )


@dataclass(frozen=True)
class RolloutSummary:
    """Over scenarios played many times: the mean success share on the scenarios whose optimal policy is sure to
    arrive, the mean hazard share over all, and the mean and largest ratio of their mean cost over the optimal
    expected cost (the sure ones')."""

    scenarios: int
    sure_scenarios: int
    success_share: float | None
    hazard_share: float | None
    mean_cost_ratio: float | None
    max_cost_ratio: float | None

    @classmethod
    def of(cls, results: Sequence[ScenarioResult]) -> RolloutSummary:
        played = [(r, r.rollouts) for r in results if r.rollouts is not None]
        sure = [(r, stats) for r, stats in played if stats.optimal_success]
        ratios = [r.optimal_ratio for r, _ in sure if r.optimal_ratio is not None]
        return cls(
            scenarios=len(results),
            sure_scenarios=len(sure),
            success_share=float(np.mean([stats.success_share for _, stats in sure])) if sure else None,
            hazard_share=float(np.mean([stats.hazard_share for _, stats in played])) if played else None,
            mean_cost_ratio=float(np.mean(ratios)) if ratios else None,
            max_cost_ratio=float(np.max(ratios)) if ratios else None,
        )


Summary = TypeVar("Summary", EvalSummary, RolloutSummary)


@dataclass(frozen=True)
class EvalReport(Generic[Summary]):
    """Every scenario's result and their summary (`EvalSummary`, or over rollouts `RolloutSummary`); ``to_json``
    is the ``evaluate --json`` file (docs/protocol.md)."""

    scenarios: list[ScenarioResult]
    summary: Summary
    controller: str = ""
    order: str = Order.NEAREST.value
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "scenarios": [r.to_json() for r in self.scenarios],
            "summary": asdict(self.summary),
            "controller": self.controller,
            "order": self.order,
            "source": self.source,
            **({"meta": self.meta} if self.meta else {}),
        }


def mean_of(values: Sequence[float | None]) -> float | None:
    """The mean of the values that are there (None when none is: a seed that steered no scenario)."""
    known = [v for v in values if v is not None]
    return sum(known) / len(known) if known else None


def ratio_to_optimum(steps: float, optimal_steps: float) -> float:
    """Steps (or costs) over the physical limit; a scenario with nothing to walk (0 optimal) counts steps + 1."""
    return steps / optimal_steps if optimal_steps else float(steps + 1)
