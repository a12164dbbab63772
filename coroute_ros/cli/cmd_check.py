"""`coroute check INSTANCE PLAN`: exit 0 feasible, 1 infeasible or mission time off, 2 unreadable."""
from __future__ import annotations

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.simulator import simulate


def register(sub):
    p = sub.add_parser("check", help="recompute a plan with the simulator and list broken rules")
    p.add_argument("instance")
    p.add_argument("plan")
    p.set_defaults(func=run)


def run(args) -> int:
    inst = Instance.load(args.instance)
    plan = Plan.load(args.plan)
    result = simulate(inst, plan)
    if result.mission_time_s == result.mission_time_s:  # not NaN
        print(f"mission time: {result.mission_time_s / 60:.2f} min ({result.mission_time_s:.1f} s)")
    for v in result.violations:
        print(f"violation: {v}")
    print("feasible" if result.feasible else f"infeasible: {len(result.violations)} violation(s)")
    return 0 if result.feasible else 1
