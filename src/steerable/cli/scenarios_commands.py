"""What ``steerable scenarios list``, ``draw`` and ``random`` do, given their parsed arguments (each action's
flags are its own subparser's, `steerable.cli.parser.add_scenarios_parser`)."""

from __future__ import annotations

import argparse
from dataclasses import replace

from steerable.cli.commands import EXIT_OK
from steerable.envs.registry import default_map
from steerable.errors import InputError
from steerable.evaluation.controllers import OracleController
from steerable.evaluation.drawing import draw_scenario_set
from steerable.evaluation.protocol import evaluate
from steerable.evaluation.random_scenarios import random_keydoor_scenarios, random_scenarios
from steerable.evaluation.scenarios import (
    ScenarioSet,
    keydoor_scenario_set_to_json,
    load_keydoor_scenarios,
    load_scenarios,
    scenario_env,
    scenario_set_to_json,
    shipped_sets,
)
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap
from steerable.planning.effects import Effects, closed_moves, walkable


def scenarios_list_command(args: argparse.Namespace) -> int:
    for name in shipped_sets():
        if scenario_env(name) == "keydoor":
            stages = load_keydoor_scenarios(name)
            print(f"{name:<12} {len(stages):>3} scenarios through the {len(stages.stages)} key-door stages")
            continue
        scenario_set = load_scenarios(name)
        print(f"{name:<12} {len(scenario_set):>3} scenarios on a {scenario_set.grid_map.describe()}")
    return EXIT_OK


def scenarios_random_command(args: argparse.Namespace) -> int:
    if not args.out:
        raise InputError("scenarios random: give --out FILE")
    if args.env == "keydoor":
        if args.map:
            raise InputError("scenarios random: --map is for the grid; key-door uses its shipped stages")
        keydoor = random_keydoor_scenarios(count=args.count, seed=args.seed)
        write_json_atomic(args.out, keydoor_scenario_set_to_json(keydoor))
        print(
            f"wrote {args.out}: {len(keydoor)} scenarios through the {len(keydoor.stages)} key-door stages "
            f"(seed {args.seed})"
        )
        return EXIT_OK
    truth = None
    if args.world is not None:
        grid_map, drawing, truth = _terrain_grid(args.map, args.world)
    else:
        grid_map = drawing = GridMap.from_file(args.map) if args.map else default_map()
    if truth is not None and (truth.one_way >= 0).any():
        drawn = _walkable_scenarios(drawing, truth, args.count, args.seed)
    else:
        drawn = random_scenarios(drawing, count=args.count, seed=args.seed)
    drawn = replace(drawn, grid_map=grid_map)
    write_json_atomic(args.out, scenario_set_to_json(drawn))
    print(f"wrote {args.out}: {len(drawn)} scenarios on a {grid_map.describe()} (seed {args.seed})")
    return EXIT_OK


def _walkable_scenarios(drawing: GridMap, truth: Effects, count: int, seed: int) -> ScenarioSet:
    """``count`` scenarios whose every leg, in the file's order, can be walked past the world's one-way cells:
    drawn as `random_scenarios` draws them, 4, 16, then 64 times as many, the first ``count`` kept that can be."""
    closed = closed_moves(truth)
    for factor in (4, 16, 64):
        many = random_scenarios(drawing, count=count * factor, seed=seed)
        kept = [s for s in many.scenarios if walkable(truth, [s.start, *s.subgoals, s.target], closed=closed)][:count]
        if len(kept) == count:
            return replace(many, scenarios=tuple(kept))
    raise InputError(
        f"scenarios random: only {len(kept)} of {count * 64} scenarios drawn can be walked past the world's "
        "one-way cells; ask for fewer (--count) or fewer sub-goals"
    )


def _terrain_grid(map_file: str | None, world_file: str) -> tuple[GridMap, GridMap, Effects]:
    """A terrain map's walls and free cells, every kind it holds named by the world (else one line naming it),
    the map scenarios are drawn on (its hazards walls too: a goal on one could only be reached by dying), and
    the world's truth of it."""
    from steerable.envs.world import read_world
    from steerable.maps.terrain import read_terrain
    from steerable.maps.wallset import WallSet

    if map_file is None:
        raise InputError("scenarios random: --world goes with --map, the terrain map it names the kinds of")
    world = read_world(world_file)
    terrain = read_terrain(map_file, kinds=world.letters)
    truth = world.cell_effects(terrain)  # a kind the world does not name is refused here
    grid_map = terrain.grid_map
    if not truth.hazard.any():
        return grid_map, grid_map, truth
    drawing = GridMap(grid_map.width, grid_map.height, WallSet(~truth.passable | truth.hazard), None, None)
    return grid_map, drawing, truth


def scenarios_draw_command(args: argparse.Namespace) -> int:
    if not args.source or not args.png:
        raise InputError("scenarios draw: give a scenario file or set name and --png FILE")
    if scenario_env(args.source) == "keydoor":
        return _draw_keydoor_scenarios(args)
    scenario_set = load_scenarios(args.source)
    paths = labels = None
    if args.oracle:
        report = evaluate(OracleController(scenario_set.grid_map), scenario_set, controller_name="oracle")
        paths = [r.path for r in report.scenarios]
        labels = [f"BFS {r.steps} steps" for r in report.scenarios]
    draw_scenario_set(scenario_set, args.png, paths=paths, labels=labels, title=scenario_set.source)
    print(f"wrote {args.png}")
    return EXIT_OK


def _draw_keydoor_scenarios(args: argparse.Namespace) -> int:
    from steerable.evaluation.controllers import oracle_stages
    from steerable.evaluation.drawing import draw_keydoor_scenarios
    from steerable.evaluation.protocol import evaluate_keydoor

    scenario_set = load_keydoor_scenarios(args.source)
    report = evaluate_keydoor(oracle_stages(scenario_set.stages), scenario_set) if args.oracle else None
    draw_keydoor_scenarios(scenario_set, args.png, report=report)
    print(f"wrote {args.png}")
    return EXIT_OK
