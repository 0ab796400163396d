"""The rule of ground with effects (slip, hazards, one-way cells) and value iteration over it, against hand-worked
worlds (docs/protocol.md, Effects)."""

import numpy as np
import pytest

from steerable.envs.terrain import TerrainEnv
from steerable.envs.world import world_of
from steerable.errors import InputError
from steerable.evaluation.controllers import WeightedController
from steerable.evaluation.policies import ExpectedCostController
from steerable.evaluation.rollouts import optimal_expected, rollout_rows
from steerable.evaluation.scenarios import Scenario, ScenarioSet
from steerable.maps.grid_map import GridMap
from steerable.maps.terrain import read_terrain
from steerable.planning.effects import DEATH_COST, Effects, leg_policy

ICE = {".": {"cost": 1.0}, "I": {"cost": 1.0, "slip": 0.5}, "L": {"cost": 1.0, "hazard": True}}


def three_by_three(*, lava_above: bool = False, walls: bool = False, lava_below: bool = False) -> Effects:
    """Ground everywhere, ice in the middle (slip 0.5), every cost 1; lava above or below the ice; walls in the
    corners."""
    costs = np.ones((3, 3))
    if walls:
        costs[[0, 0, 2, 2], [0, 2, 0, 2]] = np.inf
    slip = np.zeros((3, 3))
    slip[1, 1] = 0.5
    hazard = np.zeros((3, 3), dtype=bool)
    hazard[0, 1], hazard[2, 1] = lava_above, lava_below
    return Effects(costs, slip, hazard, np.full((3, 3), -1, dtype=np.int8), 4)


def test_value_iteration_matches_a_hand_worked_three_by_three_world():
    # From the middle (ice) a move right reaches the goal (2, 1) half the time and slips up or down otherwise,
    # from where the way on costs 2: V(middle) = 0.5 * 1 + 0.5 * (1 + 2) = 2, and V(start) = 1 + 2 = 3.
    policy = leg_policy(three_by_three(), (0, 1), (2, 1))
    assert policy.sure and policy.value((1, 1)) == pytest.approx(2.0) and policy.value((0, 1)) == pytest.approx(3.0)
    assert policy.act((1, 1)) == 3 and policy.act((1, 0)) == 3 and policy.act((2, 1)) is None
    # Lava above the ice: every move from the middle but down can slip into it. Down slips left or right (the
    # goal): V(m) = 0.5 (1 + V(1, 2)) + 0.25 (1 + V(start)) + 0.25, V(1, 2) = 2, V(start) = 1 + V(m): V(m) = 3,
    # and V(start) = 4, the cost of the safe way round below: the shortest path (2, through the ice) is not it.
    policy = leg_policy(three_by_three(lava_above=True), (0, 1), (2, 1))
    assert policy.sure and policy.value((1, 1)) == pytest.approx(3.0) and policy.value((0, 1)) == pytest.approx(4.0)
    assert policy.act((1, 1)) == 1  # down, never towards the lava
    # Lava on both sides of the only way: no policy is sure to arrive; death is priced instead.
    policy = leg_policy(three_by_three(lava_above=True, lava_below=True, walls=True), (0, 1), (2, 1))
    assert not policy.sure and policy.value((1, 1)) == pytest.approx(1 + 0.5 * DEATH_COST)


def test_a_one_way_cell_refuses_the_move_against_it_and_the_policy_goes_round():
    costs = np.ones((3, 3))
    one_way = np.full((3, 3), -1, dtype=np.int8)
    one_way[1, 1] = 3  # entered only moving east
    effects = Effects(costs, np.zeros((3, 3)), np.zeros((3, 3), dtype=bool), one_way, 4)
    assert effects.opens((0, 1), 3) and not effects.opens((2, 1), 2) and not effects.opens((1, 0), 1)
    out = effects.resolve((2, 1), 2, chosen=True)
    assert out.stayed and out.cost == 0.0 and out.landed == (2, 1)  # a bump
    policy = leg_policy(effects, (2, 1), (0, 1))
    assert policy.value((2, 1)) == pytest.approx(4.0)  # round, not through (2 if it were two-way)
    assert leg_policy(effects, (0, 1), (2, 1)).value((0, 1)) == pytest.approx(2.0)


def rows_terrain(rows, tmp_path):
    path = tmp_path / f"map{len(list(tmp_path.iterdir()))}.txt"
    path.write_text("\n".join(rows) + "\n")
    return read_terrain(path)


def test_the_env_slips_with_the_world_s_chance_and_a_slip_against_a_wall_pays_the_cell(tmp_path):
    terrain = rows_terrain(["...", ".I.", "..."], tmp_path)
    world = world_of({"terrain": {".": {"cost": 1.0}, "I": {"cost": 2.0, "slip": 0.4}}}, source="w")
    env = TerrainEnv(terrain_map=terrain, world=world, start=(1, 1))
    env.reset(seed=3)
    landed = []
    for _ in range(4000):
        env.reset(options={"start": (1, 1)})
        landed.append(env.step(3)[4]["position"])  # right, from the ice
    counts = {p: landed.count(p) for p in set(landed)}
    assert set(counts) == {(2, 1), (1, 0), (1, 2)}
    for cell, share in (((2, 1), 0.6), ((1, 0), 0.2), ((1, 2), 0.2)):
        sigma = np.sqrt(share * (1 - share) / 4000)
        assert abs(counts[cell] / 4000 - share) < 4 * sigma
    walled = TerrainEnv(terrain_map=rows_terrain(["#I#"], tmp_path), world=world, start=(1, 0))
    walled.reset(seed=0)
    seen = set()
    for _ in range(200):
        walled.reset(options={"start": (1, 0)})
        _, reward, _, _, info = walled.step(0)  # up: off the map, a bump; a slip sideways hits a wall
        seen.add((info["position"], reward, info["bumped"]))
    assert seen == {((1, 0), 0.0, True), ((1, 0), -2.0, False)}  # the slip pays a straight step on the ice


