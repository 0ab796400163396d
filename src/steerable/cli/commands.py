"""What each command of the command line does, given its parsed arguments: calls into the library, prints,
writes. Parsing is `steerable.cli` alone.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from steerable.cli.reproduce import runner_of
from steerable.config import TrainConfig, default_config, load_config
from steerable.envs.registry import GRID, default_map
from steerable.errors import InputError, require_extra
from steerable.evaluation.controllers import Controller
from steerable.evaluation.drawing import format_eval_table
from steerable.evaluation.planning import Order
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap, Pos
from steerable.maps.stages import stages_or_default

if TYPE_CHECKING:
    from steerable.envs.world import World
    from steerable.evaluation.results import ScenarioResult
    from steerable.evaluation.steerable_run import SteerableRun

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT = 0, 1, 2


def train_command(args: argparse.Namespace) -> int:
    if args.task not in ("grid", "terrain") and (args.start is not None or args.target is not None):
        raise InputError(f"train {args.task}: --start and --target are for train grid")
    if args.task == "maps":
        return _train_maps(args)
    if args.task == "terrain":
        return _train_terrain(args)
    if args.world or args.steps:
        raise InputError(f"train {args.task}: --world and --steps are for train terrain")
    from steerable.envs.vector import grid_task, keydoor_task
    from steerable.training.log import ProgressBar, summary_line
    from steerable.training.loop import refuse_paths_on_large_maps, train
    from steerable.training.run_files import refuse_taken_run_dir
    from steerable.training.runs import save_run

    if args.moves:
        raise InputError(f"train {args.task}: --moves is for train maps (the paper's tasks have four)")
    config = load_config(args.config, task=args.task) if args.config else default_config(args.task)
    overrides = {k: v for k, v in (("episodes", args.episodes), ("seed", args.seed)) if v is not None}
    config = config.replace(**overrides) if overrides else config
    stages = None
    if args.task == "keydoor":
        stages = stages_or_default(args.map)
        task = keydoor_task(stages)
    else:
        grid_map = GridMap.from_file(args.map) if args.map else default_map()
        if args.start is not None or args.target is not None:
            grid_map = _marked(grid_map, args.start, args.target, args.map)
        if grid_map.start is None:
            raise InputError(f"{args.map}: the training map needs a start: an S in it, or --start X,Y")
        task = grid_task(grid_map, GRID.goal_reward)
        if args.config is None and grid_map.width * grid_map.height > PAPER_CELLS:
            refuse_paths_on_large_maps(config, task)  # a run that cannot start says that alone
            print(_large_map_notice(grid_map, config), file=sys.stderr)
    refuse_taken_run_dir(args.out)  # before training, not after
    with ProgressBar(config.episodes, "train") as bar:
        result = train(config, task, progress=bar)
    save_run(result, args.out, stages=stages)
    print(summary_line(result.summary, num_stages=task.num_stages))
    print(f"wrote {args.out}")
    return EXIT_OK


PAPER_CELLS = 20 * 20
"""The paper's grid: a map with more cells than this is one its defaults were not made for."""


def _large_map_notice(grid_map: GridMap, config: TrainConfig) -> str:
    """What ``train grid`` with the paper's defaults will do on a map larger than the paper's, and the preset
    that explores it."""
    return (
        f"train grid: {grid_map.describe()}, larger than the paper's 20 x 20, with the paper's defaults: "
        f"{config.episodes:,} episodes of A2C with SIL and RND, {config.max_steps} steps each, which explore "
        "little of a map this size and take long; `--config places` explores it with memory and "
        "steers on what the walks sensed"
    )


def _marked(grid_map: GridMap, start: Pos | None, target: Pos | None, where: object) -> GridMap:
    """``grid_map`` with ``--start`` and ``--target``, where given, as its start and target."""
    try:
        start = start if start is not None else grid_map.start
        target = target if target is not None else grid_map.target
        return GridMap(grid_map.width, grid_map.height, grid_map.walls, start, target)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None


