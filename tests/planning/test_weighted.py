"""A* and Dijkstra with per-cell costs: paths worked by hand (a corner refused, diagonals at sqrt 2 times the
cost, a cheap detour, costs below 1 where an unscaled heuristic goes wrong), both against a plain heapq search
on random grids, all-ones costs against the unit-cost A*, the asymmetry of paying on entry, and bad input."""

import heapq
import itertools
import math

import numpy as np
import pytest

from steerable.errors import InputError
from steerable.maps.grid_map import moves_of
from steerable.planning import weighted
from steerable.planning.astar import astar_path, cost_field
from steerable.planning.weighted import weighted_cost_field, weighted_path, weighted_path_cost
from steerable.planning.workspace import thread_workspace

SQRT2 = math.sqrt(2.0)


def grid(*rows: str) -> np.ndarray:
    """Passable cells of ASCII rows (``#`` a wall)."""
    return np.array([[char != "#" for char in row] for row in rows], dtype=bool)


def legal_moves(passable: np.ndarray, cell: tuple[int, int], moves: int):
    """The moves out of ``cell`` ``(x, y)``: (next cell, length), diagonals not cutting a corner."""
    height, width = passable.shape
    x, y = cell
    for dx, dy in moves_of(moves):
        nx, ny = x + dx, y + dy
        if not (0 <= nx < width and 0 <= ny < height and passable[ny, nx]):
            continue
        if dx and dy and not (passable[y, nx] and passable[ny, x]):
            continue
        yield (nx, ny), SQRT2 if dx and dy else 1.0


def reference_cost(passable, costs, start, goal, moves, h_scale=0.0) -> float:
    """Plain heapq A* with h = ``h_scale`` x Manhattan (4 moves) or octile (8) distance: Dijkstra at 0."""

    def h(cell):
        dx, dy = abs(cell[0] - goal[0]), abs(cell[1] - goal[1])
        return h_scale * (dx + dy if moves == 4 else abs(dx - dy) + SQRT2 * min(dx, dy))

    best = {start: 0.0}
    queue = [(h(start), 0.0, start)]
    done = set()
    while queue:
        _, g, cell = heapq.heappop(queue)
        if cell in done:
            continue
        done.add(cell)
        if cell == goal:
            return g
        for nxt, length in legal_moves(passable, cell, moves):
            new_g = g + length * costs[nxt[1], nxt[0]]
            if nxt not in done and new_g < best.get(nxt, math.inf):
                best[nxt] = new_g
                heapq.heappush(queue, (new_g + h(nxt), new_g, nxt))
    return math.inf


def reference_field(passable, costs, goal, moves) -> np.ndarray:
    """Plain heapq Dijkstra backwards: the cost from every cell to ``goal``."""
    dist = np.full(passable.shape, math.inf)
    dist[goal[1], goal[0]] = 0.0
    queue = [(0.0, goal)]
    while queue:
        d, cell = heapq.heappop(queue)
        if d > dist[cell[1], cell[0]]:
            continue
        for prev, length in legal_moves(passable, cell, moves):  # legal both ways
            new_d = d + length * costs[cell[1], cell[0]]
            if new_d < dist[prev[1], prev[0]]:
                dist[prev[1], prev[0]] = new_d
                heapq.heappush(queue, (new_d, prev))
    return dist


def assert_legal(passable: np.ndarray, path: np.ndarray, moves: int) -> None:
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    for a, b in itertools.pairwise(path):
        assert tuple(int(v) for v in b) in {c for c, _ in legal_moves(passable, tuple(int(v) for v in a), moves)}


def same(a: weighted.PathResult, b: weighted.PathResult) -> bool:
    return a.cost == b.cost and np.array_equal(a.path, b.path) and a.expanded == b.expanded


def test_a_diagonal_beside_a_wall_is_refused():
    passable = grid(".#", "..")
    costs = np.full((2, 2), 2.0)
    found = weighted_path(passable, costs, (0, 0), (1, 1), moves=8)
    assert found.cost == 4.0  # down (2) then right (2), not the diagonal's 2 sqrt 2
    assert found.path.tolist() == [[0, 0], [0, 1], [1, 1]]
    assert weighted_cost_field(passable, costs, (1, 1), moves=8)[0, 0] == 4.0


