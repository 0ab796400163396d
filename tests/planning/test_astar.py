"""Compiled A* and Dijkstra: BFS on generated maps (4 moves), costs worked by hand where cutting a corner
would be shorter (8 moves), no path, start at the goal, and the Moving AI benchmark's optimal lengths."""

import heapq
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from steerable.errors import InputError
from steerable.maps.generate import FAMILIES, KINDS, family_map, generate_map
from steerable.maps.grid_map import MOVES_8, GridMap, move_cost, moves_of
from steerable.planning import astar_kernels, dijkstra, heap, move_counts
from steerable.planning.astar import astar_path, cost_field
from steerable.planning.bfs import UNREACHABLE, distance
from steerable.planning.bfs import distance_field as bfs_field
from steerable.planning.workspace import thread_workspace
from tests.helpers import movingai, needs_movingai

SQRT2 = math.sqrt(2.0)
SCENARIOS = ("maze-32-32-2-random-1.scen", "den312d-random-1.scen", "Berlin_1_256-random-1.scen")


def grid(*rows: str) -> np.ndarray:
    """Passable cells of ASCII rows (``#`` a wall)."""
    return np.array([[char != "#" for char in row] for row in rows], dtype=bool)


def passable_of(grid_map: GridMap) -> np.ndarray:
    return ~grid_map.wall_mask


def path_cost(passable: np.ndarray, path: np.ndarray, moves: int) -> float:
    """The sum of a path's move costs, asserting each move legal: one of ``moves``, onto a free cell, and a
    diagonal only with both cells beside it free."""
    assert path.dtype == np.int64 and path.ndim == 2 and path.shape[1] == 2
    assert all(passable[y, x] for x, y in path)
    total = 0.0
    for (x0, y0), (x1, y1) in itertools.pairwise(path):
        move = (int(x1 - x0), int(y1 - y0))
        assert move in moves_of(moves), f"illegal move {move} from {(x0, y0)}"
        if 0 not in move:
            assert passable[y0, x1] and passable[y1, x0], f"corner cut from {(x0, y0)} to {(x1, y1)}"
        total += move_cost(MOVES_8.index(move))
    return total