def _train_maps(args: argparse.Namespace) -> int:
    from steerable.config import maps_config_from_dict, read_settings_file
    from steerable.training.log import ProgressBar
    from steerable.training.maps import train_maps
    from steerable.training.maps_run import save_maps_run
    from steerable.training.run_files import refuse_taken_run_dir

    if args.map:
        raise InputError("train maps: trains on generated maps; --map is for grid and keydoor")
    data = read_settings_file(args.config) if args.config else {}
    overrides = {
        k: v for k, v in (("episodes", args.episodes), ("seed", args.seed), ("moves", args.moves)) if v is not None
    }
    config = maps_config_from_dict({**data, **overrides}, source=args.config or "train maps")
    refuse_taken_run_dir(args.out)  # before training, not after
    with ProgressBar(config.episodes, "train maps", shown="coverage", shown_as="coverage") as bar:
        result = train_maps(config, progress=bar)
    save_maps_run(result, args.out)
    s = result.summary
    print(
        f"trained on {s['episodes']} maps ({s['env_steps']} env steps, {s['updates']} updates) in "
        f"{s['train_seconds']:.1f} s; exploration covered {s['mean_coverage']:.0%} of each map; "
        f"inverse module accuracy {s['inverse_accuracy']:.3f}"
    )
    print(f"wrote {args.out}")
    return EXIT_OK


def _train_terrain(args: argparse.Namespace) -> int:
    from steerable.config import TerrainConfig, read_settings_file, terrain_config_from_dict
    from steerable.training.log import ProgressBar
    from steerable.training.run_files import refuse_taken_run_dir
    from steerable.training.terrain import save_terrain_run, train_terrain

    if not args.map or not args.world:
        raise InputError("train terrain: give --map FILE (the map, with kinds of ground) and --world WORLD")
    if args.target is not None or args.episodes is not None:
        raise InputError("train terrain: --target and --episodes are for grid and keydoor (terrain takes --steps)")
    data = read_settings_file(args.config) if args.config else {}
    overrides = {k: v for k, v in (("seed", args.seed), ("moves", args.moves), ("steps", args.steps)) if v is not None}
    config = terrain_config_from_dict({**data, **overrides}, source=args.config or "train terrain")
    assert isinstance(config, TerrainConfig)
    refuse_taken_run_dir(args.out)
    with ProgressBar(config.steps or 1, "train terrain", shown="coverage", shown_as="budget") as bar:
        result = train_terrain(args.map, args.world, config, start=args.start, progress=bar)
    save_terrain_run(result, args.out)
    s = result.summary
    print(
        f"walked {s['env_steps']} steps ({s['steps_per_free_cell']:.3f} per free cell of the start's region of "
        f"{s['region_cells']}) in {s['train_seconds']:.1f} s; stepped on {s['kinds_stepped_on']} of {s['kinds']} "
        f"kinds; stopped: {s['stopped']}"
    )
    print(f"wrote {args.out}")
    return EXIT_OK


def maps_terrain_command(args: argparse.Namespace) -> int:
    from steerable.maps.terrain import paint_terrain, write_terrain

    grid_map = GridMap.from_file(args.map)
    letters = paint_terrain(grid_map, args.seed)
    write_terrain(args.out, letters)
    kinds, counts = np.unique(letters[~grid_map.wall_mask], return_counts=True)
    shares = ", ".join(f"{k} {c / counts.sum():.0%}" for k, c in zip(kinds, counts, strict=True))
    print(f"wrote {args.out} ({grid_map.describe()}; kinds of ground: {shares})")
    return EXIT_OK


def maps_generate_command(args: argparse.Namespace) -> int:
    from steerable.maps.generate import generate_map, parse_size

    width, height = parse_size(args.size)
    grid_map = generate_map(args.kind, width, height, args.seed, loops=args.loops)
    return _write_map(grid_map, args.out)


def maps_minigrid_command(args: argparse.Namespace) -> int:
    from steerable.maps.minigrid_import import from_minigrid

    return _write_map(from_minigrid(args.env_id, args.seed), args.out)


def _write_map(grid_map: GridMap, out: Path) -> int:
    from steerable.files import write_text_atomic

    write_text_atomic(out, "\n".join(grid_map.to_rows()) + "\n")
    print("\n".join(grid_map.to_rows()))
    print(f"wrote {out} ({grid_map.describe()}, {len(grid_map.free_cells)} free cells)")
    return EXIT_OK


