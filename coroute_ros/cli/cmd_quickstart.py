"""`coroute quickstart`: generate a U15G5 instance, plan it with the best planner available, print
the mission time and draw the routes. No ROS needed."""
from __future__ import annotations

from pathlib import Path

from ..methods.registry import get_planner
from ..problem.errors import InputError
from ..problem.generator import generate
from ..simulation.simulator import simulate

# Best first; a method missing from this build (or without its model) is skipped.
PREFERENCE = ["drl", "bilevel-gls", "greedy-construct"]


def register(sub):
    p = sub.add_parser("quickstart", help="plan one U15G5 mission with the best available planner")
    p.add_argument("--uavs", type=int, default=2)
    p.add_argument("--ugvs", type=int, default=1)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--out", default="out/quickstart")
    p.set_defaults(func=run)


def best_available(inst):
    for method in PREFERENCE:
        try:
            planner = get_planner(method)
            return method, planner(inst)
        except (InputError, FileNotFoundError) as e:
            print(f"  ({method} unavailable: {e})")
    raise InputError("method", "no planner available")


def run(args) -> int:
    from ..viz.routes_plot import save_routes_png

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    inst = generate(15, 5, args.uavs, args.ugvs, seed=args.seed)
    inst.save(out / "instance.json")
    method, plan = best_available(inst)
    result = simulate(inst, plan)
    assert result.feasible, result.violations  # planners never return infeasible plans
    plan.save(out / "plan.json")
    save_routes_png(inst, plan, result, out / "routes.png")
    print(f"{inst.name}, team {args.uavs} UAV - {args.ugvs} UGV, planner {method}: "
          f"mission time {result.mission_time_s / 60:.1f} min ({plan.planner.get('seconds', 0):.2f} s to plan)")
    print(f"wrote {out / 'instance.json'}, {out / 'plan.json'}, {out / 'routes.png'}")
    return 0
