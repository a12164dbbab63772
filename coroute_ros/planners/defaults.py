"""Planner defaults, in one place. The CLI, the planners, the ROS planner node's parameters and
config/planner.yaml read them (test_defaults.py holds the YAML to them); vehicle parameters live in
problem/params.py (`VehicleParams()`), the rules that use them in problem/rules.py."""
from __future__ import annotations

from dataclasses import asdict

from ..problem.params import VehicleParams

DEFAULT_METHOD = "drl"
FALLBACK_METHOD = "greedy-construct"  # what the planner contract falls back on (planners/contract.py)
SAMPLES = 1024  # sampled rollouts of the drl methods
REPLAN_TIME_BUDGET_S = 2.0  # wall seconds a replan may take (the planner node's time_limit)
BILEVEL_TIME_LIMIT_S = 10.0  # the bilevel heuristic's default time limit
POLISH_CAP_SHARE = 0.12  # drl's default polish (one descent) stops at this share of the sampling time
# ... except on missions of at most POLISH_ITERATE_MAX_TASKS open tasks for teams the order-and-split
# search does not serve: there it iterates (perturb, descend) for POLISH_ITERATE_S (measured, U45G15 2-1
# under the seven other vehicle sets: DRL / bilevel-ts 0.946 -> 0.938; U45G15 2-2: 0.3 % shorter)
POLISH_ITERATE_S = 0.5
POLISH_ITERATE_MAX_TASKS = 60
POLISH_PATIENCE_MIN = 20  # ... and stops after max(this, open tasks) perturbations in a row without a better plan
# drl's order-and-split search for 1-UAV-1-UGV teams (heuristics/split.py): by default it runs for this
# share of the sampling time, at least RESPLIT_MIN_S, on missions of at most RESPLIT_MAX_TASKS open tasks
# (measured on the 10-task optimum suite: 0.1 s takes DRL(1024)'s mean gap from 2.95 % to 0.46 %; on
# U15G5 1-1, 20 instances: 1.0 s takes it from 1.02 % to 0.46 % above the best known, 0.1 s -> 1.0 s)
RESPLIT_SHARE = 0.25
RESPLIT_MIN_S = 1.0
RESPLIT_MAX_TASKS = 40
# ... and stops after max(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK x open tasks) kicks in a row without
# a new best (100 at U15G5's 20 tasks, as before; a 6-task mission stops after 30)
RESPLIT_PATIENCE_MIN = 20
RESPLIT_PATIENCE_PER_TASK = 5
# drl's re-sampling from prefixes of the best sample (learning/prefix_search.py): rounds, and rows per
# prefix (samples / divisor, at least the minimum), on missions of at most RESAMPLE_MAX_TASKS open tasks
# planned from their start (not on mid-mission replans, which the fleet holds for: learning/planner.py)
RESAMPLE_ROUNDS = 2
RESAMPLE_ROWS_DIVISOR = 8
RESAMPLE_MIN_ROWS = 16
RESAMPLE_MAX_TASKS = 100
RESAMPLE_EXTRA_STARTS = 1  # the incumbents it replaced (oldest first: the best fresh sample) polished too
# drl's pair search for teams of as many UAVs as UGVs (at least two) from the mission's start
# (heuristics/pair_split.py): seconds, then the polish of its plan; on missions of at most
# PAIR_SEARCH_MAX_TASKS open tasks (measured at U45G15 2-2, `git show 5eb694b^:docs/RESULTS.md`)
PAIR_SEARCH_S = 1.5
PAIR_SEARCH_MAX_TASKS = 60
# the planner node flies a disturbed world (docs/ROS.md, A world that is not the model; measured by
# bench/disturbances.py, docs/RESULTS.md): the least share of the battery every landing keeps (above
# it, the planner keeps what the measured noise needs: mission/measured.py), and the watch's alarms:
# a landing predicted under RESERVE_ALARM of the battery (under the reserve, so a plan that lands
# where it planned to is left alone: at 5 % the gusty world lost UAVs in 6, 9 and 7 of 20 missions
# in three runs, at 2 % in 4, 4 and 2), or MAX_DELAY_S behind the plan
BATTERY_RESERVE = 0.03
RESERVE_ALARM = 0.02
MAX_DELAY_S = 120.0
# plans draw this much more per metre than the model until the fleet's legs have measured the noise
# (then mission/measured.py's NOISE_Z deviations of it): a leg's noise grows with its length
ENERGY_MARGIN = 0.10


def vehicle_defaults() -> dict:
    """name -> default of every vehicle parameter (the recharge model included; not the reserve, which
    is how they are flown: the planner node has its own default)."""
    defaults = asdict(VehicleParams())
    return {k: defaults[k] for k in VehicleParams.ALL_FIELDS}


def node_defaults() -> dict:
    """The planning and vehicle parameters the planner node declares, with their defaults."""
    return {"method": DEFAULT_METHOD, "samples": SAMPLES, "replan_time_budget": REPLAN_TIME_BUDGET_S,
            "battery_reserve": BATTERY_RESERVE, "reserve_alarm": RESERVE_ALARM, "max_delay_s": MAX_DELAY_S,
            "energy_margin": ENERGY_MARGIN,
            **vehicle_defaults()}
