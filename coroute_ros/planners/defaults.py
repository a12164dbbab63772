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
# drl's pipeline (learning/planner.py, heuristics/search_pipeline.py) under one time budget: with no
# --time-limit, DEFAULT_BUDGET_PER_TASK_S per open task, at least DEFAULT_BUDGET_MIN_S (1.5 s at U15G5's
# 20 tasks, 4.5 s at U45G15's 60). Each stage, as it starts, takes the share of the time left that its
# weight has among the stages still to run that apply; one that converges early hands its time on.
DEFAULT_BUDGET_PER_TASK_S = 0.075
DEFAULT_BUDGET_MIN_S = 1.0
# sampling (at most `samples` rollouts): measured, 10 instances each at 1 s / 4 s, weight 2 against 1: U45G15 1-1
# 352.6 / 350.4 min against 359.5 / 350.6; U45G15 2-2 185.2 / 182.1 against 185.2 / 181.7; U15G5 2-1 the same
SAMPLE_WEIGHT = 2.0
RESAMPLE_WEIGHT = 0.5  # re-sampling from prefixes of the best sample (missions planned from their start)
POLISH_WEIGHT = 1.0  # the local search on the best sample (heuristics/polish.py, iterated)
# the exact search with the plan so far as its bound (exact/planner.py), on missions it can prove (at most
# 10 task points) with at most EXACT_MAX_AGENTS vehicles: measured on 10-task missions with drl and 2 s, the
# same 20 missions (seeds 0-19) with the limit at 4 against 3, mean / worst gap to the optimum: 2-2 0.00 % /
# 0.00 % (all proven, 0.59 s mean) against 1.50 % / 10.1 %, on a 4x4 grid 0.00 % / 0.00 % against 1.29 % /
# 9.4 %; 3-1 0.00 % / 0.00 % (19 proven) against 3.35 % / 15.4 %, on the grid 0.00 % against 2.40 % / 21.1 %.
# With 5 vehicles the search is not measured; where it does not finish it takes the time in which more
# rounds from fresh samples would have mended a bad start
EXACT_WEIGHT = 4.0
EXACT_MAX_AGENTS = 4
PAIRS_WEIGHT = 1.0  # the pair search, teams of as many UAVs as UGVs (heuristics/pair_split.py)
RESPLIT_WEIGHT = 1.0  # the order-and-split search, one UAV with one UGV (heuristics/split.py)
# the polish stops after max(this, open tasks) perturbations in a row without a better plan
POLISH_PATIENCE_MIN = 20
# the order-and-split search stops after max(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK x open tasks)
# kicks in a row without a new best (100 at U15G5's 20 tasks; a 6-task mission stops after 30)
RESPLIT_PATIENCE_MIN = 20
RESPLIT_PATIENCE_PER_TASK = 5
# the re-sampling: at most this many rounds, rows per prefix samples / divisor (at least the minimum); not on
# mid-mission replans, whose latency the fleet waits for
RESAMPLE_ROUNDS = 2
RESAMPLE_ROWS_DIVISOR = 8
RESAMPLE_MIN_ROWS = 16
RESAMPLE_EXTRA_STARTS = 1  # the incumbents it replaced (oldest first: the best fresh sample) polished too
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


def default_budget_s(open_tasks: int) -> float:
    """The seconds drl plans a mission of `open_tasks` open task points in when no time limit is given."""
    return max(DEFAULT_BUDGET_MIN_S, DEFAULT_BUDGET_PER_TASK_S * open_tasks)
