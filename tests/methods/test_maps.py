"""`train_maps` learns to steer on maps it never saw (small config, fixed seed, a success threshold), the same
seed gives the same network, and the measured ablation (the paper's SIL loss) stays measurably worse."""

import pytest
import torch

from steerable.evaluation.controllers import MapController, StepByStep
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_scenarios
from steerable.maps.generate import family_map
from steerable.methods.maps.config import MapsConfig
from steerable.methods.maps.train import train_maps
from steerable.subgoals.maps_net import move_model_errors

SMALL = MapsConfig(episodes=300, seed=0)


@pytest.fixture(scope="module")
def trained():
    return train_maps(SMALL)


def _held_out(families=("rooms", "maze", "maze-loops", "obstacles"), size=(24, 20)):
    for k, family in enumerate(families):
        grid_map = family_map(family, *size, 500 + k, stream="heldout")
        yield family, random_scenarios(grid_map, count=5, seed=500 + k)


def test_steers_on_held_out_maps_of_every_kind(trained):
    for family, scenario_set in _held_out():
        scenario_set = scenario_set.__class__(
            scenario_set.scenarios, scenario_set.grid_map, budget_per_subgoal=len(scenario_set.grid_map.free_cells)
        )
        report = evaluate(MapController(trained.net, scenario_set.grid_map), scenario_set)
        assert report.summary.success_rate >= 0.9, family
        assert report.summary.mean_optimal_ratio <= 1.05, family


def test_the_move_model_has_learned_the_walls_of_unseen_maps(trained):
    for _family, scenario_set in _held_out(size=(32, 32)):
        errors = move_model_errors(trained.net, torch.from_numpy(scenario_set.grid_map.wall_mask[None]))
        assert errors["wall_moves_wrong"] <= 0.01 * errors["wall_moves"]
        assert errors["open_moves_wrong"] <= 0.01 * errors["open_moves"]


def test_the_papers_lower_bound_loss_leaves_walls_open():
    result = train_maps(MapsConfig(episodes=150, seed=0, loss="sil"))
    grid_map = family_map("maze", 20, 20, 3, stream="heldout")
    errors = move_model_errors(result.net, torch.from_numpy(grid_map.wall_mask[None]))
    assert errors["wall_moves_wrong"] > 0.2 * errors["wall_moves"]


def test_same_seed_same_network_other_seed_other():
    def weights(seed):
        net = train_maps(MapsConfig(episodes=20, seed=seed)).net
        return torch.cat([p.detach().flatten() for p in net.parameters()])

    assert torch.equal(weights(3), weights(3))
    assert not torch.equal(weights(3), weights(4))


def test_both_planners_walk_shortest_believed_paths(trained):
    """A* over the learned move model and the network's own value iteration: same successes, same steps."""
    for _family, scenario_set in _held_out():
        grid_map = scenario_set.grid_map
        scenario_set = scenario_set.__class__(scenario_set.scenarios, grid_map, budget_per_subgoal=400)
        searched = evaluate(MapController(trained.net, grid_map, planner="astar"), scenario_set)
        iterated = evaluate(MapController(trained.net, grid_map, planner="value_iteration"), scenario_set)
        assert [r.success for r in searched.scenarios] == [r.success for r in iterated.scenarios]
        assert [r.steps for r in searched.scenarios] == [r.steps for r in iterated.scenarios]


def test_the_agent_acts_on_its_learned_move_model_not_the_walls(trained):
    """The planner reads only what the network believes: corrupt the model and the path changes (through a
    wall it now believes open), though the map is the same."""
    import copy

    import numpy as np

    from steerable.maps.generate import generate_map

    grid_map = generate_map("rooms", 16, 16, 1)
    start, goal = (0, 0), (15, 15)
    honest = MapController(trained.net, grid_map)
    assert (honest.model == trained.net.believed_moves(grid_map.wall_mask)).all()
    corrupt_net = copy.deepcopy(trained.net)
    with torch.no_grad():
        corrupt_net.model[-1].bias.fill_(50.0)  # every move believed to leave its cell
    corrupt = MapController(corrupt_net, grid_map)
    assert corrupt.model.all() and not honest.model.all()
    honest_path, corrupt_path = honest.planned_path(start, goal), corrupt.planned_path(start, goal)
    assert all(not grid_map.wall_mask[y, x] for x, y in honest_path)
    assert any(grid_map.wall_mask[y, x] for x, y in corrupt_path)  # it plans through walls it cannot see
    assert corrupt_path != honest_path and len(corrupt_path) - 1 == 30  # Manhattan: it believes the map open
    assert np.array_equal(grid_map.wall_mask, generate_map("rooms", 16, 16, 1).wall_mask)


