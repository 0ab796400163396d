"""What ``steerable bench`` and ``steerable sweep`` do, given their parsed arguments: the measurements and the
sweeps, written to files and printed (parsing is `steerable.cli.parser` alone)."""

from __future__ import annotations

import argparse
import sys

from steerable.cli.exits import EXIT_OK
from steerable.cli.reproduce import runner_of
from steerable.errors import InputError, require_extra
from steerable.evaluation.steerable_run import steering_costs
from steerable.files import write_json_atomic
from steerable.maps.grid_map import GridMap


def bench_planning_command(args: argparse.Namespace) -> int:
    from steerable.bench.planners import bench_planning, planning_table
    from steerable.evaluation.steerable_run import ModelSteering
    from steerable.methods.registry import load_run

    if args.world is not None:
        return _bench_planning_world(args)
    if args.run is None:
        raise InputError("bench planning: give a `train maps` run (or --world WORLD to time planning over costs)")
    run = load_run(args.run)
    net = run.move_model if isinstance(run, ModelSteering) else None
    if net is None:
        raise InputError(f"bench planning: {args.run} is not a train-maps run with a move model")
    if args.moves is not None and args.moves != net.num_moves:
        raise InputError(f"bench planning: {args.run} plans with {net.num_moves} moves, not --moves {args.moves}")
    grid_map = GridMap.from_file(args.map)
    data = bench_planning(net, grid_map, _queries(args, grid_map))
    data["command"] = (
        f"steerable bench planning {args.run} --map {args.map}"
        + (f" --scen {args.scen}" if args.scen else "")
        + (f" --moves {args.moves}" if args.moves else "")
    )
    write_json_atomic(args.json, data)
    print(planning_table(data))
    print(f"wrote {args.json}")
    return EXIT_OK


def _queries(args: argparse.Namespace, grid_map: GridMap) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``bench planning``'s queries on ``grid_map``: the first ``--queries`` of ``--scen`` (checked to fit), or
    as many random ones by ``--seed``."""
    from steerable.bench.planners import random_queries
    from steerable.maps.movingai import check_queries_fit, read_scen

    if not args.scen:
        return random_queries(grid_map, args.queries, args.seed)
    scen = read_scen(args.scen)
    check_queries_fit(scen, grid_map)
    return [(q.start, q.goal) for q in scen.queries[: args.queries]]


def _bench_planning_world(args: argparse.Namespace) -> int:
    """``bench planning [RUN] --map MAP --world WORLD``: our weighted A* beside pyastar2d, over a terrain run's
    learned costs of the map or, without a run, the world's true costs."""
    from steerable.bench.weighted import bench_weighted, weighted_table
    from steerable.envs.world import read_world
    from steerable.machine import machine
    from steerable.maps.terrain import read_terrain
    from steerable.methods.registry import load_run

    require_extra("pyastar2d", "bench", "bench planning --world (pyastar2d is its yardstick)")
    world = read_world(args.world)
    terrain = read_terrain(args.map, kinds=world.letters)
    costs = world.cell_costs(terrain)
    planned = "the world's true costs"
    if args.run is not None:
        run = steering_costs(load_run(args.run))
        if run is None:
            raise InputError(f"bench planning --world: {args.run} learned no costs (a `train terrain` run does)")
        costs = run.learned_costs(run.terrain_map(args.map))
        planned = f"{args.run}'s learned costs"
    moves = args.moves or 4
    data = bench_weighted(terrain.passable, costs, _queries(args, terrain.grid_map), moves=moves)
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
    from steerable.bench.run import run_bench, write_bench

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
    from steerable.experiments.sweep_report import SWEEP_REPORT, sweep_markdown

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
    results = {**results, "command": command}  # the sweep's results.json records how it ran
    report = SWEEP_REPORT.write(results, args.out, command=command)
    print(sweep_markdown(results))
    print(f"wrote {report} and {args.out / 'results.json'} in {results['wall_seconds']:.0f} s")
    return EXIT_OK
