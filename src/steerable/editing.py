"""Memory editing (SPEC, method steps 3 and 4): a finished trajectory becomes hindsight sub-goal samples.

Forward: for a step t from ``p_t`` with action ``a_t``, a goal ``g = p_u`` with ``u > t`` ("future" strategy;
some near-future goals are drawn too), first reached again at ``u* = min{u' > t : p_u' = g}``, gives the
sample ``(p_t, g, a_t, R)`` with ``R = gamma^(u* - t - 1) r_g``. Without shaping ``r_g = r'``; with shaping
(the paper's Eq. 5) ``r_g = r' + (dist_short(p_t, g) - (u* - t))``: one point off for every step above the
shortest path (BFS distance, so walls count).

Backward: the trajectory reversed, ``p_T .. p_0``, with the actions the inverse module predicts for each
reversed step, ``a_hat = argmax f(p_{t+1}, p_t)``; steps that did not move are dropped (the off-grid last step
is dropped before either direction). Then the same editing.

All functions here are pure: positions in, arrays out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from steerable.envs.maps import GridMap
from steerable.envs.vector import tabulate
from steerable.planning import all_pairs_distances


class EditSettings(NamedTuple):
    goals_per_step: int = 4
    """K: sub-goals sampled for every step."""
    near_fraction: float = 0.5
    """Share of the K goals drawn from the near future, ``u`` in ``t+1 .. t+near_window``."""
    near_window: int = 4
    """How far the near future reaches, in steps."""
    gamma: float = 0.99
    """Discount of the sub-goal returns."""
    subgoal_reward: float = 1.0
    """r': the reward for reaching a sub-goal (before shaping)."""
    shaping: bool = True
    """Subtract one point for every step above the shortest path (the paper's reward shaping, Eq. 5)."""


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

    @classmethod
    def concat(cls, parts: list[EditedSamples]) -> EditedSamples:
        parts = [p for p in parts if len(p.actions)]
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate(cols) for cols in zip(*parts, strict=True)))


def trim_off_grid(positions: np.ndarray, actions: np.ndarray, left_grid: bool) -> tuple[np.ndarray, np.ndarray]:
    """Drop the last step if it left the grid (the agent did not arrive anywhere)."""
    if left_grid and len(actions):
        return positions[:-1], actions[:-1]
    return positions, actions


def sample_goal_steps(
    num_steps: int, settings: EditSettings, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, u)`` pairs: K per step t of ``0 .. num_steps - 1``, with ``t < u <= num_steps``."""
    t = np.repeat(np.arange(num_steps), settings.goals_per_step)
    near = rng.random(t.shape) < settings.near_fraction
    hi = np.where(near, np.minimum(t + settings.near_window, num_steps), num_steps)
    u = t + 1 + np.floor(rng.random(t.shape) * (hi - t)).astype(np.int64)
    return t, np.minimum(u, hi)


def edit_pairs(
    positions: np.ndarray,
    actions: np.ndarray,
    t: np.ndarray,
    u: np.ndarray,
    *,
    grid_map: GridMap,
    settings: EditSettings,
) -> EditedSamples:
    """The samples of the given ``(t, u)`` pairs (deterministic; `edit_forward` draws the pairs).

    Pairs whose goal is where the agent already stands (a loop back to ``p_t``) are dropped.
    """
    positions = np.asarray(positions, dtype=np.int64)
    if len(t) == 0:
        return EditedSamples.empty()
    cells = grid_map.cells_of(positions)
    index = np.arange(len(cells))
    same = cells[u][:, None] == cells[None, :]
    first = same & (index[None, :] > t[:, None]) & (index[None, :] <= u[:, None])
    u_star = np.argmax(first, axis=1)
    keep = cells[u_star] != cells[t]
    t, u_star = t[keep], u_star[keep]
    steps = (u_star - t).astype(np.float64)
    reward = np.full(len(t), settings.subgoal_reward, dtype=np.float64)
    if settings.shaping:
        shortest = all_pairs_distances(grid_map)[cells[t], cells[u_star]]
        reward += shortest - steps
    returns = (settings.gamma ** (steps - 1) * reward).astype(np.float32)
    return EditedSamples(positions[t], positions[u_star], np.asarray(actions, dtype=np.int64)[t], returns)


def edit_forward(
    positions: np.ndarray,
    actions: np.ndarray,
    *,
    grid_map: GridMap,
    settings: EditSettings,
    rng: np.random.Generator,
) -> EditedSamples:
    """Forward memory editing of one trajectory ``p_0 .. p_T`` with actions ``a_0 .. a_{T-1}``."""
    t, u = sample_goal_steps(len(actions), settings, rng)
    return edit_pairs(positions, actions, t, u, grid_map=grid_map, settings=settings)


def reverse_trajectory(positions: np.ndarray, inverse_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The trajectory backwards, ``p_T .. p_0``, with ``inverse_actions[t]`` (predicted for ``p_{t+1} -> p_t``).

    Steps that did not move are dropped, so every reversed step is a real move.
    """
    positions = np.asarray(positions, dtype=np.int64)
    moved = np.any(positions[1:] != positions[:-1], axis=1)
    kept = positions[np.concatenate([[True], moved])]
    return kept[::-1].copy(), np.asarray(inverse_actions, dtype=np.int64)[moved][::-1].copy()


def wrong_moves(positions: np.ndarray, actions: np.ndarray, grid_map: GridMap) -> np.ndarray:
    """(T,) bool: the action does not take ``p_t`` to ``p_{t+1}`` under the map's own dynamics."""
    table = tabulate(grid_map)
    cells = grid_map.cells_of(positions)
    return table.next_cell[cells[:-1], actions] != cells[1:]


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
    """Forward editing, and backward editing when ``inverse_actions`` (one per step) are given.

    ``drop_wrong_reverse`` removes reversed steps the env's dynamics contradict (then the reversed trajectory is
    cut there, since a wrong step breaks the chain of positions).
    """
    positions, actions = trim_off_grid(np.asarray(positions), np.asarray(actions), left_grid)
    parts = [edit_forward(positions, actions, grid_map=grid_map, settings=settings, rng=rng)]
    reverse_steps = wrong = 0
    if inverse_actions is not None:
        inverse_actions = np.asarray(inverse_actions)[: len(actions)]
        rev_pos, rev_act = reverse_trajectory(positions, inverse_actions)
        reverse_steps = len(rev_act)
        bad = wrong_moves(rev_pos, rev_act, grid_map) if reverse_steps else np.zeros(0, dtype=bool)
        wrong = int(bad.sum())
        if drop_wrong_reverse and wrong:
            first_bad = int(np.argmax(bad))
            rev_pos, rev_act = rev_pos[: first_bad + 1], rev_act[:first_bad]
        parts.append(edit_forward(rev_pos, rev_act, grid_map=grid_map, settings=settings, rng=rng))
    return EpisodeEdit(EditedSamples.concat(parts), reverse_steps, wrong)
