"""The searches after a start plan, as one declared pipeline under one time budget.

A planner gives the pipeline its start (the learned policy's best sample, or greedy-construct's plan)
and a `Clock` that ends when the user's budget does. The stages run in the order of `SEARCHES`;
each, when it starts, takes the share of the time left that its weight has among the stages still
to run that apply to the mission (`Clock.until`). Every stage keeps the best plan it has seen and
stops early once converged (its patience spent), so time a stage does not need passes on to the
stages after it: the budget is an upper bound, and a plan is never worse than its start.

An explicit number of seconds for a stage (`overrides`: the experiments' `--polish`, `--pairs`,
`--resplit`) replaces its share; 0 turns it off. The weights are in planners/defaults.py.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from ..planners.defaults import (EXACT_MAX_AGENTS, EXACT_WEIGHT, PAIRS_WEIGHT, POLISH_PATIENCE_MIN, POLISH_WEIGHT,
                                 RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK, RESPLIT_WEIGHT)
from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.simulator import simulate


class Clock:
    """The budget's end on the perf_counter clock, shared out among the stages as they start."""

    def __init__(self, seconds: float, start: float | None = None):
        self.start = time.perf_counter() if start is None else start
        self.end = self.start + float(seconds)

    def left(self) -> float:
        return max(0.0, self.end - time.perf_counter())

    def until(self, weight: float, later_weights: float) -> float:
        """The deadline of a stage of `weight` starting now, with stages of `later_weights` after it."""
        share = weight / (weight + later_weights) if weight + later_weights > 0 else 1.0
        now = time.perf_counter()
        return now + max(0.0, self.end - now) * share


@dataclass(frozen=True)
class Stage:
    name: str
    weight: float
    applies: Callable  # (inst) -> bool
    run: Callable  # (inst, plan, starts, deadline, seed, info) -> Plan, never worse than `plan`
    optional: bool = False  # runs only when given seconds (`overrides`): measured not to pay by default


def open_tasks(inst: Instance) -> int:
    return len(inst.tasks) - len(inst.start_visited())


def polish_starts(inst: Instance, starts: list, deadline: float, seed: int, info: dict,
                  rounds: int | None = None, patience: int | None = -1) -> Plan:
    """The best of the polished `starts` (each its share of the time to `deadline`; the first start's
    mission time known, the others' simulated here); the first start unpolished if nothing improves
    it. info["polished_from_s"]: the winner's mission time before its polish. `patience` -1: the
    pipeline's (max(POLISH_PATIENCE_MIN, open tasks) perturbations without a better plan)."""
    from .polish import polish

    if patience == -1:
        patience = max(POLISH_PATIENCE_MIN, open_tasks(inst))
    best = starts[0]
    for k, start in enumerate(starts):
        now = time.perf_counter()
        if k > 0:
            if now >= deadline:
                break  # the time is spent: the first start's polish stands
            start.mission_time_s = simulate(inst, start).mission_time_s
        end = now + max(0.0, deadline - now) / (len(starts) - k)
        better = polish(inst, start, end, seed, rounds=rounds, patience=patience)
        out = better or start
        if k == 0 or out.mission_time_s < best.mission_time_s - 1e-6:
            best = out
            info.pop("polished_from_s", None)
            if better is not None:
                info["polished_from_s"] = round(start.mission_time_s, 1)
    return best


def _polish(inst, plan, starts, deadline, seed, info):
    return polish_starts(inst, [plan] + list(starts), deadline, seed, info)


def _pairs(inst, plan, starts, deadline, seed, info):
    """Each UAV with one UGV (heuristics/pair_split.py) for most of the stage, its plan polished in the rest;
    kept where shorter."""
    from .pair_split import pair_plan

    now = time.perf_counter()
    found = pair_plan(inst, plan, now + 0.6 * max(0.0, deadline - now), seed,
                      patience=(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK))
    if found is None:
        return plan
    found = polish_starts(inst, [found], deadline, seed, {})
    if found.mission_time_s >= plan.mission_time_s - 1e-6:
        return plan
    info["pairs_from_s"] = round(plan.mission_time_s, 1)
    return found


def _resplit(inst, plan, starts, deadline, seed, info):
    from .split import resplit

    patience = max(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK * open_tasks(inst))
    return _kept(plan, resplit(inst, plan, deadline, seed, patience=patience), info, "resplit")


