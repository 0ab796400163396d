"""The compiled solver behind `steerable.planning.effects.leg_policy`: over a region's outcome tables (each
cell's actions, each action's outcomes, as many as the tables have: where it lands, its probability, its
cost), the cells from which the goal is reached with certainty, then their least expected costs by Gauss-Seidel
value iteration.

It knows no map and no effect: `steerable.planning.effects` tabulates the outcomes by the rule of a move with
the ground's effects, and this reads the tables only. Cells are region indices; a landing of -1 is a hazard
entered (the run ends), -2 off the region. Memory: the tables (``n * moves * outcomes`` int64, float64, float64) and
the reverse edges (one int64 an outcome).
"""

from __future__ import annotations

import numba
import numpy as np

DEAD, OUT = -1, -2
"""Where an outcome lands besides a region cell: a hazard entered, or off the region."""


@numba.njit(cache=True, nogil=True)
def solve(
    dest: np.ndarray,
    prob: np.ndarray,
    cost: np.ndarray,
    valid: np.ndarray,
    goal: int,
    init: np.ndarray,
    sure: bool,
    death: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover  (compiled)
    """The values (float64, inf where no action is kept) and actions (int8, -1 at the goal and where none is)
    of each of the ``n`` cells of the tables ``dest``, ``prob``, ``cost`` (n, moves, outcomes) and ``valid`` (n, moves:
    the move chosen opens). ``init``: each cell's value to start from (the least cost with no effects);
    ``sure``: whether an action that can enter a hazard is dropped (else a hazard costs ``death`` more)."""
    counts, into = _reverse_edges(dest, prob)
    allowed, order = _kept(dest, prob, valid, goal, sure, counts, into)
    return _sweep(dest, prob, cost, allowed, order, goal, init, sure, death)


@numba.njit(cache=True, nogil=True)
def _reverse_edges(dest: np.ndarray, prob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """For each cell the (cell, action) pairs with an outcome landing on it, as ``i * moves + a``: those of cell
    ``d`` are ``into[counts[d]:counts[d + 1]]``."""
    n, moves, outcomes = dest.shape
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        for a in range(moves):
            for o in range(outcomes):
                d = dest[i, a, o]
                if prob[i, a, o] > 0 and d >= 0 and d != i:
                    counts[d + 1] += 1
    for i in range(n):
        counts[i + 1] += counts[i]
    into = np.empty(counts[n], dtype=np.int64)
    fill = counts[:n].copy()
    for i in range(n):
        for a in range(moves):
            for o in range(outcomes):
                d = dest[i, a, o]
                if prob[i, a, o] > 0 and d >= 0 and d != i:
                    into[fill[d]] = i * moves + a
                    fill[d] += 1
    return counts, into


@numba.njit(cache=True, nogil=True)
def _kept(
    dest: np.ndarray,
    prob: np.ndarray,
    valid: np.ndarray,
    goal: int,
    sure: bool,
    counts: np.ndarray,
    into: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover  (compiled)
    """The actions kept (n, moves) bool: the move chosen opens, no outcome leaves the cells kept (nor, to arrive
    surely, kills), and the cell reaches the goal by what is kept; and the cells kept in order of moves to the
    goal (the goal first)."""
    n, moves = valid.shape
    outcomes = dest.shape[2]
    alive = np.ones(n, dtype=np.bool_)
    allowed = np.zeros((n, moves), dtype=np.bool_)
    dist = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    kept = np.zeros(n, dtype=np.int64)
    for i in range(n):
        for a in range(moves):
            ok = valid[i, a] and i != goal
            for o in range(outcomes):
                d = dest[i, a, o]
                if prob[i, a, o] > 0 and (d == OUT or (d == DEAD and sure)):
                    ok = False
            allowed[i, a] = ok
            kept[i] += ok
    dead = np.empty(n, dtype=np.int64)  # a worklist of cells just dropped
    top = 0
    for i in range(n):
        if kept[i] == 0 and i != goal:
            alive[i] = False
            dead[top] = i
            top += 1
    while True:
        while top > 0:  # a dropped cell drops every action that can land on it, and a cell left with none
            top -= 1
            c = dead[top]
            for k in range(counts[c], counts[c + 1]):
                i = into[k] // moves
                a = into[k] % moves
                if allowed[i, a]:
                    allowed[i, a] = False
                    kept[i] -= 1
                    if kept[i] == 0 and alive[i]:
                        alive[i] = False
                        dead[top] = i
                        top += 1
        dist[:] = -1  # then the cells that reach the goal at all by what is kept; the others are dropped too
        dist[goal] = 0
        queue[0] = goal
        head, tail = 0, 1
        while head < tail:
            c = queue[head]
            head += 1
            for k in range(counts[c], counts[c + 1]):
                i = into[k] // moves
                a = into[k] % moves
                if dist[i] < 0 and allowed[i, a]:
                    dist[i] = dist[c] + 1
                    queue[tail] = i
                    tail += 1
        for i in range(n):
            if alive[i] and dist[i] < 0:
                alive[i] = False
                dead[top] = i
                top += 1
        if top == 0:
            break
    return allowed, queue[:tail]


@numba.njit(cache=True, nogil=True)
def _sweep(
    dest: np.ndarray,
    prob: np.ndarray,
    cost: np.ndarray,
    allowed: np.ndarray,
    order: np.ndarray,
    goal: int,
    init: np.ndarray,
    sure: bool,
    death: float,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover  (compiled)
    """Value iteration over the actions ``allowed``, Gauss-Seidel in ``order``, from ``init`` (any start
    converges where every cost is positive: each sweep is a contraction over the policies that arrive). With
    deaths priced, from above (``init`` plus a death): started below, the capped sweeps would leave a walk that
    never arrives looking cheaper than a risk of death, and the policy would wander."""
    n, moves = allowed.shape
    outcomes = dest.shape[2]
    tail = order.shape[0]
    big = 1e15
    values = np.full(n, np.inf)
    actions = np.full(n, -1, dtype=np.int8)
    for k in range(tail):
        i = order[k]
        start_value = init[i] if sure else init[i] + death
        values[i] = start_value if start_value < big else big
    values[goal] = 0.0
    for _ in range(100_000 if sure else 300):  # priced deaths: the values only rank the risks, roughly
        delta = 0.0
        for k in range(1, tail):
            i = order[k]
            best, best_a = np.inf, -1
            for a in range(moves):
                if not allowed[i, a]:
                    continue
                stay, total = 0.0, 0.0
                for o in range(outcomes):
                    p = prob[i, a, o]
                    if p <= 0:
                        continue
                    d = dest[i, a, o]
                    if d == i:
                        stay += p
                        total += p * cost[i, a, o]
                    elif d == DEAD:
                        total += p * (cost[i, a, o] + death)
                    else:
                        total += p * (cost[i, a, o] + values[d])
                if stay < 1.0:
                    v = total / (1.0 - stay)
                    if v < best:
                        best, best_a = v, a
            if best_a >= 0:
                delta = max(delta, abs(best - values[i]) / max(best, 1e-300))
                values[i], actions[i] = best, best_a
        if delta < (1e-8 if sure else 1e-6):
            break
    for k in range(tail):
        if values[order[k]] >= big / 2:
            values[order[k]] = np.inf
            actions[order[k]] = -1
    return values, actions