def evaluate_command(args: argparse.Namespace) -> int:
    from steerable.evaluation.steering import steer_queries, steer_scenarios

    if args.oracle == bool(args.run):
        raise InputError("evaluate: give either a run directory or --oracle")
    run = None
    if args.run:
        from steerable.training.run_kinds import open_run

        run = open_run(args.run)
    default = run.controllers[0] if run is not None else "subgoal"  # a run steers with its first by default
    controller = "oracle" if args.oracle else args.controller or default
    if args.rollouts or args.seed is not None:
        return _evaluate_rollouts(args, run)
    if args.world or args.weights:
        if args.scen:
            raise INPUT_WORLD_SCEN
        world, weights = _world_and_weights(args)
        report = steer_scenarios(
            args.scenarios,
            run=run,
            controller=controller,
            order=args.order,
            map_file=args.map,
            label=str(args.scenarios),
            world=world,
            weights=weights,
            moves=args.moves or 4,
        )
    elif args.scen:
        if args.order:
            raise InputError("evaluate: --order is for --scenarios; a .scen query has no sub-goals to order")
        if args.moves and run is not None:
            raise InputError("evaluate: a run steers with the moves it learned; --moves is for --oracle")
        report = steer_queries(
            args.scen, run=run, controller=controller, map_file=args.map, limit=args.limit, moves=args.moves or 4
        )
    else:
        if args.limit or args.moves:
            raise InputError("evaluate: --limit and --moves are for --scen")
        report = steer_scenarios(
            args.scenarios,
            run=run,
            controller=controller,
            order=args.order,
            map_file=args.map,
            label=str(args.scenarios),
        )
    if args.json:
        # a benchmark file's paths run to thousands of cells: one line each, not one line a coordinate
        write_json_atomic(args.json, report.to_json(), indent=None if args.scen else 2)
    print(format_eval_table(report))
    if args.json:
        print(f"wrote {args.json}")
    return EXIT_OK


def _evaluate_rollouts(args: argparse.Namespace, run: Any) -> int:
    from steerable.envs.world import read_world
    from steerable.evaluation.steering import steer_rollouts

    if not args.rollouts:
        raise InputError("evaluate: --seed is the seed of --rollouts' chance; give --rollouts N")
    if not args.world:
        raise InputError("evaluate: --rollouts plays the world's chance; give --world WORLD")
    if args.scen or args.weights:
        raise InputError("evaluate: --rollouts is for --scenarios on a terrain map, not --scen or --weights")
    if args.order and args.order != "given":
        raise InputError("evaluate: --rollouts plays the sub-goals in the file's order (--order given)")
    report = steer_rollouts(
        args.scenarios,
        run=run,
        controller=args.controller,
        map_file=args.map,
        world=read_world(args.world),
        rollouts=args.rollouts,
        seed=args.seed or 0,
        moves=args.moves or 4,
        label=str(args.scenarios),
    )
    if args.json:
        rows = [r.to_json() for r in report.scenarios]
        write_json_atomic(args.json, {"scenarios": rows, "summary": asdict(report.summary), **report.meta}, indent=None)
    print(format_eval_table(report))
    if args.json:
        print(f"wrote {args.json}")
    return EXIT_OK


INPUT_WORLD_SCEN = InputError("evaluate: --world and --weights are for --scenarios on a terrain map, not --scen")


def _world_and_weights(args: argparse.Namespace) -> tuple[World | None, np.ndarray | None]:
    """The world (``--world``) and the weights (``--weights``) read, each None where not given."""
    from steerable.envs.world import read_world
    from steerable.maps.terrain import read_cost_array

    if args.weights and not args.oracle:
        raise InputError("evaluate: --weights plans on given costs with --oracle, no run")
    world = read_world(args.world) if args.world else None
    weights = read_cost_array(args.weights) if args.weights else None
    return world, weights


