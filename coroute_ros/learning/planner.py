"""`plan_drl`: the learned planner behind the registry's drl, drl-greedy and drl-mf methods.

Loads the shipped model (models/coroute_drl.pt, cached per process), decodes greedily or keeps
the best of N samples (optionally x8 symmetry augmentation, optionally by a deadline), then the
local search. `propose_drl` is the proposal (what the registry's drl methods call); `plan_drl`
runs it under the planner contract (planners/contract.py): a plan the simulator refuses is never
returned, greedy-construct's is, with the reason in plan.planner["fallback"].
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import torch

from ..planners.defaults import (PAIR_SEARCH_MAX_TASKS, PAIR_SEARCH_S, POLISH_CAP_SHARE, POLISH_ITERATE_MAX_TASKS,
                                 POLISH_ITERATE_S, POLISH_PATIENCE_MIN, RESAMPLE_EXTRA_STARTS, RESAMPLE_MAX_TASKS,
                                 RESAMPLE_MIN_ROWS, RESAMPLE_ROUNDS, RESAMPLE_ROWS_DIVISOR, RESPLIT_MAX_TASKS,
                                 RESPLIT_MIN_S, RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK, RESPLIT_SHARE,
                                 SAMPLES)
from ..problem.errors import InputError
from ..simulation.plan import Plan

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODEL = "models/coroute_drl.pt"
_MODELS: dict = {}
_LOCK = threading.Lock()
_THREADS_SET = False


def _model_path(model) -> Path:
    if model is None or model == "":
        candidates = [PACKAGE_ROOT / DEFAULT_MODEL]
        try:  # installed ament package: share/coroute_ros/models
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory("coroute_ros")) / "models" / "coroute_drl.pt")
        except Exception:
            pass
        for c in candidates:
            if c.exists():
                return c
        raise InputError("model", f"no shipped model found (looked for {candidates[0]}); train one with "
                         "`coroute train` or pass --model")
    p = Path(model)
    if not p.is_absolute() and not p.exists() and (PACKAGE_ROOT / p).exists():
        p = PACKAGE_ROOT / p
    if not p.exists():
        raise InputError("model", f"no model file {model}")
    return p


def warm_up(model=None, **_options) -> None:
    """Load (and cache) the policy before the first plan needs it (registry.warm_up)."""
    load_model(model)


def load_model(model=None):
    """(policy, path string); a CoroutePolicy passes through. Loaded files are cached per process."""
    from .policy import CoroutePolicy

    if isinstance(model, CoroutePolicy):
        return model, getattr(model, "source", "in-memory")
    path = _model_path(model)
    key = str(path.resolve())
    with _LOCK:
        hit = _MODELS.get(key)
        mtime = path.stat().st_mtime
        if hit is not None and hit[1] == mtime:
            return hit[0], hit[2]
        try:
            payload = torch.load(path, map_location="cpu", weights_only=False)
            policy = CoroutePolicy.from_checkpoint(payload)
        except Exception as e:
            raise InputError("model", f"cannot load model {path}: {e}") from None
        policy.eval()
        try:
            shown = str(path.relative_to(PACKAGE_ROOT))
        except ValueError:
            shown = str(path)
        policy.source = shown
        policy.meta = payload.get("meta", {})
        _MODELS[key] = (policy, mtime, shown)
        return policy, shown


def _set_threads():
    """At most 2 torch threads (never more than the process had), and 1 while the machine is
    oversubscribed: measured here, two OpenMP threads on a loaded 2-core machine made decoding
    10-15x slower than one. COROUTE_TORCH_THREADS overrides."""
    global _THREADS_SET
    if _THREADS_SET is False:
        _THREADS_SET = torch.get_num_threads()  # what the process started with
    if os.environ.get("COROUTE_TORCH_THREADS"):
        want = max(1, int(os.environ["COROUTE_TORCH_THREADS"]))
    else:
        try:
            busy = os.getloadavg()[0] > (os.cpu_count() or 1) - 0.5
        except OSError:
            busy = False
        want = 1 if busy else min(2, _THREADS_SET)
    if torch.get_num_threads() != want:
        torch.set_num_threads(want)


def plan_drl(inst, **options) -> Plan:
    """Plan `inst` with the learned policy under the planner contract (planners/contract.py):
    always a plan the simulator accepts, greedy-construct's (with planner["fallback"]) when the
    policy has none. Options: see `propose_drl`."""
    from ..planners.contract import checked

    info = options.pop("planner", None) or {}
    return checked(inst, lambda: propose_drl(inst, planner=info, **options), info)


def propose_drl(inst, decode: str = "sample", samples: int = SAMPLES, augment: bool = False, model=None,
                time_limit: float | None = None, agent_selection: str = "sortie", seed: int = 0,
                chunk: int | None = None, assignment: str = "auto", polish: float | None = None,
                candidates: int = 0, resplit: float | None = None, resample: int | None = None,
                pairs: float | None = None, planner: dict | None = None, **_) -> Plan:
    """The learned policy's proposal for `inst`: the best sample (or the greedy decoding), then
    the local search; raises NoPlan when no sample is feasible. `planner` (a dict) receives the
    plan's planner info as it is known (kept by the contract on a fallback).

    `assignment` is the environment's UAV-to-UGV rule: "proximity" (the paper), "earliest",
    several joined by "+" (the samples split between them, the best of all kept), or "auto":
    "earliest" with several UGVs, else "proximity" (one UGV: the rules agree). Measured with the
    step-6920 model on the 100 benchmark instances of U45G15 2-2 / 4-2 (models/coroute_drl.md):
    "earliest" alone 185.1 / 140.2 min in 0.75 / 0.79 s,
    "proximity+earliest" 185.3 / 140.0 min in 0.89 / 0.94 s: the same quality, faster, because
    the samples are one chunk instead of two.

    `polish`: seconds of local search (heuristics/polish.py, iterated) on the best sample; None:
    one descent (measured: nearly all of the gain, in 1-10 % of the sampling time), capped at
    POLISH_CAP_SHARE of the sampling time, except on missions of at most POLISH_ITERATE_MAX_TASKS
    open tasks whose team the order-and-split search does not serve: iterated for POLISH_ITERATE_S
    (or that share, if longer); 0: off.

    `resplit`: seconds of the order-and-split search (heuristics/split.py) after the polish, for
    teams of one UAV and one UGV; None: RESPLIT_SHARE of the sampling time, at least RESPLIT_MIN_S,
    on missions of at most RESPLIT_MAX_TASKS open tasks; 0: off.

    `pairs`: seconds of the pair search (heuristics/pair_split.py: each UAV with one UGV) after the
    polish, for teams of as many UAVs as UGVs (at least two) planned from the mission's start; its
    plan is polished as the sample was and kept if shorter; None: PAIR_SEARCH_S on missions of at most
    PAIR_SEARCH_MAX_TASKS open tasks; 0: off.

    `resample`: rounds of re-sampling from prefixes of the best sample (learning/prefix_search.py),
    each of len(FRACTIONS) x samples / RESAMPLE_ROWS_DIVISOR rows; None: RESAMPLE_ROUNDS on missions
    of at most RESAMPLE_MAX_TASKS open tasks planned from their start, not on mid-mission replans
    (`_default_resample`); with one assignment rule, no augmentation; 0: off.

    `candidates` K > 0: each step scores only the K nearest allowed visits (and LANDING_CANDIDATES
    landings) instead of every action (learning/sparse_decoder.py). Off by default: measured on
    U150G50 4-3 and U300G60 8-5 (`git show 5eb694b^:docs/RESULTS.md`, large missions) it was not faster on this
    machine once the polish's share is counted, and its plans were worse."""
    from ..planners.contract import NoPlan
    from .decoding import decode as run_decode
    from .env import CorouteEnv
    from .instance_batch import InstanceBatch

    t0 = time.perf_counter()
    if decode not in ("sample", "greedy"):
        raise InputError("decode", f"must be 'sample' or 'greedy', got {decode!r}")
    if samples is None:
        samples = SAMPLES
    if int(samples) < 1:
        raise InputError("samples", f"must be >= 1, got {samples}")
    if time_limit is not None and not time_limit > 0:
        raise InputError("time_limit", f"must be > 0, got {time_limit}")
    if polish is not None and not polish >= 0:
        raise InputError("polish", f"must be >= 0 seconds, got {polish}")
    if resplit is not None and not (isinstance(resplit, (int, float)) and resplit >= 0):
        raise InputError("resplit", f"must be >= 0 seconds, got {resplit}")
    if pairs is not None and not (isinstance(pairs, (int, float)) and not isinstance(pairs, bool) and pairs >= 0):
        raise InputError("pairs", f"must be >= 0 seconds, got {pairs!r}")
    if resample is not None and not (isinstance(resample, int) and not isinstance(resample, bool) and resample >= 0):
        raise InputError("resample", f"must be a whole number of rounds >= 0, got {resample!r}")
    _set_threads()
    policy, shown = load_model(model)
    if assignment == "auto":
        rules = ["earliest"] if len(inst.team.ugvs) > 1 else ["proximity"]
    else:
        rules = str(assignment).split("+")
    if not all(a in CorouteEnv.ASSIGNMENTS for a in rules):
        raise InputError("assignment", f"must be auto, {' or '.join(CorouteEnv.ASSIGNMENTS)} (or several "
                         f"joined by '+'), got {assignment!r}")
    if agent_selection not in CorouteEnv.AGENT_SELECTIONS:
        raise InputError("agent_selection", f"must be one of {', '.join(CorouteEnv.AGENT_SELECTIONS)}")
    env = [CorouteEnv(agent_selection=agent_selection, assignment=a) for a in rules]
    batch = InstanceBatch.from_instances([inst])
    n = batch.num_nodes
    restrict = _candidates(candidates, n)
    if chunk is None:
        chunk = default_chunk(n, restrict is not None)
    g = torch.Generator().manual_seed(int(seed))
    deadline = None if time_limit is None else t0 + float(time_limit) * 0.9
    planner = {} if planner is None else planner
    planner.clear()
    planner.update({"method": {"sample": "drl", "greedy": "drl-greedy"}[decode] if agent_selection == "sortie"
                    else "drl-mf", "samples": 1 if decode == "greedy" else int(samples), "model": shown})
    try:
        rounds = _default_resample(inst) if resample is None else resample
        rows = max(RESAMPLE_MIN_ROWS, int(samples) // RESAMPLE_ROWS_DIVISOR)
        costs, plans, info = run_decode(policy, env, batch, decode, int(samples), augment, chunk, g, deadline,
                                        candidates=restrict, resample=(rows, rounds) if rounds else None)
    except InputError:
        raise
    except Exception as e:  # the contract falls back, with this reason
        raise NoPlan(f"decoding failed: {type(e).__name__}: {e}") from e
    planner["samples"] = int(info["samples"]) if decode == "sample" else 1
    if info.get("resampled"):
        planner["resampled_rows"] = int(info["resampled"])
    planner["assignment"] = "+".join(rules)
    if restrict is not None:
        planner["candidates"] = list(restrict)
    if info.get("timed_out"):
        planner["time_limited"] = True
    plan = plans[0]
    if plan is None:
        raise NoPlan("no feasible sample")
    limit_at = None if time_limit is None else t0 + float(time_limit)
    polish_with = (0.0, limit_at, None, None)  # (budget, limit, rounds, patience): the pair search's plan's too
    if decode == "sample" and (polish is None or polish > 0):
        now = time.perf_counter()
        default_iterated = polish is None and _iterates_polish(inst)
        floor = POLISH_ITERATE_S if default_iterated else 0.02
        budget = _search_budget(polish, floor, POLISH_CAP_SHARE, t0, now, time_limit)
        rounds = None if polish is not None or default_iterated else 0
        # the default iterated polish stops once converged (tiny missions need a fraction of the time)
        patience = max(POLISH_PATIENCE_MIN, _open_tasks(inst)) if default_iterated else None
        polish_with = (budget, limit_at, rounds, patience)
        # the best fresh sample too, where the re-sampling replaced it: a better start is not always
        # the better plan once polished (measured: U45G15 2-2, `git show 5eb694b^:docs/RESULTS.md`)
        earlier = (info.get("replaced") or [[]])[0]
        starts = [plan] + earlier[:RESAMPLE_EXTRA_STARTS]
        if budget > 0:
            plan = _polish_starts(inst, starts, budget, limit_at, seed, rounds, patience, planner)
    if decode == "sample":
        plan = _pair_search(inst, plan, t0, time_limit, pairs, seed, planner, polish_with)
    if decode == "sample" and (resplit is None or resplit > 0):
        plan = _resplit(inst, plan, t0, time_limit, resplit, seed, planner)
    plan.planner = planner
    plan.instance = inst.name
    return plan


def _pair_search(inst, plan, t0, time_limit, option, seed, planner, polish):
    """The pair search's plan (heuristics/pair_split.py), polished with the sample's `polish`
    settings (budget, limit, rounds, patience), where it applies and is shorter; else `plan`."""
    from ..heuristics.pair_split import applies, pair_plan

    if option == 0 or not applies(inst) or (option is None and _open_tasks(inst) > PAIR_SEARCH_MAX_TASKS):
        return plan
    now = time.perf_counter()
    budget = _search_budget(option, PAIR_SEARCH_S, 0.0, t0, now, time_limit)  # a fixed default, not a share
    if budget <= 0:
        return plan
    # each pair's order-and-split search stops once converged, as drl's own does on one-pair teams
    found = pair_plan(inst, plan, now + budget, seed, patience=(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK))
    if found is None:
        return plan
    polish_s, limit_at, rounds, patience = polish
    if polish_s > 0:
        found = _polish_starts(inst, [found], polish_s, limit_at, seed, rounds, patience, {})
    if found.mission_time_s >= plan.mission_time_s - 1e-6:
        return plan
    planner["pairs_from_s"] = round(plan.mission_time_s, 1)
    return found


def _polish_starts(inst, starts: list, budget: float, limit_at, seed: int, rounds, patience, planner: dict):
    """The best of the polished `starts` (each given `budget` seconds, none past `limit_at`); the
    first start unpolished if nothing improves it. planner["polished_from_s"]: the winner's mission
    time before its polish."""
    from ..heuristics.polish import polish as local_search
    from ..simulation.simulator import simulate

    best = starts[0]
    for k, start in enumerate(starts):
        if k > 0:  # the first one's time is known (the decoder's plan is checked before it is polished)
            start.mission_time_s = simulate(inst, start).mission_time_s
        end = time.perf_counter() + budget if limit_at is None else min(time.perf_counter() + budget, limit_at)
        if k > 0 and end <= time.perf_counter():
            break  # the time limit is spent: the first start's polish stands
        better = local_search(inst, start, end, seed, rounds=rounds, patience=patience)
        out = better or start
        if k == 0 or out.mission_time_s < best.mission_time_s - 1e-6:
            best = out
            planner.pop("polished_from_s", None)
            if better is not None:
                planner["polished_from_s"] = round(start.mission_time_s, 1)
    return best


def default_chunk(nodes: int, restricted: bool = False) -> int:
    """Rows decoded at once for an instance of `nodes` nodes (planner default)."""
    if restricted:
        return 1024  # a step's work no longer grows with N: one chunk saves the per-step overhead
    # bound memory and keep chunks big enough to amortise the per-step overhead; measured: bigger
    # chunks are faster per sample (one chunk of 1024 against 655 + 369 at U150G50 4-3: 3.3 s
    # against 3.7 s; 9.0 against 10.5 s at U300G60 8-5), and a row's tensors are O(N)
    return max(128, min(1024, (1 << 20) // max(1, nodes)))


def _open_tasks(inst) -> int:
    return len(inst.tasks) - len(inst.start_visited())


def _default_resample(inst) -> int:
    """Rounds of prefix re-sampling by default: RESAMPLE_ROUNDS when planning a mission from its start
    with at most RESAMPLE_MAX_TASKS open tasks, else 0. Not for mid-mission replans: the fleet holds
    for them, and with it a U45G15 2-1 replan took 1.05 s median, 1.78 s p95 against 0.53 / 0.96 s
    (bench/replan_latency.py; the target is p95 <= 1 s)."""
    return RESAMPLE_ROUNDS if inst.state is None and _open_tasks(inst) <= RESAMPLE_MAX_TASKS else 0


def _iterates_polish(inst) -> bool:
    """drl's default polish iterates (for POLISH_ITERATE_S) on small missions of teams that the
    order-and-split search does not serve; elsewhere it is one descent."""
    from ..heuristics.split import applies

    return not applies(inst) and _open_tasks(inst) <= POLISH_ITERATE_MAX_TASKS


def _search_budget(option, floor_s: float, share: float, t0: float, now: float, time_limit) -> float:
    """Seconds a search after sampling may run: `option` if given, else `share` of the time spent so
    far (at least `floor_s`); never past the time limit."""
    budget = max(floor_s, share * (now - t0)) if option is None else float(option)
    if time_limit is not None:
        budget = min(budget, max(0.0, t0 + float(time_limit) - now))
    return budget


def _resplit(inst, plan, t0, time_limit, option, seed, planner):
    """The order-and-split search on a 1-UAV-1-UGV plan within its budget (the plan, improved or not)."""
    from ..heuristics.split import applies, resplit

    if not applies(inst):
        return plan
    if option is None and _open_tasks(inst) > RESPLIT_MAX_TASKS:
        return plan
    now = time.perf_counter()
    budget = _search_budget(option, RESPLIT_MIN_S, RESPLIT_SHARE, t0, now, time_limit)
    # the default search stops once converged (RESPLIT_PATIENCE_PER_TASK kicks per open task without a
    # new best); an explicit budget keeps resplit's own patience
    patience = {} if option is not None else \
        {"patience": max(RESPLIT_PATIENCE_MIN, RESPLIT_PATIENCE_PER_TASK * _open_tasks(inst))}
    better = resplit(inst, plan, now + budget, seed, **patience) if budget > 0 else None
    if better is None:
        return plan
    planner["resplit_from_s"] = round(plan.mission_time_s, 1)
    return better


def _candidates(option, nodes: int):
    """(visits, landings) per step for candidate-restricted decoding, or None (dense)."""
    from .sparse_decoder import LANDING_CANDIDATES

    if isinstance(option, bool) or not isinstance(option, int) or option < 0:
        raise InputError("candidates", f"must be a number of visits >= 0 (0: off), got {option!r}")
    return (min(option, nodes), LANDING_CANDIDATES) if option > 0 else None