def test_a_diagonal_costs_sqrt2_times_the_cell_it_enters():
    costs = np.array([[9.0, 9.0], [9.0, 3.0]])
    found = weighted_path(np.ones((2, 2), bool), costs, (0, 0), (1, 1), moves=8)
    assert found.cost == SQRT2 * 3.0
    assert found.path.tolist() == [[0, 0], [1, 1]]
    assert found.expanded == 2


def test_a_cheap_detour_beats_a_short_expensive_straight():
    costs = np.array([[1.0] * 5, [1.0, 10.0, 10.0, 10.0, 1.0], [1.0] * 5])
    found = weighted_path(np.ones((3, 5), bool), costs, (0, 1), (4, 1), moves=4)
    assert found.cost == 6.0  # straight on: 10 + 10 + 10 + 1
    assert found.path[:, 1].min() in (0, 2) and len(found.path) == 7


def test_costs_below_one_keep_the_path_optimal():
    """Straight on costs 6; over the top row of 0.25 it costs 0.25 + 6 x 0.25 + 1 = 2.75. An A* whose
    Manhattan h is not scaled by the least cost (0.25) overestimates and takes the straight road."""
    costs = np.array([[0.25] * 7, [1.0] * 7])
    passable = np.ones((2, 7), bool)
    start, goal = (0, 1), (6, 1)
    assert reference_cost(passable, costs, start, goal, 4, h_scale=1.0) == 6.0  # the unscaled h goes wrong
    assert reference_cost(passable, costs, start, goal, 4) == 2.75
    found = weighted_path(passable, costs, start, goal, moves=4)
    assert found.cost == 2.75
    assert found.path.tolist() == [[0, 1], [0, 0], *([x, 0] for x in range(1, 7)), [6, 1]]


def test_start_at_the_goal_and_no_path():
    passable = grid("..#..")
    costs = np.full(passable.shape, 0.5)
    at_goal = weighted_path(passable, costs, (1, 0), (1, 0))
    assert (at_goal.cost, at_goal.path.tolist(), at_goal.expanded) == (0.0, [[1, 0]], 1)
    apart = weighted_path(passable, costs, (0, 0), (4, 0))
    assert apart.cost == math.inf and apart.path.shape == (0, 2)
    assert weighted_cost_field(passable, costs, (4, 0)).tolist() == [[math.inf, math.inf, math.inf, 0.5, 0.0]]


@pytest.mark.parametrize("moves", [4, 8])
@pytest.mark.parametrize("seed", range(25))
def test_a_star_and_the_field_match_a_plain_dijkstra(seed, moves):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(4, 14, size=2)
    passable = rng.random((height, width)) > 0.3
    costs = rng.uniform(0.2, 6.0, size=(height, width))
    costs[~passable] = np.nan  # walls' costs are never read
    free = np.argwhere(passable)
    if len(free) < 2:
        return
    (sy, sx), (gy, gx) = free[rng.choice(len(free), size=2, replace=False)]
    start, goal = (int(sx), int(sy)), (int(gx), int(gy))
    found = weighted_path(passable, costs, start, goal, moves=moves)
    field = weighted_cost_field(passable, costs, goal, moves=moves)
    expected = reference_field(passable, costs, goal, moves)
    np.testing.assert_allclose(field, expected, rtol=1e-12)
    assert found.cost == pytest.approx(reference_cost(passable, costs, start, goal, moves), rel=1e-12)
    assert found.cost == pytest.approx(field[sy, sx], rel=1e-12)  # summed in opposite orders
    if math.isfinite(found.cost):
        assert_legal(passable, found.path, moves)
        assert found.path[0].tolist() == list(start) and found.path[-1].tolist() == list(goal)
        assert weighted_path_cost(costs, found.path) == found.cost
    else:
        assert found.path.shape == (0, 2)


