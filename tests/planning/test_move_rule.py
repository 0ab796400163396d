"""The rule of a move (`steerable.maps.moves`) against every search and table that keeps its own inner loop:
on random worlds (walls, kinds of ground with costs, slip, hazards, one-way cells), every cell and every move,
what each compiled kernel, `GridMap.step`, the tabulated dynamics and the vectorised effects do equals what the
rule says."""

import itertools
import math

import numpy as np
import pytest

from steerable.maps.grid_map import GridMap, tabulate
from steerable.maps.moves import MOVE_DX, MOVE_DY, MOVES_8, move_cost, step_on
from steerable.planning.astar import astar_path, astar_path_over, cost_field, pack_moves
from steerable.planning.bfs import bfs_distances
from steerable.planning.effects import PERPENDICULAR, Effects, _open_moves, _tables, closed_moves
from steerable.planning.reach import path_to_nearest
from steerable.planning.value_iteration import DEAD, OUT
from steerable.planning.walk import play_moves
from steerable.planning.weighted import weighted_cost_field, weighted_path

SEEDS = (0, 1, 2)


def random_walls(seed: int, width: int = 9, height: int = 7) -> np.ndarray:
    """(height, width) bool, True a wall: about a third of the cells."""
    return np.random.default_rng(seed).random((height, width)) < 0.33


def random_effects(seed: int, moves: int, width: int = 9, height: int = 7) -> Effects:
    """A world of four kinds (costs 0.5 to 4), a third of it slipping, some hazards and one-way cells, and a few
    moves closed besides."""
    rng = np.random.default_rng(100 + seed)
    walls = random_walls(seed, width, height)
    kind_cost = np.array([0.5, 1.0, 2.5, 4.0])
    costs = np.where(walls, np.inf, kind_cost[rng.integers(0, 4, size=walls.shape)])
    slip = np.where(rng.random(walls.shape) < 0.33, rng.uniform(0.05, 0.6, size=walls.shape), 0.0)
    hazard = (rng.random(walls.shape) < 0.1) & ~walls
    one_way = np.where(rng.random(walls.shape) < 0.15, rng.integers(0, 4, size=walls.shape), -1).astype(np.int8)
    closed = rng.random((8, height, width)) < 0.05
    return Effects(costs, slip, hazard, one_way, moves, closed)


def rule(walls: np.ndarray, x: int, y: int, move: int) -> tuple[int, int, bool]:
    """The rule, compiled, as every kernel reads it."""
    nx, ny, left = step_on(walls, x, y, int(MOVE_DX[move]), int(MOVE_DY[move]))
    return int(nx), int(ny), bool(left)


