"""Planner methods by name. Each entry is imported lazily so that `coroute check` never pays for
torch or OR-Tools. Every planner takes (instance, **options) and returns a feasible Plan."""
from __future__ import annotations

import importlib

from ..problem.errors import InputError

# method -> (module, function, fixed options)
METHODS = {
    "greedy-construct": ("coroute_ros.planners.greedy_construct", "plan_greedy_construct", {}),
    "drl": ("coroute_ros.learning.planner", "plan_drl", {"decode": "sample"}),
    "drl-greedy": ("coroute_ros.learning.planner", "plan_drl", {"decode": "greedy"}),
    "drl-mf": ("coroute_ros.learning.planner", "plan_drl", {"decode": "sample", "agent_selection": "mf"}),
    "bilevel-gls": ("coroute_ros.heuristics.bilevel", "plan_bilevel", {"metaheuristic": "gls"}),
    "bilevel-ts": ("coroute_ros.heuristics.bilevel", "plan_bilevel", {"metaheuristic": "ts"}),
    "bilevel-sa": ("coroute_ros.heuristics.bilevel", "plan_bilevel", {"metaheuristic": "sa"}),
    "exact": ("coroute_ros.exact.planner", "plan_exact", {}),
    "lower-bound": ("coroute_ros.exact.planner", "plan_lower_bound", {}),
}


def available_methods() -> list:
    return list(METHODS)


def get_planner(method: str):
    if method not in METHODS:
        raise InputError("method", f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    module, func, fixed = METHODS[method]
    try:
        fn = getattr(importlib.import_module(module), func)
    except (ImportError, AttributeError) as e:
        raise InputError("method", f"{method!r} is not available in this build ({e})") from None

    def planner(inst, **options):
        return fn(inst, **{**options, **fixed})

    return planner


def plan(inst, method: str, **options):
    return get_planner(method)(inst, **options)
