"""Planner methods by name. Each entry is imported lazily so that `coroute check` never pays for
torch or OR-Tools. Every entry is a proposer, (instance, planner=info dict, **options) -> Plan;
`get_planner` wraps it in the planner contract (planners/contract.py: simulate, fall back on
greedy-construct once, record why), so every planner it hands out returns a feasible Plan.
`get_proposer` gives the bare proposer (what `coroute bench` judges)."""
from __future__ import annotations

import importlib

from ..planners.contract import checked
from ..problem.errors import InputError

# method -> (module, proposer, fixed options)
METHODS = {
    "greedy-construct": ("coroute_ros.planners.greedy_construct", "plan_greedy_construct", {}),
    "construct-search": ("coroute_ros.heuristics.search_pipeline", "propose_construct_search", {}),
    "drl": ("coroute_ros.learning.planner", "propose_drl", {"decode": "sample"}),
    "drl-greedy": ("coroute_ros.learning.planner", "propose_drl", {"decode": "greedy"}),
    "drl-mf": ("coroute_ros.learning.planner", "propose_drl", {"decode": "sample", "agent_selection": "mf"}),
    "bilevel-gls": ("coroute_ros.heuristics.bilevel", "propose_bilevel", {"metaheuristic": "gls"}),
    "bilevel-ts": ("coroute_ros.heuristics.bilevel", "propose_bilevel", {"metaheuristic": "ts"}),
    "bilevel-sa": ("coroute_ros.heuristics.bilevel", "propose_bilevel", {"metaheuristic": "sa"}),
    "exact": ("coroute_ros.exact.planner", "plan_exact", {}),
    "lower-bound": ("coroute_ros.exact.planner", "plan_lower_bound", {}),
}


def available_methods() -> list:
    return list(METHODS)


def _load(method: str):
    if method not in METHODS:
        raise InputError("method", f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    module, func, fixed = METHODS[method]
    try:
        fn = getattr(importlib.import_module(module), func)
    except (ImportError, AttributeError) as e:
        raise InputError("method", f"{method!r} is not available in this build ({e})") from None
    return fn, fixed


def warm_up(method: str, **options) -> None:
    """Import the method and load what its first plan would (the policy, for drl): a restarted
    planner node does this at once, so its first replan is not slowed by seconds of loading."""
    if method not in METHODS:
        return  # the first plan says why
    mod = importlib.import_module(METHODS[method][0])
    if hasattr(mod, "warm_up"):
        mod.warm_up(**options)


def get_proposer(method: str):
    """The bare proposer: its plan may be infeasible, and it may raise (contract.NoPlan or any error)."""
    fn, fixed = _load(method)

    def proposer(inst, **options):
        return fn(inst, **{**options, **fixed, "planner": {"method": method}})

    return proposer


def get_planner(method: str):
    """The method under the planner contract: always a feasible plan (or an InputError for bad options)."""
    fn, fixed = _load(method)

    def planner(inst, **options):
        info = {"method": method}
        return checked(inst, lambda: fn(inst, **{**options, **fixed, "planner": info}), info)

    return planner


def plan(inst, method: str, **options):
    return get_planner(method)(inst, **options)


def plan_or_fallback(inst, method: str, **options):
    """(plan, method used): `method` under the contract, or, when it cannot even start (unknown or
    unavailable method, bad options), the fallback's plan with planner["fallback"] saying why.
    What a caller that must always have a plan (the planner node) needs, in one call."""
    from ..planners.contract import fallback_plan
    from ..planners.defaults import FALLBACK_METHOD

    try:
        plan = get_planner(method)(inst, **options)
    except (InputError, ImportError, OSError) as e:
        plan = fallback_plan(inst)
        plan.planner["fallback"] = f"{FALLBACK_METHOD} ({method} unavailable: {e})"
        return plan, FALLBACK_METHOD
    return plan, (FALLBACK_METHOD if plan.planner.get("fallback") else method)