def every_move(walls: np.ndarray, moves: int = 8):
    """Every free cell and move, with what the rule says: (x, y, move, landed x, landed y, left, opens)."""
    height, width = walls.shape
    for y, x, move in itertools.product(range(height), range(width), range(moves)):
        if not walls[y, x]:
            nx, ny, left = rule(walls, x, y, move)
            yield x, y, move, nx, ny, left, (nx, ny) != (x, y)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_rule_compiled_and_in_python_agree(seed):
    walls = random_walls(seed)
    for x, y, move, nx, ny, left, _ in every_move(walls):
        dx, dy = MOVES_8[move]
        assert step_on.py_func(walls, x, y, dx, dy) == (nx, ny, left)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_map_and_its_tabulated_dynamics_follow_the_rule(seed):
    walls = random_walls(seed)
    height, width = walls.shape
    grid_map = GridMap(width, height, frozenset((int(x), int(y)) for y, x in np.argwhere(walls)))
    table = tabulate(grid_map)
    for x, y, move, nx, ny, left, _ in every_move(walls):
        assert grid_map.step((x, y), move) == ((nx, ny), left)
        if move < 4:
            assert table.next_cell[y * width + x, move] == ny * width + nx
            assert table.leaves[y * width + x, move] == left
        played, left_played = play_moves(walls, (x, y), np.array([move]), [])
        assert played == [(nx, ny)] and left_played == left


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moves", [4, 8])
def test_every_search_takes_a_move_exactly_where_the_rule_opens_it(seed, moves):
    # From a cell to a free neighbour, the least cost is the move's length if the move opens, and more if it
    # does not: any other way takes two moves at least, and two straight moves (2) cost more than a diagonal.
    walls = random_walls(seed)
    free = ~walls
    ones = np.ones(walls.shape)
    open_bits = np.zeros((moves, *walls.shape), dtype=bool)
    fields = {}
    for x, y, move, _, _, _, opens in every_move(walls, moves):
        open_bits[move, y, x] = opens
    model = pack_moves(open_bits)
    for x, y, move, _, _, _, _ in every_move(walls, moves):
        tx, ty = x + int(MOVE_DX[move]), y + int(MOVE_DY[move])
        if not (0 <= tx < walls.shape[1] and 0 <= ty < walls.shape[0]) or walls[ty, tx]:
            continue
        opens = bool(open_bits[move, y, x])
        length = move_cost(move)
        for found in (
            astar_path(free, (x, y), (tx, ty), moves=moves),
            weighted_path(free, ones, (x, y), (tx, ty), moves=moves),
            astar_path_over(model, (x, y), (tx, ty), num_moves=moves),
        ):
            assert (found.cost == length) == opens, (x, y, move)
            if opens:
                assert found.path.tolist() == [[x, y], [tx, ty]]
        if (tx, ty) not in fields:
            fields[tx, ty] = (
                cost_field(free, (tx, ty), moves=moves),
                weighted_cost_field(free, ones, (tx, ty), moves=moves),
            )
            if moves == 4:
                fields[tx, ty] += (bfs_distances(walls, (tx, ty)).astype(np.float64),)
        for field in fields[tx, ty]:  # the moves are symmetric: the cost to (tx, ty) from (x, y)
            assert (field[y, x] == length) == opens
        wanted = np.zeros_like(free)
        wanted[ty, tx] = True
        path = path_to_nearest(free, (x, y), wanted, moves=moves)
        assert (len(path) == 2) == opens


def effects_rule(effects: Effects, x: int, y: int, move: int) -> bool:
    """Whether a move opens where the ground has effects: the rule, then one way and the moves closed."""
    nx, ny, _ = rule(effects.walls, x, y, move)
    if (nx, ny) == (x, y):
        return False
    way = effects.one_way[ny, nx]
    return (way < 0 or way == move) and not effects.closed[move, y, x]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("moves", [4, 8])
def test_the_effects_open_and_tabulate_every_move_by_the_rule(seed, moves):
    effects = random_effects(seed, moves)
    ys, xs = np.nonzero(effects.passable)
    closed = closed_moves(effects)
    for move in range(8):
        vectorised = _open_moves(effects, ys, xs, move)
        for k, (x, y) in enumerate(zip(xs.tolist(), ys.tolist(), strict=True)):
            opens = effects_rule(effects, x, y, move)
            assert effects.opens((x, y), move) == opens == bool(vectorised[k])
            if move < moves:
                assert bool((closed[y, x] >> move) & 1) == (not opens)
    region = effects.passable & (np.random.default_rng(seed).random(effects.shape) < 0.8)  # some cells out
    ys, xs = np.nonzero(region)
    index = np.full(effects.shape, OUT, dtype=np.int64)
    index[ys, xs] = np.arange(len(ys))
    dest, prob, cost, valid = _tables(effects, ys, xs, index)
    for i, (x, y) in enumerate(zip(xs.tolist(), ys.tolist(), strict=True)):
        for action in range(moves):
            outcomes = effects.outcomes((x, y), action)
            assert bool(valid[i, action]) == effects.opens((x, y), action)
            moves_made = [action, *PERPENDICULAR[action].tolist()]
            for o, move in enumerate(moves_made):
                out = effects.resolve((x, y), move, chosen=o == 0)
                lx, ly = out.landed
                where = i if out.stayed else (DEAD if out.hazard else int(index[ly, lx]))
                assert dest[i, action, o] == where
                assert cost[i, action, o] == out.cost
                assert prob[i, action, o] == (1.0 - effects.slip[y, x] if o == 0 else effects.slip[y, x] / 2)
            assert math.isclose(sum(out.prob for out in outcomes), 1.0)