@pytest.mark.parametrize("moves", [4, 8])
@pytest.mark.parametrize("seed", range(5))
def test_all_ones_cost_what_the_unit_a_star_does(seed, moves):
    rng = np.random.default_rng(100 + seed)
    passable = rng.random((40, 50)) > 0.25
    free = np.argwhere(passable)
    ones = np.ones(passable.shape)
    for (sy, sx), (gy, gx) in free[rng.integers(len(free), size=(10, 2))]:
        start, goal = (int(sx), int(sy)), (int(gx), int(gy))
        unit = astar_path(passable, start, goal, moves=moves)
        found = weighted_path(passable, ones, start, goal, moves=moves)
        assert found.cost == pytest.approx(unit.cost, rel=1e-12)  # floats summed in path order, not counts
        assert same(astar_path(passable, start, goal, moves=moves, costs=ones), found)
    goal = (int(free[0, 1]), int(free[0, 0]))
    unit_field = cost_field(passable, goal, moves=moves)
    np.testing.assert_allclose(cost_field(passable, goal, moves=moves, costs=ones), unit_field, rtol=1e-12)


def test_paying_on_entry_makes_a_to_b_differ_from_b_to_a():
    passable = np.ones((1, 2), bool)
    costs = np.array([[1.0, 5.0]])
    assert weighted_path(passable, costs, (0, 0), (1, 0)).cost == 5.0
    assert weighted_path(passable, costs, (1, 0), (0, 0)).cost == 1.0
    assert weighted_cost_field(passable, costs, (1, 0)).tolist() == [[5.0, 0.0]]
    assert cost_field(passable, (0, 0), costs=costs).tolist() == [[0.0, 1.0]]


def test_the_heap_grows_and_the_stamps_wrap_within_a_search():
    rng = np.random.default_rng(7)
    passable = np.ones((300, 300), bool)
    costs = rng.uniform(0.5, 4.0, size=passable.shape)
    work = thread_workspace(passable.size)
    work.next_base = 2**31 - 3  # the next search clears the stamps and starts again from 1
    work.heap_f, work.heap_cell = np.empty(4), np.empty(4, dtype=np.int32)
    found = weighted_path(passable, costs, (0, 0), (299, 299), moves=8)
    assert work.next_base == 3 and work.heap_f.shape[0] >= 256
    work.heap_f, work.heap_cell = np.empty(4), np.empty(4, dtype=np.int32)
    field = weighted_cost_field(passable, costs, (299, 299), moves=8)
    assert work.heap_f.shape[0] >= 256
    assert found.cost == pytest.approx(field[0, 0], rel=1e-12)
    assert same(weighted_path(passable, costs, (0, 0), (299, 299), moves=8), found)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_a_passable_cell_must_cost_a_positive_finite_amount(bad):
    passable = grid("..#", "...")
    costs = np.ones(passable.shape)
    costs[0, 2] = bad  # on the wall: ignored
    assert weighted_path(passable, costs, (0, 0), (2, 1), moves=4).cost == 3.0
    costs[1, 1] = bad
    for search in (
        lambda: weighted_path(passable, costs, (0, 0), (2, 1)),
        lambda: weighted_cost_field(passable, costs, (2, 1)),
        lambda: astar_path(passable, (0, 0), (2, 1), costs=costs),
    ):
        with pytest.raises(InputError, match=r"positive and finite, got .* at \[1, 1\]"):
            search()


def test_bad_shapes_and_positions_are_refused():
    passable = grid("..#", "...")
    costs = np.ones(passable.shape)
    with pytest.raises(InputError, match="shape"):
        weighted_path(passable, np.ones((3, 3)), (0, 0), (2, 1))
    with pytest.raises(InputError, match="start"):
        weighted_path(passable, costs, (2, 0), (2, 1))
    with pytest.raises(InputError, match="goal"):
        weighted_cost_field(passable, costs, (5, 0))
    with pytest.raises(InputError, match="moves"):
        weighted_path(passable, costs, (0, 0), (2, 1), moves=6)


def test_a_path_cost_sums_each_entered_cell_times_the_step_length():
    costs = np.array([[1.0, 2.0], [3.0, 4.0]])
    assert weighted_path_cost(costs, np.array([[0, 0], [1, 0], [0, 1]])) == 2.0 + SQRT2 * 3.0
    assert weighted_path_cost(costs, np.array([[1, 1]])) == 0.0
    assert weighted_path_cost(costs, np.empty((0, 2), dtype=np.int64)) == math.inf
    for jump in ([[0, 0], [0, 0]], [[0, 0], [2, 0]]):
        with pytest.raises(InputError, match="not a single move"):
            weighted_path_cost(np.ones((3, 3)), np.array(jump))
    with pytest.raises(InputError, match="off the"):
        weighted_path_cost(costs, np.array([[1, 1], [2, 1]]))