def reference_costs(passable: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """Plain heapq Dijkstra with the benchmark's rules, to check the compiled code against."""
    height, width = passable.shape
    dist = np.full((height, width), math.inf)
    dist[goal[1], goal[0]] = 0.0
    queue = [(0.0, goal)]
    while queue:
        here, (x, y) = heapq.heappop(queue)
        if here > dist[y, x]:
            continue
        for action, (dx, dy) in enumerate(MOVES_8):
            nx, ny = x + dx, y + dy
            if not (0 <= nx < width and 0 <= ny < height and passable[ny, nx]):
                continue
            if dx and dy and not (passable[y, nx] and passable[ny, x]):
                continue
            new = here + move_cost(action)
            if new < dist[ny, nx] - 1e-12:
                dist[ny, nx] = new
                heapq.heappush(queue, (new, (nx, ny)))
    return dist


def random_pairs(passable: np.ndarray, count: int, seed: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    free_y, free_x = np.nonzero(passable)
    picks = np.random.default_rng(seed).integers(len(free_x), size=(count, 2))
    return [((int(free_x[a]), int(free_y[a])), (int(free_x[b]), int(free_y[b]))) for a, b in picks]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("size", [(32, 32), (17, 29)])
def test_four_moves_match_bfs_with_legal_paths(kind, size):
    for seed in range(3):
        grid_map = generate_map(kind, *size, seed)
        passable = passable_of(grid_map)
        for start, goal in random_pairs(passable, 60, seed):
            result = astar_path(passable, start, goal, moves=4)
            assert result.cost == distance(grid_map, start, goal)
            assert (tuple(result.path[0]), tuple(result.path[-1])) == (start, goal)
            assert path_cost(passable, result.path, 4) == result.cost
            assert len(result.path) == result.cost + 1
            assert result.expanded >= len(result.path)


@pytest.mark.parametrize("family", FAMILIES)
def test_cost_field_four_moves_is_bfs(family):
    grid_map = family_map(family, 32, 32, 7)
    passable = passable_of(grid_map)
    for _, goal in random_pairs(passable, 5, 1):
        bfs = bfs_field(grid_map, goal).astype(np.float64)
        bfs[bfs == UNREACHABLE] = math.inf
        np.testing.assert_array_equal(cost_field(passable, goal, moves=4), bfs)


@pytest.mark.parametrize("kind", KINDS)
def test_eight_moves_match_a_plain_dijkstra(kind):
    grid_map = generate_map(kind, 32, 32, 3)
    passable = passable_of(grid_map)
    for start, goal in random_pairs(passable, 8, 3):
        reference = reference_costs(passable, goal)
        field = cost_field(passable, goal, moves=8)
        np.testing.assert_allclose(field, reference, rtol=0, atol=1e-9)
        result = astar_path(passable, start, goal, moves=8)
        assert result.cost == field[start[1], start[0]]  # the same float: costs come from whole move counts
        assert path_cost(passable, result.path, 8) == pytest.approx(result.cost, abs=1e-9)


def test_eight_moves_go_around_a_corner_worked_by_hand():
    # Cutting the corners at (1, 1) and (3, 1) would give 1 + 2 sqrt 2 + 1 = 4.83; around them it is 6.
    passable = grid(
        ".....",
        "##.##",
        ".....",
    )
    result = astar_path(passable, (0, 0), (4, 2), moves=8)
    assert result.cost == 6.0
    assert result.path.tolist() == [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [3, 2], [4, 2]]
    assert path_cost(passable, result.path, 8) == 6.0


def test_eight_moves_worked_by_hand_with_diagonals():
    # The wall x = 2, y = 1..3 leaves (2, 0) and (2, 4). (2, 0) is entered only straight from (1, 0) or (3, 0):
    # a diagonal into it would cut the wall's top. (0, 2) to (1, 0) costs 1 + sqrt 2 (octile), so the whole
    # path is 2 * (1 + sqrt 2 + 1) = 4 + 2 sqrt 2; cutting corners it would be 4 sqrt 2.
    passable = grid(
        ".....",
        "..#..",
        "..#..",
        "..#..",
        ".....",
    )
    result = astar_path(passable, (0, 2), (4, 2), moves=8)
    assert result.cost == pytest.approx(4.0 + 2.0 * SQRT2, abs=1e-12)
    assert path_cost(passable, result.path, 8) == pytest.approx(result.cost, abs=1e-12)
    assert cost_field(passable, (4, 2), moves=8)[2, 0] == result.cost
    assert astar_path(passable, (0, 2), (4, 2), moves=4).cost == 8.0


def test_a_diagonal_between_two_walls_is_no_path():
    passable = grid(
        ".#",
        "#.",
    )
    for moves in (4, 8):
        result = astar_path(passable, (0, 0), (1, 1), moves=moves)
        assert result.cost == math.inf
        assert result.path.shape == (0, 2) and result.path.dtype == np.int64
        assert result.expanded == 1
        field = cost_field(passable, (1, 1), moves=moves)
        assert field.tolist() == [[math.inf, math.inf], [math.inf, 0.0]]


def test_one_wall_at_the_corner_blocks_the_diagonal():
    passable = grid(
        ".#",
        "..",
    )
    result = astar_path(passable, (0, 0), (1, 1), moves=8)
    assert result.cost == 2.0
    assert result.path.tolist() == [[0, 0], [0, 1], [1, 1]]


def test_no_path_between_pockets():
    passable = grid(
        "..#...",
        "..#.#.",
        "###.#.",
    )
    for moves in (4, 8):
        result = astar_path(passable, (0, 0), (5, 2), moves=moves)
        assert result.cost == math.inf and len(result.path) == 0
        assert result.expanded == 4  # the whole pocket of the start
        # Around the wall's end at the top: no diagonal may cut (4, 1)'s corners.
        assert astar_path(passable, (3, 2), (5, 2), moves=moves).cost == 6.0


@pytest.mark.parametrize("moves", [4, 8])
def test_start_at_the_goal(moves):
    passable = passable_of(generate_map("rooms", 20, 20, 0))
    start = random_pairs(passable, 1, 0)[0][0]
    result = astar_path(passable, start, start, moves=moves)
    assert result.cost == 0.0
    assert result.path.tolist() == [list(start)]
    assert result.expanded == 1


def test_open_ground_expands_only_the_path():
    # Ties on f go to the larger g, and equal costs are equal floats, so nothing off the path is expanded.
    passable = np.ones((200, 300), dtype=bool)
    result = astar_path(passable, (5, 190), (290, 3), moves=8)
    assert result.cost == pytest.approx(285 - 187 + 187 * SQRT2, abs=1e-9)
    assert result.expanded == len(result.path) == 286


def test_workspace_is_reused_across_map_sizes_and_stamp_resets():
    big = passable_of(generate_map("maze", 32, 32, 1))
    small = grid(
        "...",
        ".#.",
        "...",
    )
    start, goal = random_pairs(big, 1, 4)[0]
    first = astar_path(big, start, goal, moves=8)
    assert astar_path(small, (0, 0), (2, 2), moves=8).cost == 4.0  # every diagonal would cut the middle
    assert astar_path(big, start, goal, moves=8).cost == first.cost
    work = thread_workspace(big.size)
    work.next_base = 2**31 - 3  # the next search clears its int32 stamps and starts over
    again = astar_path(big, start, goal, moves=8)
    assert again.cost == first.cost and again.path.tolist() == first.path.tolist()
    assert work.next_base == 3
    field = cost_field(big, goal, moves=8)
    work.heap_f, work.heap_cell = work.heap_f[:4], work.heap_cell[:4]  # Dijkstra's heap grows within a search
    np.testing.assert_array_equal(cost_field(big, goal, moves=8), field)
    assert len(work.heap_f) > 4


def test_the_four_move_stamps_start_over_when_int32_runs_out():
    big = passable_of(generate_map("maze", 32, 32, 1))
    start, goal = random_pairs(big, 1, 4)[0]
    first = astar_path(big, start, goal, moves=4)
    work = thread_workspace(big.size)
    work.next_base4 = 2**31 - 3  # the next 4-move search clears its int32 stamps and starts over
    again = astar_path(big, start, goal, moves=4)
    assert again.cost == first.cost and again.path.tolist() == first.path.tolist()
    assert work.next_base4 == 3


@pytest.mark.parametrize("moves", [4, 8])
def test_a_search_that_runs_out_of_list_rows_grows_them_and_answers_the_same(moves):
    passable = passable_of(generate_map("maze", 32, 32, 3, loops=0.3))
    pairs = random_pairs(passable, 5, 7)
    expected = [astar_path(passable, s, g, moves=moves) for s, g in pairs]
    work = thread_workspace(passable.size)
    work.entries4, work.entries8 = work.entries4[:4], work.entries8[:4]  # far too few: every search runs out
    work.band_f, work.band_top = work.band_f[:1], work.band_top[:1]
    again = [astar_path(passable, s, g, moves=moves) for s, g in pairs]
    assert [r.cost for r in again] == [r.cost for r in expected]
    assert [r.path.tolist() for r in again] == [r.path.tolist() for r in expected]
    if moves == 4:  # the search's own rows grew, and only those
        assert len(work.entries4) > 4 and len(work.entries8) == 4 and len(work.band_f) == 1
    else:
        assert len(work.entries8) > 4 and len(work.band_f) > 1 and len(work.entries4) == 4


def test_a_cost_is_read_from_whole_move_counts():
    # 3 straight and 2 diagonal moves, in whatever order a search added them: one int64, one float.
    counts = 3 * move_counts.STRAIGHT + 2 * move_counts.DIAGONAL
    assert move_counts.counts_cost(counts) == 3.0 + 2.0 * SQRT2
    assert move_counts.counts_cost(0) == 0.0


def test_the_edge_masks_name_the_moves_that_leave_the_map():
    leaving = {
        astar_kernels._OFF_LEFT: lambda dx, dy: dx < 0,
        astar_kernels._OFF_RIGHT: lambda dx, dy: dx > 0,
        astar_kernels._OFF_TOP: lambda dx, dy: dy < 0,
        astar_kernels._OFF_BOTTOM: lambda dx, dy: dy > 0,
    }
    for mask, leaves in leaving.items():
        assert mask == sum(1 << m for m, (dx, dy) in enumerate(MOVES_8) if leaves(dx, dy))


def test_the_heap_pops_by_smaller_f():
    keys = np.random.default_rng(0).integers(0, 6, size=50).astype(np.float64)
    heap_f, heap_cell = np.empty(50), np.empty(50, dtype=np.int32)
    for cell, f in enumerate(keys):  # a new cell enters at the heap's end
        heap.sift_up(cell, f, cell, heap_f, heap_cell)
    order = [heap.pop(heap_f, heap_cell, size) for size in range(50, 0, -1)]
    assert [keys[cell] for cell in order] == sorted(keys) and sorted(order) == list(range(50))


def test_dijkstra_grows_its_heap_within_a_search():
    free = grid("...", ".#.", "...").reshape(-1)
    dist, counts = np.full(9, np.inf), np.zeros(9, dtype=np.int64)
    heap_f, heap_cell = dijkstra.fill_costs(free, 3, 3, 0, 8, dist, counts, np.empty(1), np.empty(1, dtype=np.int32))
    assert len(heap_f) == len(heap_cell) > 1  # it ran out of its one row
    assert dist.reshape(3, 3).tolist() == [[0, 1, 2], [1, math.inf, 3], [2, 3, 4]]  # no diagonal cuts the wall


def test_a_packed_move_model_plans_as_the_unpacked_one():
    from steerable.planning.astar import astar_path_over, pack_moves

    rng = np.random.default_rng(5)
    model = rng.random((8, 30, 40)) < 0.8
    packed = pack_moves(model)
    assert packed.shape == (30, 40) and packed.dtype == np.uint8
    for m in range(8):
        assert np.array_equal((packed >> m) & 1 == 1, model[m])
    for start, goal in [((0, 0), (39, 29)), ((5, 20), (30, 3)), ((12, 12), (12, 12))]:
        a, b = astar_path_over(model, start, goal), astar_path_over(packed, start, goal, num_moves=8)
        assert a.cost == b.cost and a.path.tolist() == b.path.tolist()
    with pytest.raises(InputError, match="packed move model"):
        astar_path_over(packed, (0, 0), (1, 1))  # a packed model needs its number of moves


def test_any_array_like_grid_is_read():
    passable = grid(
        "....",
        ".##.",
        "....",
    )
    expected = astar_path(passable, (0, 0), (3, 2))
    assert astar_path(passable.astype(np.uint8), (0, 0), (3, 2)).cost == expected.cost
    assert astar_path(np.asfortranarray(passable), (0, 0), (3, 2)).cost == expected.cost
    assert astar_path(passable.tolist(), (0, 0), (3, 2)).cost == expected.cost


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda p: astar_path(p, (1, 1), (0, 0)), "start"),
        (lambda p: astar_path(p, (0, 0), (3, 0)), "goal"),
        (lambda p: astar_path(p, (0, 0), (2, 2), moves=6), "moves"),
        (lambda p: cost_field(p, (-1, 0)), "goal"),
        (lambda p: astar_path(p[0], (0, 0), (1, 0)), "shape"),
    ],
)
def test_bad_input_is_an_input_error(call, message):
    passable = grid(
        "...",
        ".#.",
        "...",
    )
    with pytest.raises(InputError, match=message):
        call(passable)


