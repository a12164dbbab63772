"""`coroute plan INSTANCE --method M -o PLAN`: any registered planner; the plan is always checked."""
from __future__ import annotations

from pathlib import Path

from ..planners.defaults import DEFAULT_BUDGET_MIN_S, DEFAULT_BUDGET_PER_TASK_S, RESAMPLE_ROUNDS
from ..methods.registry import METHODS, plan as run_planner
from ..problem.errors import InputError
from ..problem.instance import Instance
from ..simulation.simulator import simulate

# option -> (its least value, whether that value is allowed, its unit)
BOUNDS = {"samples": (1, True, ""), "time_limit": (0, False, ""), "polish": (0, True, " seconds"),
          "resplit": (0, True, " seconds"), "pairs": (0, True, " seconds"), "windows": (0, True, " seconds"),
          "resample": (0, True, " rounds")}


def register(sub):
    p = sub.add_parser("plan", help="plan an instance with a chosen method")
    p.add_argument("instance")
    p.add_argument("--method", default="drl", choices=list(METHODS))
    p.add_argument("--samples", type=int, default=None, help="DRL: sampled routes to keep the best of")
    p.add_argument("--augment", action="store_true", help="DRL: x8 coordinate symmetry augmentation")
    p.add_argument("--model", default=None, help="DRL: model weights (default: the shipped model)")
    p.add_argument("--time-limit", type=float, default=None,
                   help="seconds the planner may take: drl and construct-search spend them on their stages "
                        f"(default: {DEFAULT_BUDGET_PER_TASK_S:g} s per open task point, at least "
                        f"{DEFAULT_BUDGET_MIN_S:g} s); the heuristics stop by then")
    stages = (("--polish", "seconds of the local search on the best plan"),
              ("--pairs", "seconds of the pair search (each UAV with one UGV; teams of as many UAVs as UGVs)"),
              ("--resplit", "seconds of the order-and-split search (one UAV with one UGV)"))
    for flag, text in stages:
        p.add_argument(flag, type=float, default=None,
                       help=f"experiments, drl and construct-search: {text} instead of its share of the time "
                            "limit (0: off)")
    p.add_argument("--windows", type=float, default=None,
                   help="experiments, drl and construct-search: seconds of exact windows (windows of the plan "
                        "re-solved by the exact search; off by default: measured, they did not pay)")
    p.add_argument("--resample", type=int, default=None,
                   help="experiments, drl: rounds of re-sampling from prefixes of the best sample (default: "
                        f"{RESAMPLE_ROUNDS} on missions planned from their start, within its share of the time; "
                        "0: off)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--output", default=None, help="plan file (coroute.plan/1)")
    p.add_argument("--png", default=None, help="also draw the routes")
    p.set_defaults(func=run)


def run(args) -> int:
    options = {"seed": args.seed, **({"augment": True} if args.augment else {})}
    for key in ("model", *BOUNDS):
        value = getattr(args, key)
        if value is None:
            continue
        least, allowed, unit = BOUNDS.get(key, (None, True, ""))
        if least is not None and not (value >= least if allowed else value > least):
            raise InputError("--" + key.replace("_", "-"), f"must be {'>=' if allowed else '>'} {least}{unit}, "
                                                          f"got {value}")
        options[key] = value
    inst = Instance.load(args.instance)
    plan = run_planner(inst, args.method, **options)
    result = simulate(inst, plan)
    if not result.feasible:  # a planner bug: never hand it out as a result
        raise RuntimeError(f"{args.method} returned an infeasible plan: {result.violations[0]}")
    note = f" (fallback: {plan.planner['fallback']})" if plan.planner.get("fallback") else ""
    print(f"{inst.name}: {args.method} mission time {result.mission_time_s / 60:.2f} min "
          f"in {plan.planner.get('seconds', float('nan')):.2f} s{note}")
    bound = plan.planner.get("lower_bound_s")
    if bound is not None and not plan.planner.get("optimal"):  # lower-bound: the bound beside its plan
        print(f"{inst.name}: no plan ends before {bound / 60:.2f} min ({plan.planner.get('bound', '')})")
    if args.output:
        plan.timings = {k: [t.as_dict() for t in v] for k, v in result.timelines.items()}
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        plan.save(args.output)
        print(f"wrote {args.output}")
    if args.png:
        from ..viz.routes_plot import save_routes_png

        save_routes_png(inst, plan, result, args.png)
        print(f"wrote {args.png}")
    return 0
