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

from ..planners.defaults import (RESAMPLE_EXTRA_STARTS, RESAMPLE_MIN_ROWS, RESAMPLE_ROUNDS, RESAMPLE_ROWS_DIVISOR,
                                 RESAMPLE_WEIGHT, SAMPLE_WEIGHT, SAMPLES, default_budget_s)
from ..problem.errors import InputError
from ..simulation.plan import Plan

PACKAGE_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODEL = "models/coroute_drl.pt"
_MODELS: dict = {}
_LOCK = threading.Lock()
_THREADS_SET = False
# the sampling temperature of the rounds after the first: more varied starts (measured, 10 instances each at 2 s
# / 4 s, 1.6 against 1: 10-task 2-1 missions 111.6 / 111.6 min against 112.5 / 112.3; U15G5 2-1 191.4 / 190.3 against
# 191.4 / 189.5)
RESTART_TEMPERATURE = 1.6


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
                pairs: float | None = None, windows: float | None = None, planner: dict | None = None, **_) -> Plan:
    """The learned policy's proposal for `inst` in `time_limit` seconds (None: the default budget for
    the mission's size, planners/defaults.py `default_budget_s`); raises NoPlan when no sample is feasible.
    `planner` (a dict) receives the plan's planner info as it is known (kept by the contract on a fallback).

    The pipeline: sample (at most `samples` rollouts; or the greedy decoding), re-sample from prefixes
    of the best sample (learning/prefix_search.py; missions planned from their start), then the
    searches (heuristics/search_pipeline.py: polish, pair search, order-and-split). Each stage takes
    its weight's share of the time left as it starts, and stops early once converged. Without a
    `time_limit` the plan is reproducible: all `samples` are drawn and every re-sampling round run,
    and only the searches share the default budget. Given one, the sampling is anytime and a round that
    converged early leaves time: while it holds a round as long as the first, another round from fresh
    samples runs in it, and the best plan is kept (mid-mission replans too). drl-greedy is the paper's greedy
    decoding; given a `time_limit`, the searches spend it.

    For experiments, per stage: `polish`, `pairs`, `resplit`, `windows` seconds (0: off) instead of the stage's
    share; `resample` rounds (0: off; default RESAMPLE_ROUNDS where it applies).

    `assignment` is the environment's UAV-to-UGV rule: "proximity" (the paper), "earliest",
    several joined by "+" (the samples split between them, the best of all kept), or "auto":
    "earliest" with several UGVs, else "proximity" (one UGV: the rules agree). Measured with the
    step-6920 model on the 100 benchmark instances of U45G15 2-2 / 4-2 (models/coroute_drl.md):
    "earliest" alone 185.1 / 140.2 min in 0.75 / 0.79 s,
    "proximity+earliest" 185.3 / 140.0 min in 0.89 / 0.94 s: the same quality, faster, because
    the samples are one chunk instead of two.

    `candidates` K > 0: each step scores only the K nearest allowed visits (and LANDING_CANDIDATES
    landings) instead of every action (learning/sparse_decoder.py). Off by default: measured on
    U150G50 4-3 and U300G60 8-5 (`git show 5eb694b^:docs/RESULTS.md`, large missions) it was not faster on this
    machine once the polish's share is counted, and its plans were worse."""
    from ..heuristics.search_pipeline import Clock, open_tasks, run_searches, stage_weights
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
    for name, value in (("polish", polish), ("resplit", resplit), ("pairs", pairs), ("windows", windows)):
        if value is not None and not (isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 0):
            raise InputError(name, f"must be >= 0 seconds, got {value!r}")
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
    sampling = decode == "sample"
    searching = sampling or time_limit is not None
    total = default_budget_s(open_tasks(inst)) if time_limit is None else float(time_limit)
    anytime = time_limit is not None  # else reproducible: every sample drawn, the searches' shares of the default
    overrides = {"polish": polish, "pairs": pairs, "resplit": resplit, "windows": windows}
    searches = stage_weights(inst, overrides=overrides) if searching else 0.0
    resample_rounds = 0 if not sampling else (_default_resample(inst) if resample is None else resample)
    rows = max(RESAMPLE_MIN_ROWS, int(samples) // RESAMPLE_ROWS_DIVISOR)
    planner = {} if planner is None else planner
    planner.clear()
    planner.update({"method": {"sample": "drl", "greedy": "drl-greedy"}[decode] if agent_selection == "sortie"
                    else "drl-mf", "samples": 1 if decode == "greedy" else int(samples), "model": shown,
                    "budget_s": round(total, 3)})

    def one_round(clock: Clock, info_out: dict, temperature: float = 1.0):
        """(the round's plan or None, the decode's info): sample (and re-sample), then the searches."""
        try:
            deadline = resampling = None
            if anytime and sampling:
                deadline = clock.until(SAMPLE_WEIGHT, (RESAMPLE_WEIGHT if resample_rounds else 0.0) + searches)
            if resample_rounds and anytime:
                resampling = (rows, resample_rounds, lambda: clock.until(RESAMPLE_WEIGHT, searches))
            elif resample_rounds:
                resampling = (rows, resample_rounds)
            _, plans, info = run_decode(policy, env, batch, decode, int(samples), augment, chunk, g, deadline,
                                        candidates=restrict, resample=resampling, temperature=temperature)
        except InputError:
            raise
        except Exception as e:  # the contract falls back, with this reason
            raise NoPlan(f"decoding failed: {type(e).__name__}: {e}") from e
        found = plans[0]
        if found is not None and searching:
            # the best fresh sample too, where the re-sampling replaced it: a better start is not always
            # the better plan once polished (measured: U45G15 2-2, `git show 5eb694b^:docs/RESULTS.md`)
            earlier = (info.get("replaced") or [[]])[0][:RESAMPLE_EXTRA_STARTS]
            found = run_searches(inst, found, clock, seed, info_out, starts=earlier, overrides=overrides)
        return found, info

    plan, info = one_round(Clock(total, start=t0), planner)
    planner["samples"] = int(info["samples"]) if sampling else 1
    if info.get("resampled"):
        planner["resampled_rows"] = int(info["resampled"])
    planner["assignment"] = "+".join(rules)
    if restrict is not None:
        planner["candidates"] = list(restrict)
    if info.get("timed_out"):
        planner["time_limited"] = True
    if plan is None:
        raise NoPlan("no feasible sample")
    planner["seconds_by_stage"] = {"decode": round(info["seconds"], 3), **planner.pop("stages", {})}
    # a round that converged early leaves time: more rounds from fresh samples (the generator goes on)
    # in what is left, the best plan kept, each started only if the time left holds a round as long as the
    # first. Mid-mission replans too: the fleet holds for the replan's budget anyway, and a 128-sample
    # replan that used 0.07 s of its 0.5 s left most of it unused (measured: U15G5 2-1, 40 missions with
    # one replan each, 186.2 min without the rounds, 182.2 with them; bench/disturbances.py)
    took, rounds_run = time.perf_counter() - t0, 1
    while anytime and sampling and not planner.get("optimal") and t0 + total - time.perf_counter() >= took:
        proof: dict = {}
        found, _ = one_round(Clock(t0 + total - time.perf_counter()), proof, RESTART_TEMPERATURE)
        rounds_run += 1
        if found is not None and (found.mission_time_s < plan.mission_time_s - 1e-6 or proof.get("optimal")):
            plan, planner["best_round"] = found, rounds_run
            planner["optimal"] = bool(proof.get("optimal"))
    if rounds_run > 1:
        planner["rounds"] = rounds_run
    plan.planner = planner
    plan.instance = inst.name
    return plan


def default_chunk(nodes: int, restricted: bool = False) -> int:
    """Rows decoded at once for an instance of `nodes` nodes (planner default)."""
    if restricted:
        return 1024  # a step's work no longer grows with N: one chunk saves the per-step overhead
    # bound memory and keep chunks big enough to amortise the per-step overhead; measured: bigger
    # chunks are faster per sample (one chunk of 1024 against 655 + 369 at U150G50 4-3: 3.3 s
    # against 3.7 s; 9.0 against 10.5 s at U300G60 8-5), and a row's tensors are O(N)
    return max(128, min(1024, (1 << 20) // max(1, nodes)))


def _default_resample(inst) -> int:
    """Rounds of prefix re-sampling by default: RESAMPLE_ROUNDS when planning a mission from its start,
    else 0. Not for mid-mission replans: the fleet holds for them, and with it a U45G15 2-1 replan took
    1.05 s median, 1.78 s p95 against 0.53 / 0.96 s (bench/replan_latency.py; the target is p95 <= 1 s)."""
    return RESAMPLE_ROUNDS if inst.state is None else 0


def _candidates(option, nodes: int):
    """(visits, landings) per step for candidate-restricted decoding, or None (dense)."""
    from .sparse_decoder import LANDING_CANDIDATES

    if isinstance(option, bool) or not isinstance(option, int) or option < 0:
        raise InputError("candidates", f"must be a number of visits >= 0 (0: off), got {option!r}")
    return (min(option, nodes), LANDING_CANDIDATES) if option > 0 else None