def steer_command(args: argparse.Namespace) -> int:
    from steerable.evaluation.drawing import draw_steered, path_ascii
    from steerable.evaluation.protocol import run_scenario
    from steerable.evaluation.results import EvalReport, EvalSummary
    from steerable.evaluation.scenarios import parse_scenarios
    from steerable.evaluation.steering import refuse_controller
    from steerable.training.run_kinds import open_run

    run = open_run(args.run)
    controller = args.controller or run.controllers[0]
    try:
        refuse_controller(run, controller, flag="--controller")
    except InputError as err:
        raise InputError(f"steer: {err}") from None
    grid_map = run.steering_map(args.map) or default_map()
    steerer: Controller = run.controller(controller, grid_map)
    budget, visits = args.budget or run.default_budget(grid_map), run.visit_counts(controller)
    data = {
        "scenarios": [
            {
                "name": "steer",
                "start": list(args.start),
                "subgoals": [list(p) for p in args.via],
                "target": list(args.target),
            }
        ]
    }
    try:
        scenario_set = parse_scenarios(data, source="steer", grid_map=grid_map)
    except InputError as err:  # name the flag, not the scenario-file field it became
        message = re.sub(
            r"steer: scenario 'steer' \(#0\): field 'subgoals\[(\d+)\]'",
            lambda m: f"--via #{int(m.group(1)) + 1}",
            str(err),
        )
        message = re.sub(r"steer: scenario 'steer' \(#0\): field '(start|target)'", r"--\1", message)
        raise InputError(f"steer: {message}") from None
    result = run_scenario(
        steerer,
        scenario_set.scenarios[0],
        grid_map=grid_map,
        order=Order(args.order),
        budget_per_subgoal=budget,
        visit_counts=visits,
    )
    print(path_ascii(grid_map, scenario_set.scenarios[0], result.path))
    if result.reason:
        print(f"FAILED: {result.reason}")
        return EXIT_OK
    costed = _costed(run, args, result, steerer.num_moves) if args.world else None
    row = costed or result
    print(format_eval_table(EvalReport([row], EvalSummary.of([row]), controller, args.order, "steer"), summary=False))
    if costed is not None:
        ratio = f"{costed.optimal_ratio:.4f}" if costed.optimal_ratio is not None else "n/a"
        print(f"cost {costed.cost:.3f} in {args.world}, optimal cost {costed.optimal_cost:.3f} (ratio {ratio})")
    print(
        f"{'success' if result.success else 'FAILED'}: sub-goals {result.subgoals_reached}/{result.subgoals_total}, "
        f"steps {result.steps}, optimal steps {result.optimal_steps} (ratio {result.optimal_ratio:.2f})"
        + (", left the grid" if result.left_grid else "")
    )
    if args.png:
        colours = run.terrain_map(args.map).colours if run is not None and run.plans_costs else None
        title = f"cost {costed.cost:.2f} (optimal {costed.optimal_cost:.2f})" if costed is not None else None
        draw_steered(grid_map, scenario_set.scenarios[0], result, args.png, colours=colours, title=title)
        print(f"wrote {args.png}")
    return EXIT_OK


def _costed(run: SteerableRun, args: argparse.Namespace, result: ScenarioResult, num_moves: int) -> ScenarioResult:
    """The steered row with its path's true cost in ``--world``, beside the optimum through the same goals."""
    from steerable.envs.world import read_world
    from steerable.evaluation.terrain_costs import costed_row

    costs = read_world(args.world).cell_costs(run.terrain_map(args.map))
    return costed_row(result, costs, num_moves)


def diagnose_command(args: argparse.Namespace) -> int:
    from steerable.evaluation.diagnostics import diagnose
    from steerable.evaluation.drawing import format_diagnosis_table
    from steerable.training.runs import load_run
    from steerable.training.terrain import is_terrain_run

    if is_terrain_run(args.run):
        return _diagnose_terrain(args)
    if args.world:
        raise InputError("diagnose: --world is for a train-terrain run")
    run = load_run(args.run)
    maps = list(run.task.maps)  # one a key-door stage
    epochs = args.upper_bound_epochs if args.upper_bound else 0
    diagnoses = diagnose(
        run.nets.subgoal, maps, subgoal_pairs=run.subgoal_pairs, upper_bound_epochs=epochs, mask_walls=args.mask_walls
    )
    if args.json:
        write_json_atomic(args.json, [d.to_json() for d in diagnoses])
    print(format_diagnosis_table(diagnoses))
    if run.subgoal_pairs is None:
        print("(the run holds no D_s pairs: trained without editing, or by an older steerable)")
    if args.json:
        print(f"wrote {args.json}")
    return EXIT_OK


