"""The planner contract, written once: planners propose, the simulator judges, and a plan it
refuses (or a planner that fails) is replaced by greedy-construct, once, with the reason recorded
in plan.planner["fallback"]. No planner may return an infeasible plan (docs/PROBLEM.md section 1).

A proposer is any callable returning a Plan; it raises `NoPlan` when it has nothing to propose and
`InputError` for bad options (which pass through: they are the caller's to fix). The registry's
planners (methods/registry.py) and the public entry points plan_drl / plan_bilevel run through
`checked`; `coroute bench` times the bare proposals, to judge each planner on its own.
"""
from __future__ import annotations

import time

from ..problem.errors import InputError
from ..simulation.simulator import simulate
from .defaults import FALLBACK_METHOD


class NoPlan(Exception):
    """A planner found nothing to propose; the message says why."""


def checked(inst, propose, planner: dict | None = None) -> "Plan":  # noqa: F821
    """The plan `propose()` returns if the simulator accepts it (its mission time set to the
    simulated one), else greedy-construct's. `planner`: the info the proposer records as it goes
    (method, options), kept on a fallback plan; the proposal's own plan.planner wins otherwise."""
    t0 = time.perf_counter()
    planner = {} if planner is None else planner
    reason, plan = None, None
    try:
        plan = propose()
        if plan is None:
            reason = "no plan proposed"
    except InputError:
        raise
    except NoPlan as e:
        reason = str(e)
    except Exception as e:  # noqa: BLE001 -- a failing planner must not lose the mission: fall back
        reason = f"{type(e).__name__}: {e}"
    if plan is not None:
        result = simulate(inst, plan)
        if result.feasible:
            plan.mission_time_s = result.mission_time_s
        else:
            reason = f"refused by the simulator: {result.violations[0]}"
            plan = None
    if plan is None:
        plan = fallback_plan(inst)
        plan.planner = {**planner, "fallback": f"{FALLBACK_METHOD} ({reason})"}
    plan.instance = inst.name
    plan.planner["seconds"] = round(time.perf_counter() - t0, 4)
    return plan


def fallback_plan(inst) -> "Plan":  # noqa: F821
    """greedy-construct's plan, checked: it is feasible on every valid instance, never handed out if not."""
    from .greedy_construct import construct

    plan = construct(inst).to_plan({"method": FALLBACK_METHOD})
    result = simulate(inst, plan)
    if not result.feasible:
        raise RuntimeError(f"{FALLBACK_METHOD} fallback is infeasible: {result.violations[0]}")
    plan.mission_time_s = result.mission_time_s
    return plan
