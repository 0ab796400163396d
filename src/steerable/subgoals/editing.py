"""Memory editing (docs/protocol.md, Method, steps 3 and 4): a finished trajectory becomes hindsight sub-goal samples.

Forward: for a step t from ``p_t`` with action ``a_t``, a goal ``g = p_u`` with ``u > t`` ("future" strategy;
some near-future goals are drawn too), first reached again at ``u* = min{u' > t : p_u' = g}``, gives the
sample ``(p_t, g, a_t, R)`` with ``R = gamma^(u* - t - 1) r_g``. Without shaping ``r_g = r'``; with shaping
(the paper's Eq. 5) ``r_g = r' + (dist_short(p_t, g) - (u* - t))``: one point off for every step above the
shortest path (BFS distance, so walls count).

Backward: the trajectory reversed, ``p_T .. p_0``, with the actions the inverse module predicts for each
reversed step, ``a_hat = argmax f(p_{t+1}, p_t)``; steps that did not move are dropped (the off-grid last step
is dropped before either direction). Then the same editing.

All functions here are pure: positions in, arrays out. The work is done on many walks at once
(`edit_walks` on concatenated `Segments`, cell numbers in and out); the one-trajectory functions
(`edit_episode`, `edit_pairs`, `reverse_trajectory`, `wrong_moves`) are the same code for one walk.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from steerable.config import TrainConfig
from steerable.maps.grid_map import GridMap, tabulate
from steerable.planning.bfs import all_pairs_distances


class EditSettings(NamedTuple):
    """How walks are edited into D_s; the defaults are `TrainConfig`'s (`EditSettings.of` takes a config's)."""

    goals_per_step: int = TrainConfig.goals_per_step
    """K: sub-goals sampled for every step."""
    near_fraction: float = TrainConfig.near_fraction
    """Share of the K goals drawn from the near future, ``u`` in ``t+1 .. t+near_window``."""
    near_window: int = TrainConfig.near_window
    """How far the near future reaches, in steps."""
    gamma: float = TrainConfig.gamma
    """Discount of the sub-goal returns."""
    subgoal_reward: float = TrainConfig.subgoal_reward
    """r': the reward for reaching a sub-goal (before shaping)."""
    shaping: bool = TrainConfig.shaping
    """Subtract one point for every step above the shortest path (the paper's reward shaping, Eq. 5)."""
    reverse_cost: str = TrainConfig.reverse_cost
    """With step costs: what a reversed step costs, ``entered`` or ``forward`` (`TrainConfig.reverse_cost`)."""

    @classmethod
    def of(cls, config: TrainConfig) -> EditSettings:
        return cls(*(getattr(config, name) for name in cls._fields))


class EditedSamples(NamedTuple):
    positions: np.ndarray
    """(M, 2) int64 ``[x, y]`` the agent stood on."""
    goals: np.ndarray
    """(M, 2) int64 ``[x, y]`` the hindsight sub-goal."""
    actions: np.ndarray
    """(M,) int64 the action taken there."""
    returns: np.ndarray
    """(M,) float32 R."""

    @classmethod
    def empty(cls) -> EditedSamples:
        z = np.zeros((0, 2), dtype=np.int64)
        return cls(z, z.copy(), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.float32))


def trim_off_grid(positions: np.ndarray, actions: np.ndarray, left_grid: bool) -> tuple[np.ndarray, np.ndarray]:
    """Drop the last step if it left the grid (the agent did not arrive anywhere)."""
    if left_grid and len(actions):
        return positions[:-1], actions[:-1]
    return positions, actions