def _diagnose_terrain(args: argparse.Namespace) -> int:
    """``diagnose RUN [--world WORLD]`` on a train-terrain run: each kind's learned cost and effects."""
    from steerable.envs.world import read_world
    from steerable.training.terrain import ground_table, load_terrain_run

    if args.upper_bound or args.mask_walls:
        raise InputError("diagnose: --upper-bound and --mask-walls are for a run with a sub-goal network")
    run = load_terrain_run(args.run)
    rows = ground_table(run, read_world(args.world) if args.world else None)

    def cells(row: dict[str, Any]) -> list[str]:
        cost = f"{row['cost']:.3f}" if row["cost"] is not None else "never stepped on"
        slip = f"{row['slip']:.3f}" if row["slip"] is not None else "-"
        hazard = {True: "yes", False: "no", None: "-"}[row["hazard"]]
        return [cost, slip, hazard, row["one_way"] or "-"]

    head = ["kind", "cells", "cost", "slip", "hazard", "one way", "moves from"]
    if args.world:
        head += ["true cost", "true slip", "true hazard", "true one way"]
    lines = [head]
    for row in rows:
        line = [row["kind"], str(row["cells"]), *cells(row), str(row["moves_from"])]
        if args.world:
            true = row["true"]
            hazard = "yes" if true["hazard"] else "no"
            line += [f"{true['cost']:.3f}", f"{true['slip']:.3f}", hazard, true["one_way"] or "-"]
        lines.append(line)
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    for line in lines:
        print("  ".join(cell.ljust(width) for cell, width in zip(line, widths, strict=True)).rstrip())
    summary = run.summary
    print(
        f"learned from {summary.get('env_steps', 0):,} steps ({summary.get('steps_per_free_cell', 0):.2f} a free cell "
        f"of the start's region), {summary.get('deaths', 0)} death(s)"
        + ("" if run.effects is not None else "; costs alone (trained with effects off, or by an older steerable)")
    )
    if args.json:
        write_json_atomic(args.json, rows)
        print(f"wrote {args.json}")
    return EXIT_OK


def bench_planning_command(args: argparse.Namespace) -> int:
    from steerable.experiments.bench_planning import bench_planning, planning_table, random_queries
    from steerable.maps.movingai import check_queries_fit, read_scen
    from steerable.training.run_kinds import open_run

    if args.world is not None:
        return _bench_planning_world(args)
    if args.run is None:
        raise InputError("bench planning: give a `train maps` run (or --world WORLD to time planning over costs)")
    net = open_run(args.run).move_model
    if net is None:
        raise InputError(f"bench planning: {args.run} is not a train-maps run with a move model")
    if args.moves is not None and args.moves != net.num_moves:
        raise InputError(f"bench planning: {args.run} plans with {net.num_moves} moves, not --moves {args.moves}")
    grid_map = GridMap.from_file(args.map)
    if args.scen:
        scen = read_scen(args.scen)
        check_queries_fit(scen, grid_map)
        queries = [(q.start, q.goal) for q in scen.queries[: args.queries]]
    else:
        queries = random_queries(grid_map, args.queries, args.seed)
    data = bench_planning(net, grid_map, queries)
    data["command"] = (
        f"steerable bench planning {args.run} --map {args.map}"
        + (f" --scen {args.scen}" if args.scen else "")
        + (f" --moves {args.moves}" if args.moves else "")
    )
    write_json_atomic(args.json, data)
    print(planning_table(data))
    print(f"wrote {args.json}")
    return EXIT_OK