def read_movingai_map(path: Path) -> np.ndarray:
    """A Moving AI ``.map``: four header lines (type, height, width, map), then rows; ``.GS`` passable."""
    lines = path.read_text().splitlines()
    header = dict(line.split() for line in lines[1:3])
    height, width = int(header["height"]), int(header["width"])
    assert lines[3].strip() == "map"
    rows = lines[4 : 4 + height]
    assert len(rows) == height and all(len(row) == width for row in rows)
    return np.array([[char in ".GS" for char in row] for row in rows], dtype=bool)


def read_scenarios(path: Path) -> list[tuple[str, int, int, int, int, str]]:
    """``.scen`` rows after the ``version`` line: (map, start x, start y, goal x, goal y, optimal as written)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("version")
    rows = []
    for line in lines[1:]:
        if line.strip():
            _bucket, name, _w, _h, sx, sy, gx, gy, optimal = line.split()
            rows.append((name, int(sx), int(sy), int(gx), int(gy), optimal))
    return rows


@needs_movingai
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_eight_moves_match_the_benchmarks_optimal_lengths(scenario):
    queries = read_scenarios(movingai(scenario))[:200]
    passable = read_movingai_map(movingai(Path(queries[0][0]).name))
    for _name, sx, sy, gx, gy, optimal in queries:
        decimals = len(optimal.partition(".")[2])
        result = astar_path(passable, (sx, sy), (gx, gy), moves=8)
        assert result.cost == pytest.approx(float(optimal), abs=0.01 if decimals <= 2 else 1e-4)
        assert path_cost(passable, result.path, 8) == pytest.approx(result.cost, abs=1e-9)
    sx, sy, gx, gy = queries[-1][1:5]
    assert cost_field(passable, (gx, gy), moves=8)[sy, sx] == astar_path(passable, (sx, sy), (gx, gy)).cost


def test_four_moves_agree_with_pyastar2d():
    pyastar2d = pytest.importorskip("pyastar2d")
    passable = passable_of(generate_map("maze", 32, 32, 5))
    weights = np.where(passable, 1.0, np.inf).astype(np.float32)
    for start, goal in random_pairs(passable, 30, 5):
        theirs = pyastar2d.astar_path(weights, start[::-1], goal[::-1], allow_diagonal=False)
        assert len(theirs) - 1 == astar_path(passable, start, goal, moves=4).cost


def test_pyastar2d_diagonals_cut_corners_and_cost_one():
    # Why its 8-move answers are not the benchmark's: it steps between two walls that meet at a corner, and
    # its diagonal costs 1 (a zigzag along a row is as short as the row).
    pyastar2d = pytest.importorskip("pyastar2d")
    squeeze = np.array([[1, np.inf], [np.inf, 1]], dtype=np.float32)
    assert pyastar2d.astar_path(squeeze, (0, 0), (1, 1), allow_diagonal=True).tolist() == [[0, 0], [1, 1]]
    assert astar_path(squeeze < np.inf, (0, 0), (1, 1), moves=8).cost == math.inf
    row = pyastar2d.astar_path(np.ones((3, 7), dtype=np.float32), (1, 0), (1, 6), allow_diagonal=True)
    xy = np.ascontiguousarray(row[:, ::-1]).astype(np.int64)
    assert path_cost(np.ones((3, 7), dtype=bool), xy, 8) > 6.0  # a zigzag: at sqrt 2 a diagonal, longer than the row
