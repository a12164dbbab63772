"""`coroute plan INSTANCE --method M -o PLAN`: any registered planner; the plan is always checked."""
from __future__ import annotations

from pathlib import Path

from ..planners.defaults import (PAIR_SEARCH_MAX_TASKS, PAIR_SEARCH_S, POLISH_ITERATE_MAX_TASKS, POLISH_ITERATE_S,
                                 RESAMPLE_MAX_TASKS, RESAMPLE_ROUNDS, RESPLIT_MAX_TASKS, RESPLIT_MIN_S, RESPLIT_SHARE)
from ..methods.registry import METHODS, plan as run_planner
from ..problem.errors import InputError
from ..problem.instance import Instance
from ..simulation.simulator import simulate


def register(sub):
    p = sub.add_parser("plan", help="plan an instance with a chosen method")
    p.add_argument("instance")
    p.add_argument("--method", default="drl", choices=list(METHODS))
    p.add_argument("--samples", type=int, default=None, help="DRL: sampled routes to keep the best of")
    p.add_argument("--augment", action="store_true", help="DRL: x8 coordinate symmetry augmentation")
    p.add_argument("--model", default=None, help="DRL: model weights (default: the shipped model)")
    p.add_argument("--time-limit", type=float, default=None, help="seconds (anytime DRL, heuristics)")
    p.add_argument("--polish", type=float, default=None,
                   help="DRL: seconds of local search on the best sample (default: one quick descent, or "
                        f"{POLISH_ITERATE_S:g} s iterated on missions of up to {POLISH_ITERATE_MAX_TASKS} open tasks "
                        "that the order-and-split search does not serve; 0: off)")
    p.add_argument("--resplit", type=float, default=None,
                   help="DRL, one UAV with one UGV: seconds of the order-and-split search after the polish "
                        f"(default: {RESPLIT_SHARE:g} of the sampling time, at least {RESPLIT_MIN_S:g} s, up to "
                        f"{RESPLIT_MAX_TASKS} open tasks; 0: off)")
    p.add_argument("--resample", type=int, default=None,
                   help="DRL: rounds of re-sampling from prefixes of the best sample, whose best fresh sample is "
                        f"polished too (default: {RESAMPLE_ROUNDS} on missions of up to {RESAMPLE_MAX_TASKS} open "
                        "tasks planned from their start, none on mid-mission replans; 0: off)")
    p.add_argument("--pairs", type=float, default=None,
                   help="DRL, as many UAVs as UGVs (two or more): seconds of the pair search (each UAV with one UGV) "
                        f"after the polish, its plan polished too (default: {PAIR_SEARCH_S:g} s on missions of up to "
                        f"{PAIR_SEARCH_MAX_TASKS} open tasks planned from their start; 0: off)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--output", default=None, help="plan file (coroute.plan/1)")
    p.add_argument("--png", default=None, help="also draw the routes")
    p.set_defaults(func=run)


def run(args) -> int:
    inst = Instance.load(args.instance)
    options = {"seed": args.seed}
    for key in ("samples", "model", "time_limit", "polish", "resplit", "resample", "pairs"):
        value = getattr(args, key)
        if value is not None:
            options[key] = value
    if args.samples is not None and args.samples < 1:
        raise InputError("--samples", f"must be >= 1, got {args.samples}")
    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError("--time-limit", f"must be > 0, got {args.time_limit}")
    if args.polish is not None and not args.polish >= 0:
        raise InputError("--polish", f"must be >= 0 seconds, got {args.polish}")
    if args.resplit is not None and not args.resplit >= 0:
        raise InputError("--resplit", f"must be >= 0 seconds, got {args.resplit}")
    if args.pairs is not None and not args.pairs >= 0:
        raise InputError("--pairs", f"must be >= 0 seconds, got {args.pairs}")
    if args.resample is not None and args.resample < 0:
        raise InputError("--resample", f"must be >= 0 rounds, got {args.resample}")
    if args.augment:
        options["augment"] = True
    plan = run_planner(inst, args.method, **options)
    result = simulate(inst, plan)
    if not result.feasible:  # a planner bug: never hand it out as a result
        raise RuntimeError(f"{args.method} returned an infeasible plan: {result.violations[0]}")
    note = f" (fallback: {plan.planner['fallback']})" if plan.planner.get("fallback") else ""
    print(f"{inst.name}: {args.method} mission time {result.mission_time_s / 60:.2f} min "
          f"in {plan.planner.get('seconds', float('nan')):.2f} s{note}")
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