def _bench_planning_world(args: argparse.Namespace) -> int:
    """``bench planning [RUN] --map MAP --world WORLD``: our weighted A* beside pyastar2d, over a terrain run's
    learned costs of the map or, without a run, the world's true costs."""
    from steerable.envs.world import read_world
    from steerable.experiments.bench_planning import random_queries
    from steerable.experiments.bench_weighted import bench_weighted, weighted_table
    from steerable.experiments.machine import machine
    from steerable.maps.movingai import check_queries_fit, read_scen
    from steerable.maps.terrain import read_terrain
    from steerable.training.run_kinds import open_run
    from steerable.training.terrain import load_terrain_run

    require_extra("pyastar2d", "bench", "bench planning --world (pyastar2d is its yardstick)")
    world = read_world(args.world)
    terrain = read_terrain(args.map, kinds=world.letters)
    costs = world.cell_costs(terrain)
    planned = "the world's true costs"
    if args.run is not None:
        if not open_run(args.run).plans_costs:
            raise InputError(f"bench planning --world: {args.run} learned no costs (a `train terrain` run does)")
        run = load_terrain_run(args.run)
        costs = run.model.cost_grid(run.terrain_map(args.map))
        planned = f"{args.run}'s learned costs"
    moves = args.moves or 4
    if args.scen:
        scen = read_scen(args.scen)
        check_queries_fit(scen, terrain.grid_map)
        queries = [(q.start, q.goal) for q in scen.queries[: args.queries]]
    else:
        queries = random_queries(terrain.grid_map, args.queries, args.seed)
    data = bench_weighted(terrain.passable, costs, queries, moves=moves)
    data.update(map=str(args.map), world=str(args.world), planned=planned, machine=machine())
    data["command"] = (
        "steerable bench planning"
        + (f" {args.run}" if args.run else "")
        + f" --map {args.map} --world {args.world}"
        + (f" --scen {args.scen}" if args.scen else "")
        + (f" --moves {args.moves}" if args.moves else "")
    )
    write_json_atomic(args.json, data)
    print(weighted_table(data))
    print(f"wrote {args.json}")
    return EXIT_OK


def bench_command(args: argparse.Namespace) -> int:
    if args.out is None:
        raise InputError("bench: --out DIR is required (or `steerable bench planning ...`)")
    require_extra("stable_baselines3", "bench", "steerable bench (its peers are Stable-Baselines3's)")
    from steerable.experiments.bench import run_bench, write_bench

    print(
        f"benchmarking ({'quick' if args.quick else 'full'}): training, env and forward limits, memory", file=sys.stderr
    )
    results = run_bench(quick=args.quick)
    command = "steerable bench --out DIR" + (" --quick" if args.quick else "")
    path = write_bench(results, args.out, command=command)
    print(path.read_text())
    print(f"wrote {args.out / 'bench.json'} and {path}")
    return EXIT_OK


def sweep_command(args: argparse.Namespace) -> int:
    from steerable.experiments.sweep import load_sweep_spec, run_sweep
    from steerable.experiments.sweep_report import sweep_markdown, write_sweep_report

    spec = load_sweep_spec(args.spec)
    runner = runner_of(args)
    trials = len(spec.settings()) * len(spec.seeds)
    print(
        f"sweeping {len(spec.settings())} setting(s) x {len(spec.seeds)} seed(s) = {trials} trials on {runner.backend}",
        file=sys.stderr,
    )
    results = run_sweep(
        spec, args.out, runner=runner, resume=args.resume, log=lambda line: print(line, file=sys.stderr, flush=True)
    )
    command = f"steerable sweep {args.spec} --out {args.out} --backend {runner.backend}"
    report = write_sweep_report(results, args.out, command=command)
    print(sweep_markdown(results))
    print(f"wrote {report} and {args.out / 'results.json'} in {results['wall_seconds']:.0f} s")
    return EXIT_OK


def serve_command(args: argparse.Namespace) -> int:
    for module in ("fastapi", "uvicorn"):
        require_extra(module, "web", "steerable serve")
    import torch
    import uvicorn

    from steerable.web.app import LOOPBACK, create_app

    if args.port > 65535:
        raise InputError(f"--port must be at most 65535, got {args.port}")
    token = args.token if args.token is not None else os.environ.get("STEERABLE_TOKEN") or None
    if args.host not in LOOPBACK and not token:
        raise InputError(
            f"--host {args.host} lets other machines in: give --token TOKEN (or set STEERABLE_TOKEN) so that every "
            "API call must carry it"
        )
    torch.set_num_threads(1)  # the networks are small: one thread per request is fastest
    app = create_app(args.runs, args.maps, worlds_dir=args.worlds, workers=args.workers, token=token)
    served = f"{args.runs}" + (f", the maps in {args.maps}" if args.maps else "")
    served += f", the worlds in {args.worlds}" if args.worlds else ""
    print(
        f"steerable: serving {served} at http://{args.host}:{args.port}/ with {app.state.workers} steering worker(s)"
        + (", token required" if token else "")
        + " (Ctrl-C stops)",
        flush=True,
    )
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")  # SIGTERM: drains, then exits
    return EXIT_OK