class Segments(NamedTuple):
    """Walks concatenated, for editing many at once: walk ``i`` is ``lengths[i]`` steps on map ``stages[i]``."""

    cells: np.ndarray
    """(sum(lengths) + S,) int64: each walk's cells ``c_0 .. c_T`` in turn."""
    actions: np.ndarray
    """(sum(lengths),) int64: each walk's actions ``a_0 .. a_{T-1}`` in turn."""
    lengths: np.ndarray
    """(S,) int64: steps per walk."""
    stages: np.ndarray
    """(S,) int64: which map each walk is on."""

    @classmethod
    def of(cls, cells: Sequence[np.ndarray], actions: Sequence[np.ndarray], stages: Sequence[int]) -> Segments:
        lengths = np.array([len(a) for a in actions], dtype=np.int64)
        return cls(
            np.concatenate(cells).astype(np.int64) if len(cells) else np.zeros(0, dtype=np.int64),
            np.concatenate(actions).astype(np.int64) if len(actions) else np.zeros(0, dtype=np.int64),
            lengths,
            np.asarray(stages, dtype=np.int64).reshape(len(lengths)),
        )

    @property
    def action_start(self) -> np.ndarray:
        return np.cumsum(self.lengths) - self.lengths

    @property
    def cell_start(self) -> np.ndarray:
        return self.action_start + np.arange(len(self.lengths))

    def step_walk(self) -> np.ndarray:
        """(sum(lengths),) the walk of every step."""
        return np.repeat(np.arange(len(self.lengths)), self.lengths)

    def cell_walk(self) -> np.ndarray:
        """(len(cells),) the walk of every cell."""
        return np.repeat(np.arange(len(self.lengths)), self.lengths + 1)

    def step_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Global indices into ``cells`` of every step's start and end."""
        walk = self.step_walk()
        here = np.arange(len(self.actions)) + walk  # a walk's k-th step starts at cell_start + k
        return here, here + 1

    def keep_steps(self, kept: np.ndarray) -> Segments:
        """The walks with only the steps ``kept`` (bool, one per step), each dropped step's end cell going with
        it: a walk's first cell always stays."""
        kept_cells = np.ones(len(self.cells), dtype=bool)
        kept_cells[self.step_cells()[1]] = kept
        lengths = np.bincount(self.step_walk()[kept], minlength=len(self.lengths)).astype(np.int64)
        return Segments(self.cells[kept_cells], self.actions[kept], lengths, self.stages)