def _kept(plan, better, info, stage: str):
    """`better` in place of `plan` (None: nothing shorter), the time it started from in info[stage_from_s]."""
    if better is None:
        return plan
    info[f"{stage}_from_s"] = round(plan.mission_time_s, 1)
    better.planner = dict(plan.planner)
    return better


def _exact(inst, plan, starts, deadline, seed, info):
    """The proven optimum (exact/planner.py) in the stage's time, with the plan so far as its bound:
    info["optimal"] once proven (the stages after it have nothing to find)."""
    from ..exact.planner import optimum_within

    finished, better = optimum_within(inst, plan.mission_time_s, deadline - time.perf_counter())
    if not finished:
        return plan
    info["optimal"] = True
    return _kept(plan, better, info, "exact")


def _exact_applies(inst):
    from ..exact.planner import proves
    return proves(inst) and len(inst.team.uavs) + len(inst.team.ugvs) <= EXACT_MAX_AGENTS


def _windows(inst, plan, starts, deadline, seed, info):
    """Windows of the plan re-solved exactly (heuristics/exact_windows.py), kept where shorter."""
    from .exact_windows import improve

    return _kept(plan, improve(inst, plan, deadline, info), info, "windows")


def _windows_apply(inst):
    from .exact_windows import applies
    return applies(inst) and not _exact_applies(inst)


def _pairs_applies(inst):
    from .pair_split import applies
    return applies(inst)


def _resplit_applies(inst):
    from .split import applies
    return applies(inst)


SEARCHES = (
    Stage("polish", POLISH_WEIGHT, lambda inst: True, _polish),
    Stage("exact", EXACT_WEIGHT, _exact_applies, _exact),
    Stage("windows", 0.0, _windows_apply, _windows, optional=True),
    Stage("pairs", PAIRS_WEIGHT, _pairs_applies, _pairs),
    Stage("resplit", RESPLIT_WEIGHT, _resplit_applies, _resplit),
)


def stage_weights(inst: Instance, stages=None, overrides: dict | None = None) -> float:
    """The summed weight of the `stages` (SEARCHES) that will take a share of the time on `inst`."""
    overrides = overrides or {}
    return sum(s.weight for s in (SEARCHES if stages is None else stages)
               if overrides.get(s.name) is None and not s.optional and s.applies(inst))


def run_searches(inst: Instance, plan: Plan, clock: Clock, seed: int = 0, info: dict | None = None,
                 starts: list = (), overrides: dict | None = None, stages=None) -> Plan:
    """`plan` (feasible, its mission time set) through the `stages` (SEARCHES) that apply, each to its
    deadline on `clock`; `starts`: more plans the first stage polishes too. info["stages"]: seconds per
    stage run."""
    info = {} if info is None else info
    overrides = overrides or {}
    active = [s for s in (SEARCHES if stages is None else stages)
              if s.applies(inst) and overrides.get(s.name) != 0 and (not s.optional or overrides.get(s.name))]
    spent = info.setdefault("stages", {})
    for k, stage in enumerate(active):
        if clock.left() <= 0 or info.get("optimal"):
            break
        seconds = overrides.get(stage.name)
        if seconds is None:
            deadline = clock.until(stage.weight, stage_weights(inst, active[k + 1:], overrides))
        else:
            deadline = min(time.perf_counter() + float(seconds), clock.end)
        t = time.perf_counter()
        plan = stage.run(inst, plan, starts if k == 0 else (), deadline, seed, info)
        spent[stage.name] = round(time.perf_counter() - t, 3)
    return plan


def propose_construct_search(inst: Instance, time_limit: float | None = None, seed: int = 0,
                             polish: float | None = None, pairs: float | None = None, resplit: float | None = None,
                             windows: float | None = None, planner: dict | None = None, **_) -> Plan:
    """The pipeline's searches from greedy-construct's plan, with no policy: what the searches earn on
    their own, in `time_limit` seconds (None: the default budget for the mission's size)."""
    from ..planners.defaults import default_budget_s
    from ..planners.greedy_construct import plan_greedy_construct

    clock = Clock(default_budget_s(open_tasks(inst)) if time_limit is None else float(time_limit))
    info = {} if planner is None else planner
    info.update({"method": "construct-search", "budget_s": round(clock.end - clock.start, 3)})
    start = plan_greedy_construct(inst)
    plan = run_searches(inst, start, clock, seed, info, overrides={"polish": polish, "pairs": pairs,
                                                                   "resplit": resplit, "windows": windows})
    info["seconds_by_stage"] = info.pop("stages", {})
    plan.planner = info
    return plan
