"""`coroute bench`: run planners over a seeded suite, judge every plan with the simulator, and
write results.csv, summary.md and box plots; `--report DIR` rebuilds the summary from the CSV."""
from __future__ import annotations

import sys


def register(sub):
    from ..bench.suites import SEED_BASE, SUITES

    p = sub.add_parser("bench", help="benchmark planners on the paper's experiment suites",
                       description="suites: " + "; ".join(f"{n}: {s.description}" for n, s in SUITES.items()))
    p.add_argument("--suite", default="smoke", help=f"one of {', '.join(SUITES)} (default smoke)")
    p.add_argument("--instances", type=int, default=None,
                   help="instances per configuration (suite default: 100, smoke 3)")
    p.add_argument("--methods", default=None,
                   help="comma-separated registry methods with optional options, e.g. "
                        "'greedy-construct,bilevel-gls:time_limit=5,drl:samples=1024' (default: the suite's)")
    p.add_argument("--configs", default=None, help="only configurations whose name contains one of these "
                                                    "comma-separated patterns, e.g. 'U15G5,4-2'")
    p.add_argument("--time-limit", type=float, default=None, help="time_limit for every method (seconds)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1; the machine is shared)")
    p.add_argument("--map", default=None, help="a roads file (`coroute map import`): run the suite's "
                                               "configurations on that real map")
    p.add_argument("--seed-base", type=int, default=SEED_BASE,
                   help=f"instance k uses seed SEED_BASE+k (default {SEED_BASE})")
    p.add_argument("--out", default=None, help="output folder (default bench_out/<suite>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-paper", action="store_true", help="leave the paper's numbers out of the summary")
    p.add_argument("--report", metavar="DIR", default=None,
                   help="only rebuild DIR/summary.md and DIR/plots from DIR/results.csv and print it")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..bench.runner import parse_methods, run_bench
    from ..bench.suites import filter_configs, get_suite
    from ..bench.summary import write_report
    from ..problem.errors import InputError

    if args.report:
        print(write_report(args.report, include_paper=not args.no_paper) + _gaps(args.report), end="")
        return 0
    suite = get_suite(args.suite)
    n = suite.instances if args.instances is None else args.instances
    if n < 1:
        raise InputError("--instances", f"must be >= 1, got {n}")
    if args.jobs < 1:
        raise InputError("--jobs", f"must be >= 1, got {args.jobs}")
    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError("--time-limit", f"must be > 0, got {args.time_limit}")
    specs = parse_methods(args.methods or suite.methods, args.time_limit)
    configs = filter_configs(suite.configs, args.configs)
    if args.map:
        import dataclasses

        from ..maps.roads_file import RoadMap
        road_map = RoadMap.load(args.map)  # refuse a bad file before any run
        for c in configs:
            if c.ground > len(road_map.ground_nodes):
                raise InputError("--map", f"{c.name} needs {c.ground} ground points, the map has "
                                 f"{len(road_map.ground_nodes)} (coroute map import --ground)")
        configs = [dataclasses.replace(c, map_file=str(args.map)) for c in configs]
    out = args.out or f"bench_out/{suite.name}"
    if suite.name.startswith("disturbances"):
        return _disturbances(configs, n, specs, out, args, defaults_only=suite.name == "disturbances-defaults")
    counts = run_bench(configs, n, specs, out, jobs=args.jobs, seed_base=args.seed_base,
                       progress=not args.no_progress, command=_command_line())
    if suite.name == "pareto":
        return _pareto(configs, n, out, counts, args)
    title = f"coroute bench --suite {suite.name}"
    try:
        text = write_report(out, include_paper=not args.no_paper, title=title) + _gaps(out)
    except InputError:
        text = "(no results)\n"
    print(text, end="")
    print(f"coroute bench: {counts['ran']} run, {counts['skipped']} already in {out}/results.csv, "
          f"{counts['failed']} failed" + (f"; unavailable: {', '.join(counts['unavailable'])}"
                                          if counts["unavailable"] else ""), file=sys.stderr)
    return 1 if counts["failed"] else 0


def _command_line() -> str:
    """This command as a user would type it (for the run's record in runs.jsonl)."""
    import shlex

    return "coroute " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _pareto(configs, n: int, out, counts: dict, args) -> int:
    """The pareto suite's references (the exact optimum where it is proven), then its tables and plots."""
    from ..bench import pareto
    from ..bench.runner import parse_methods, run_bench

    small = pareto.reference_configs(configs)
    if small:
        more = run_bench(small, n, parse_methods(pareto.REFERENCE), out, jobs=args.jobs, seed_base=args.seed_base,
                         progress=not args.no_progress, command=_command_line())
        counts["failed"] += more["failed"]
    print(pareto.write(out), end="")
    return 1 if counts["failed"] else 0


def _gaps(out_dir) -> str:
    """The optimality-gap table, when the results hold an exact or lower-bound reference, the
    vehicle-set table, when they hold more than one vehicle set, and the gaps to the best known plan,
    when they hold its reference methods."""
    from ..bench import best_known, optimum, vehicle_report
    from ..bench.runner import CSV_NAME, read_rows

    rows = read_rows(f"{out_dir}/{CSV_NAME}")
    return (optimum.append_to_report(out_dir, rows) + vehicle_report.append_to_report(out_dir, rows)
            + best_known.append_to_report(out_dir, rows))


def _disturbances(configs, missions: int, specs, out, args, defaults_only: bool = False) -> int:
    """Whole disturbed missions (coroute_ros/bench/disturbances.py): one folder a configuration;
    `defaults_only`: at the planner node's battery reserve alone."""
    from pathlib import Path

    from ..bench import machine
    from ..bench.disturbances import done_rows, sweep
    from ..planners.defaults import BATTERY_RESERVE
    from ..problem.errors import InputError

    if len(specs) != 1:
        raise InputError("--methods", "the disturbances suite flies one planner; give one method")
    if args.map:
        raise InputError("--map", "the disturbances suite runs on the paper's roads")
    for c in configs:
        def progress(n, total, name=c.name):
            if not args.no_progress:
                print(f"\r{name}: {n}/{total} cells", end="", file=sys.stderr, flush=True)
        folder = Path(out) / c.name.replace(" ", "_")
        resumed = len(done_rows(folder / "disturbances.csv"))
        if resumed:
            print(f"coroute bench: {resumed} missions already in {folder}/disturbances.csv are kept (delete it to "
                  "run them again)", file=sys.stderr)
        run = machine.start_run(folder, _command_line(), jobs=1)
        reserves = {"reserves": (BATTERY_RESERVE,)} if defaults_only else {}
        text = sweep(c, missions, specs[0].method, specs[0].options, folder,
                     seed_base=args.seed_base, progress=progress, **reserves)
        machine.write_run(folder, run)  # where the sweep ran (its times are this machine's)
        if not args.no_progress:
            print(file=sys.stderr)
        print(text)
    return 0