def test_a_bump_corrects_the_belief_and_the_agent_goes_round(trained):
    """A model that takes a wall for open plans through it; the bump tells the agent, which plans again."""
    import copy

    from steerable.evaluation.scenarios import Scenario, ScenarioSet
    from steerable.maps.grid_map import GridMap

    grid_map = GridMap.from_rows([".....", ".###.", "....."])
    controller = MapController(copy.deepcopy(trained.net), grid_map)
    controller.believe((2, 0), 1, True)  # believe the move down from [2, 0] into the wall [2, 1] open
    assert controller.model[1, 0, 2]
    assert controller.planned_path((2, 0), (2, 2))[1] == (2, 1)  # through the wall it cannot see
    scenario_set = ScenarioSet((Scenario("through", (2, 0), (), (2, 2)),), grid_map, budget_per_subgoal=30)
    result = evaluate(controller, scenario_set).scenarios[0]
    assert result.success and not controller.model[1, 0, 2]  # it felt the wall, and believes it now
    assert result.steps == 1 + 6  # one bump, then round the wall: 2 + 2 + 2 moves


def test_the_protocol_plays_a_planned_path_as_it_would_step_it(trained):
    """`plan_ahead` (the moves of a believed path, played in compiled code until one surprises the agent) walks
    exactly what `act` one step at a time walks, bumps and corrections included."""
    import copy

    from steerable.evaluation.scenarios import ScenarioSet

    class OneStepAtATime(StepByStep):
        def __init__(self, controller):
            self.inner, self.num_moves = controller, controller.num_moves

        def act(self, position, goal):
            return self.inner.act(position, goal)

        def bumped(self, position, action):
            self.inner.bumped(position, action)

    for _family, scenario_set in _held_out():
        scenario_set = ScenarioSet(scenario_set.scenarios, scenario_set.grid_map, budget_per_subgoal=400)
        wrong = copy.deepcopy(trained.net)
        with torch.no_grad():
            wrong.model[-1].bias[1] += 8.0  # "down" believed open almost everywhere: many bumps to learn from
        for net in (trained.net, wrong):
            played = evaluate(MapController(net, scenario_set.grid_map), scenario_set)
            stepped = evaluate(OneStepAtATime(MapController(net, scenario_set.grid_map)), scenario_set)
            assert played.to_json() == stepped.to_json()
        assert any(r.steps > r.optimal_steps for r in played.scenarios)  # the bumps were there to be felt


def test_the_move_models_own_loss_learns_every_arrangement_of_eight_moves():
    """With 8 moves a diagonal reads three cells. Taught by what each experienced move did (it left its cell or
    bumped), the model gets far fewer of the 240 arrangements around a free cell wrong than taught by the
    Bellman error alone (200 maps, seed 0: 55 against 197 on this machine)."""
    import itertools

    import numpy as np

    from steerable.subgoals.maps_net import true_moves

    around = [(dy, dx) for dy, dx in itertools.product((-1, 0, 1), repeat=2) if (dy, dx) != (0, 0)]
    patterns = []
    for bits in itertools.product((0, 1), repeat=8):
        walls = np.zeros((5, 5), dtype=bool)
        for (dy, dx), bit in zip(around, bits, strict=True):
            walls[2 + dy, 2 + dx] = bool(bit)
        if not (walls[1, 2] and walls[3, 2] and walls[2, 1] and walls[2, 3]):  # no move leaves a walled-in cell
            patterns.append(walls)
    batch = torch.from_numpy(np.stack(patterns))
    wrong = {}
    for supervision in (1.0, 0.0):
        net = train_maps(MapsConfig(episodes=200, moves=8, seed=0, move_supervision=supervision)).net
        with torch.no_grad():
            believed = net.move_logits(batch)[:, :, 2, 2] > 0
        wrong[supervision] = int((believed != true_moves(batch, 8)[:, :, 2, 2]).any(1).sum())
    assert len(patterns) == 240
    assert wrong[1.0] <= 90 and wrong[0.0] >= 150, wrong