def sample_goal_pairs(
    lengths: np.ndarray, settings: EditSettings, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(walk, t, u)``: K pairs per step t of ``0 .. T - 1`` of each walk, with ``t < u <= T``."""
    lengths = np.asarray(lengths, dtype=np.int64)
    walk = np.repeat(np.arange(len(lengths)), lengths * settings.goals_per_step)
    steps = np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    t = np.repeat(steps, settings.goals_per_step)
    end = lengths[walk]
    near = rng.random(t.shape) < settings.near_fraction
    hi = np.where(near, np.minimum(t + settings.near_window, end), end)
    u = t + 1 + np.floor(rng.random(t.shape) * (hi - t)).astype(np.int64)
    return walk, t, np.minimum(u, hi)


def previous_visits(segments: Segments) -> np.ndarray:
    """For every cell index, the index of the same walk's previous visit to that cell (-1 for a first visit)."""
    key = segments.cell_walk() * (int(segments.cells.max(initial=0)) + 1) + segments.cells
    order = np.argsort(key, kind="stable")  # visits of one cell in one walk, in the order they happened
    again = key[order[1:]] == key[order[:-1]]
    previous = np.full(len(key), -1, dtype=np.int64)
    previous[order[1:][again]] = order[:-1][again]
    return previous


def first_arrivals(segments: Segments, walk: np.ndarray, t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices into ``segments.cells`` of ``p_t`` and of ``p_u*``, u* the first arrival after t at the cell
    ``p_u`` (``t < u* <= u``), for pairs ``(walk, t, u)``."""
    start = segments.cell_start[walk]
    here = start + t
    # u*: the first return to p_u after t. Walk back from u over earlier visits of that cell while they lie
    # after t; most pairs stop at once, a pair stops for good when no earlier visit is left.
    first = start + u
    previous = previous_visits(segments)
    active = np.arange(len(first))
    while active.size:
        back = previous[first[active]]
        later = back > here[active]
        active = active[later]
        first[active] = back[later]
    return here, first


class EditedCells(NamedTuple):
    """Hindsight samples on cell numbers: the walk's map, where the agent stood, the goal, action and R."""

    stages: np.ndarray
    cells: np.ndarray
    goals: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    """(M,) float32."""


def edit_segment_pairs(
    segments: Segments,
    walk: np.ndarray,
    t: np.ndarray,
    u: np.ndarray,
    *,
    distances: np.ndarray | None,
    settings: EditSettings,
    step_costs: np.ndarray | None = None,
) -> EditedCells:
    """The samples of the given ``(walk, t, u)`` pairs (deterministic; `sample_goal_pairs` draws them).

    ``distances`` (maps, C, C) are the BFS distances on each map, for shaping. ``step_costs`` (one per step,
    NaN where unknown) are what each step cost: a sample's reward then loses its segment's cost, and a sample
    whose segment holds an unknown cost is dropped. Pairs whose goal is where the agent already stands (a loop
    back to ``p_t``) are dropped.
    """
    here, first = first_arrivals(segments, walk, t, u)
    keep = segments.cells[first] != segments.cells[here]
    walk, t, here, first = walk[keep], t[keep], here[keep], first[keep]
    paid = None
    if step_costs is not None:  # a segment's steps are the walk's steps here - walk .. first - walk - 1
        summed = np.concatenate([[0.0], np.cumsum(np.asarray(step_costs, dtype=np.float64))])
        paid = summed[first - walk] - summed[here - walk]
        known = np.isfinite(paid)
        walk, t, here, first, paid = walk[known], t[known], here[known], first[known], paid[known]
    steps = (first - here).astype(np.float64)
    reward = np.full(len(t), settings.subgoal_reward, dtype=np.float64)
    if paid is not None:
        reward -= paid
    stages = segments.stages[walk]
    if settings.shaping and len(t):
        assert distances is not None, "shaping needs the maps' distances"
        reward += distances[stages, segments.cells[here], segments.cells[first]] - steps
    returns = (settings.gamma ** (steps - 1) * reward).astype(np.float32)
    actions = segments.actions[segments.action_start[walk] + t]
    return EditedCells(stages, segments.cells[here], segments.cells[first], actions, returns)


def reverse_segments(segments: Segments, inverse_actions: np.ndarray) -> Segments:
    """Every walk backwards, ``p_T .. p_0``, with ``inverse_actions`` (one per step, predicted for
    ``p_{t+1} -> p_t``). Steps that did not move are dropped, so every reversed step is a real move."""
    here, there = segments.step_cells()
    moves = segments._replace(actions=np.asarray(inverse_actions, dtype=np.int64))
    moves = moves.keep_steps(segments.cells[here] != segments.cells[there])
    # each walk's cells and moves, walk by walk, latest first
    cells = np.lexsort((-np.arange(len(moves.cells)), moves.cell_walk()))
    steps = np.lexsort((-np.arange(len(moves.actions)), moves.step_walk()))
    return Segments(moves.cells[cells], moves.actions[steps], moves.lengths, moves.stages)


def reverse_step_costs(segments: Segments, step_costs: np.ndarray, settings: EditSettings) -> np.ndarray:
    """What each step of ``reverse_segments(segments, ...)`` costs, in its order, from the forward walks'
    ``step_costs``. The step ``p_{k+1} -> p_k`` enters ``p_k``: with ``settings.reverse_cost`` ``entered``, it
    costs what entering ``p_k`` was observed to cost (the forward step that arrived there; NaN for a walk's
    first cell, never entered); with ``forward`` (the paper's assumption), what the step ``p_k -> p_{k+1}``
    cost, which is the cost of ``p_{k+1}``: wrong wherever two cells' kinds differ."""
    order = reverse_segments(segments, np.arange(len(segments.actions))).actions  # each reversed step's origin
    if settings.reverse_cost == "forward":
        return step_costs[order]
    here, there = segments.step_cells()
    moved = segments.cells[here] != segments.cells[there]
    arrival = np.full(len(segments.cells), np.nan)  # what entering each cell of a walk cost, when it was entered
    arrival[there[moved]] = step_costs[moved]
    walk = segments.cell_walk()
    entered = np.where(np.isfinite(arrival), np.arange(len(arrival)), -1)
    entered = np.maximum.accumulate(entered)  # the latest entry at or before each cell, within its walk or not
    known = entered >= segments.cell_start[walk]
    last_entry = np.where(known, arrival[np.maximum(entered, 0)], np.nan)
    return last_entry[here[order]]


def wrong_segment_moves(segments: Segments, next_cells: np.ndarray) -> np.ndarray:
    """(sum(lengths),) bool: the action does not take ``c_t`` to ``c_{t+1}`` under the map's own dynamics
    (``next_cells`` (maps, C, 4))."""
    here, there = segments.step_cells()
    stages = segments.stages[segments.step_walk()]
    return next_cells[stages, segments.cells[here], segments.actions] != segments.cells[there]


def cut_at_first_wrong(segments: Segments, wrong: np.ndarray) -> Segments:
    """Each walk up to its first wrong step (a wrong step breaks the chain of positions)."""
    walk = segments.step_walk()
    wrong_so_far = np.cumsum(wrong) - np.concatenate([[0], np.cumsum(wrong)])[segments.action_start][walk]
    return segments.keep_steps(wrong_so_far == 0)


class WalkEdit(NamedTuple):
    samples: EditedCells
    reverse_steps: int
    """Steps in the reversed walks."""
    wrong_reverse: int
    """Reversed steps whose predicted action the env says is wrong."""


def edit_walks(
    segments: Segments,
    *,
    left_grid: np.ndarray,
    inverse_actions: np.ndarray | None,
    maps: Sequence[GridMap],
    settings: EditSettings,
    rng: np.random.Generator,
    drop_wrong_reverse: bool = False,
    step_costs: np.ndarray | None = None,
) -> WalkEdit:
    """Forward editing of many walks at once, and backward editing when ``inverse_actions`` (one per step) are
    given; walk ``i`` is on ``maps[segments.stages[i]]``. The samples of every forward walk come first, then
    those of every reversed one.

    ``drop_wrong_reverse`` cuts each reversed walk at the first step the env's dynamics contradict.
    ``step_costs`` (one per step) are what each step of the walks cost (a terrain task); a reversed step then
    costs what ``settings.reverse_cost`` says (`reverse_step_costs`).
    """
    # The off-grid last step of a walk that left the grid goes, before either direction.
    last = segments.action_start + segments.lengths - 1
    dropped = last[np.asarray(left_grid, dtype=bool) & (segments.lengths > 0)]
    if len(dropped):
        kept_steps = np.ones(len(segments.actions), dtype=bool)
        kept_steps[dropped] = False
        segments = segments.keep_steps(kept_steps)
        if inverse_actions is not None:
            inverse_actions = np.asarray(inverse_actions)[kept_steps]
        if step_costs is not None:
            step_costs = np.asarray(step_costs)[kept_steps]
    parts = [segments]
    costs = [step_costs]
    reverse_steps = wrong = 0
    if inverse_actions is not None:
        reverse = reverse_segments(segments, inverse_actions)
        reverse_costs = None
        if step_costs is not None:
            reverse_costs = reverse_step_costs(segments, np.asarray(step_costs, dtype=np.float64), settings)
        next_cells = _stacked_next_cells(tuple(maps))
        bad = wrong_segment_moves(reverse, next_cells)
        reverse_steps, wrong = len(reverse.actions), int(bad.sum())
        if drop_wrong_reverse and wrong:
            kept = cut_at_first_wrong(reverse._replace(actions=np.arange(len(reverse.actions))), bad).actions
            reverse = cut_at_first_wrong(reverse, bad)
            reverse_costs = reverse_costs[kept] if reverse_costs is not None else None
        parts.append(reverse)
        costs.append(reverse_costs)
    distances = _stacked_distances(tuple(maps)) if settings.shaping else None
    edited = []
    for part, part_costs in zip(parts, costs, strict=True):
        walk, t, u = sample_goal_pairs(part.lengths, settings, rng)
        edited.append(
            edit_segment_pairs(part, walk, t, u, distances=distances, settings=settings, step_costs=part_costs)
        )
    samples = EditedCells(*(np.concatenate(cols) for cols in zip(*edited, strict=True)))
    return WalkEdit(samples, reverse_steps, wrong)


@lru_cache(maxsize=16)
def _stacked_next_cells(maps: tuple[GridMap, ...]) -> np.ndarray:
    """(maps, C, 4) `tabulate`'s next cells; cached, since walks edited one at a time would stack them anew."""
    stacked = np.stack([tabulate(m).next_cell for m in maps])
    stacked.setflags(write=False)
    return stacked


@lru_cache(maxsize=16)
def _stacked_distances(maps: tuple[GridMap, ...]) -> np.ndarray:
    """(maps, C, C) `all_pairs_distances`, cached like `_stacked_next_cells`."""
    stacked = np.stack([all_pairs_distances(m) for m in maps])
    stacked.setflags(write=False)
    return stacked


def _one_walk(positions: np.ndarray, actions: np.ndarray, grid_map: GridMap) -> Segments:
    return Segments.of([grid_map.cells_of(np.asarray(positions, dtype=np.int64))], [np.asarray(actions)], [0])


def _on_positions(samples: EditedCells, grid_map: GridMap) -> EditedSamples:
    return EditedSamples(
        grid_map.positions_of(samples.cells).reshape(-1, 2),
        grid_map.positions_of(samples.goals).reshape(-1, 2),
        samples.actions,
        samples.returns,
    )


def edit_pairs(
    positions: np.ndarray,
    actions: np.ndarray,
    t: np.ndarray,
    u: np.ndarray,
    *,
    grid_map: GridMap,
    settings: EditSettings,
) -> EditedSamples:
    """The samples of the given ``(t, u)`` pairs of one trajectory (`edit_segment_pairs` for one walk)."""
    if len(t) == 0:
        return EditedSamples.empty()
    distances = _stacked_distances((grid_map,)) if settings.shaping else None
    samples = edit_segment_pairs(
        _one_walk(positions, actions, grid_map),
        np.zeros(len(t), dtype=np.int64),
        np.asarray(t),
        np.asarray(u),
        distances=distances,
        settings=settings,
    )
    return _on_positions(samples, grid_map)


def reverse_trajectory(positions: np.ndarray, inverse_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The trajectory backwards, ``p_T .. p_0``, with ``inverse_actions[t]`` (predicted for ``p_{t+1} -> p_t``).

    Steps that did not move are dropped, so every reversed step is a real move.
    """
    positions = np.asarray(positions, dtype=np.int64)
    width = int(positions[:, 0].max(initial=0)) + 1  # any width that numbers the positions apart
    cells = positions[:, 1] * width + positions[:, 0]
    reverse = reverse_segments(Segments.of([cells], [np.zeros(len(cells) - 1)], [0]), inverse_actions)
    return np.stack([reverse.cells % width, reverse.cells // width], axis=1), reverse.actions


def wrong_moves(positions: np.ndarray, actions: np.ndarray, grid_map: GridMap) -> np.ndarray:
    """(T,) bool: the action does not take ``p_t`` to ``p_{t+1}`` under the map's own dynamics."""
    return wrong_segment_moves(_one_walk(positions, actions, grid_map), _stacked_next_cells((grid_map,)))


class EpisodeEdit(NamedTuple):
    samples: EditedSamples
    reverse_steps: int
    """Steps in the reversed trajectory."""
    wrong_reverse: int
    """Reversed steps whose predicted action the env says is wrong."""


def edit_episode(
    positions: np.ndarray,
    actions: np.ndarray,
    *,
    left_grid: bool,
    inverse_actions: np.ndarray | None,
    grid_map: GridMap,
    settings: EditSettings,
    rng: np.random.Generator,
    drop_wrong_reverse: bool = False,
) -> EpisodeEdit:
    """Forward editing, and backward editing when ``inverse_actions`` (one per step) are given (`edit_walks`
    for one trajectory).

    ``drop_wrong_reverse`` removes reversed steps the env's dynamics contradict (then the reversed trajectory is
    cut there, since a wrong step breaks the chain of positions).
    """
    actions = np.asarray(actions)
    if inverse_actions is not None:
        inverse_actions = np.asarray(inverse_actions)[: len(actions)]
    edit = edit_walks(
        _one_walk(positions, actions, grid_map),
        left_grid=np.array([left_grid]),
        inverse_actions=inverse_actions,
        maps=[grid_map],
        settings=settings,
        rng=rng,
        drop_wrong_reverse=drop_wrong_reverse,
    )
    return EpisodeEdit(_on_positions(edit.samples, grid_map), edit.reverse_steps, edit.wrong_reverse)
