"""`coroute show INSTANCE PLAN -o routes.png`."""
from __future__ import annotations

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.simulator import simulate


def register(sub):
    p = sub.add_parser("show", help="draw a plan's routes as a PNG")
    p.add_argument("instance")
    p.add_argument("plan")
    p.add_argument("-o", "--output", default="routes.png")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..viz.routes_plot import save_routes_png

    inst = Instance.load(args.instance)
    plan = Plan.load(args.plan)
    result = simulate(inst, plan, check_claim=False)
    title = None
    if not result.feasible:
        title = f"{inst.name}: INFEASIBLE ({len(result.violations)} violations)"
    save_routes_png(inst, plan, result, args.output, title)
    print(f"wrote {args.output} ({result.summary()})")
    return 0