def test_a_hazard_ends_the_run_on_its_cell_and_a_world_without_effects_draws_as_before(tmp_path):
    world = world_of({"terrain": ICE}, source="w")
    env = TerrainEnv(terrain_map=rows_terrain([".L."], tmp_path), world=world, start=(0, 0))
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(3)
    assert terminated and not truncated and info["hazard"] and info["position"] == (1, 0) and reward == -1.0
    # slips are drawn only where a cell can slip: a walk that never stands on ice draws its noise as before
    plain = {"terrain": {".": {"cost": 1.0}, "F": {"cost": 2.0}, "I": {"cost": 1.0}}, "noise": 0.2}
    icy = {**plain, "terrain": {**plain["terrain"], "I": {"cost": 1.0, "slip": 0.5}}}
    rewards = []
    for data in (plain, icy):
        terrain = rows_terrain(["..F.I", "F..F."], tmp_path)
        env = TerrainEnv(terrain_map=terrain, world=world_of(data, source="w"), start=(0, 0))
        env.reset(seed=5)
        rewards.append([env.step(a)[1] for a in (3, 3, 1, 2, 3, 0, 3)])
    assert rewards[0] == rewards[1] and len(set(rewards[0])) == 7


def test_a_world_refuses_effects_out_of_range_in_one_line():
    for kind, message in (
        ({"cost": 1.0, "slip": 1.0}, "slip is a chance"),
        ({"cost": 1.0, "hazard": "yes"}, "hazard is true or false"),
        ({"cost": 1.0, "one_way": "up"}, "one_way is one of N, E, S, W"),
        ({"cost": 1.0, "sticky": True}, "a kind has cost, slip, hazard, one_way"),
    ):
        with pytest.raises(InputError, match=message):
            world_of({"terrain": {".": {"cost": 1.0}, "I": kind}}, source="w")


def test_the_policy_goes_round_where_a_planner_that_ignores_slip_dies(tmp_path):
    # Ice with lava above it on the short way; ground below, two steps longer.
    rows = ["............", ".LLLLLLLLLL.", "SIIIIIIIIIIG", "............"]
    terrain = rows_terrain(rows, tmp_path)
    world = world_of({"terrain": {**ICE, "I": {"cost": 1.0, "slip": 0.2}}}, source="w")
    truth = world.cell_effects(terrain, 4)
    grid_map: GridMap = terrain.grid_map
    scenarios = ScenarioSet((Scenario("along the ice", (0, 2), (), (11, 2)),), grid_map, budget_per_subgoal=200)
    ours = rollout_rows(lambda: ExpectedCostController(grid_map, truth), truth, scenarios, rollouts=100, seed=1)[0]
    optimal, sure = optimal_expected(truth, scenarios.scenarios[0])
    assert sure and ours["success_share"] == 1.0 and ours["hazard_share"] == 0.0
    assert optimal == pytest.approx(13.0) and ours["mean_cost"] == pytest.approx(13.0)  # round below, surely
    costs = np.where(truth.hazard, np.inf, truth.costs)  # A* knows the lava and ignores the slip
    blind = rollout_rows(lambda: WeightedController(grid_map, costs, 4), truth, scenarios, rollouts=100, seed=1)[0]
    assert blind["hazard_share"] > 0.5  # 1 - 0.9 ** 9 of them, about 61%


def test_where_no_way_is_sure_the_policy_takes_the_least_risk_and_arrives_most_times():
    """Two ice cells (slip 0.2) under lava are the only way to the goal; a field of ground lies behind. Each
    move from the ice drowns a tenth of the time, so the optimal policy arrives 81% of the time. Value iteration
    started from below (capped, as death-priced solves are) had walking the field forever cheaper than the
    risk: the policy wandered and never arrived."""
    rows = ["......LLL", "......IIG", "......###", "........."]
    costs = np.ones((4, 9))
    costs[2, 6:] = np.inf
    slip = np.zeros((4, 9))
    slip[1, 6:8] = 0.2
    hazard = np.zeros((4, 9), dtype=bool)
    hazard[0, 6:] = True
    effects = Effects(costs, slip, hazard, np.full((4, 9), -1, dtype=np.int8), 4)
    grid_map = GridMap.from_rows([r.replace("L", ".").replace("I", ".").replace("G", ".") for r in rows])
    policy = leg_policy(effects, (0, 1), (8, 1))
    assert not policy.sure and [policy.act((x, 1)) for x in range(8)] == [3] * 8  # straight on, over the ice
    scenarios = ScenarioSet((Scenario("risk", (0, 1), (), (8, 1)),), grid_map, budget_per_subgoal=60)
    row = rollout_rows(lambda: ExpectedCostController(grid_map, effects), effects, scenarios, rollouts=200, seed=1)[0]
    assert not row["optimal_success"] and abs(row["success_share"] - 0.81) < 0.08 and row["hazard_share"] > 0.1
