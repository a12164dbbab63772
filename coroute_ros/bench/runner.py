"""Run methods over a suite's seeded instances; every plan is judged by simulate().

One CSV row per (config, instance, method). A plan that simulate() rejects, or a planner that
raises, is a failure row (status 'infeasible' or 'error'), never dropped. Rows are appended as they
finish, so an interrupted run resumes: rows already in the CSV are skipped. Each row names its run
(`run`), and OUT/runs.jsonl says where and how that run ran (bench/machine.py).
"""
from __future__ import annotations

import csv
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from ..problem.errors import InputError
from .suites import SEED_BASE, Config

CSV_NAME = "results.csv"
FIELDS = ["config", "group", "team", "instance", "seed", "instance_name", "method", "status",
          "mission_time_min", "seconds", "fallback", "message", "bound_min", "run"]
OK, INFEASIBLE, ERROR = "ok", "infeasible", "error"
UNAVAILABLE = "unavailable"  # the method refused its setup (InputError, e.g. no trained model): not a row


@dataclass(frozen=True)
class MethodSpec:
    label: str  # as written on the command line, e.g. "drl:samples=1024"
    method: str  # registry name
    options: dict = field(default_factory=dict)

    def __hash__(self):
        return hash(self.label)


def _value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    return text


def parse_methods(text: str, time_limit: float | None = None) -> list:
    """'greedy-construct,bilevel-gls:time_limit=5,drl:samples=1024' -> MethodSpecs.

    Unknown method names are an InputError (a typo should not start an hour-long run)."""
    from ..methods import registry

    specs = []
    for item in [s.strip() for s in (text or "").split(",") if s.strip()]:
        name, *opts = item.split(":")
        if name not in registry.METHODS:
            raise InputError("--methods", f"unknown method {name!r}; choose from {', '.join(registry.METHODS)}")
        options = {}
        if time_limit is not None:
            options["time_limit"] = time_limit
        for o in opts:
            if "=" not in o:
                raise InputError("--methods", f"option {o!r} of {name!r} must be key=value")
            k, v = o.split("=", 1)
            options[k.strip().replace("-", "_")] = _value(v.strip())
        specs.append(MethodSpec(item, name, options))
    if not specs:
        raise InputError("--methods", "no method given")
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise InputError("--methods", "a method is listed twice")
    return specs


def availability(specs) -> dict:
    """label -> None if the planner imports, else a one-line reason."""
    from ..methods import registry

    out = {}
    for s in specs:
        try:
            registry.get_planner(s.method)
            out[s.label] = None
        except InputError as e:
            out[s.label] = e.reason
        except Exception as e:  # noqa: BLE001 -- a broken optional module is 'unavailable', not a crash
            out[s.label] = f"{type(e).__name__}: {e}".splitlines()[0]
    return out


def run_one(config: Config, k: int, spec: MethodSpec, seed_base: int = SEED_BASE) -> dict:
    """Plan one instance with one method and judge it; never raises."""
    from ..methods import registry
    from ..simulation.simulator import simulate

    row = {"config": config.name, "group": config.group, "team": config.team, "instance": k,
           "seed": seed_base + k, "method": spec.label, "instance_name": "", "status": ERROR,
           "mission_time_min": "", "seconds": "", "fallback": "", "message": "", "bound_min": ""}
    try:
        inst = config.instance(k, seed_base)
        row["instance_name"] = inst.name
        t0 = time.perf_counter()
        # the bare proposal: the benchmark judges each planner, not the contract's fallback
        plan = registry.get_proposer(spec.method)(inst, **spec.options)
        row["seconds"] = round(time.perf_counter() - t0, 3)
        result = simulate(inst, plan)
        planner = getattr(plan, "planner", None) or {}
        row["fallback"] = str(planner.get("fallback", "") or "")
        if planner.get("lower_bound_s") is not None:  # exact and lower-bound prove one
            row["bound_min"] = round(float(planner["lower_bound_s"]) / 60.0, 4)
        if result.feasible:
            row["status"] = OK
            row["mission_time_min"] = round(result.mission_time_s / 60.0, 4)
        else:
            row["status"] = INFEASIBLE
            row["message"] = f"{len(result.violations)} violation(s): {result.violations[0]}"
    except InputError as e:
        # Instances are generated valid, so an InputError is the method's own setup (missing model,
        # bad option): the method is unavailable, which a rerun should retry rather than skip.
        row["status"] = UNAVAILABLE
        row["message"] = str(e).splitlines()[0][:300]
    except Exception as e:  # noqa: BLE001 -- a crash is a failure row, with its one-line reason
        row["status"] = ERROR
        row["message"] = f"{type(e).__name__}: {e}".splitlines()[0][:300]
    return row


def _run_one_star(args):
    return run_one(*args)


def read_rows(path) -> list:
    path = Path(path)
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def _header(path: Path) -> list | None:
    if not path.exists() or path.stat().st_size == 0:
        return None
    with path.open(newline="") as f:
        return next(csv.reader(f), None)


def run_bench(configs, instances: int, specs, out_dir, jobs: int = 1, seed_base: int = SEED_BASE,
              progress: bool = True, log=None, command: str | None = None) -> dict:
    """Run every (config, instance, method) not yet in OUT/results.csv. Returns counts.

    `command` (the command line) goes into the run's record in OUT/runs.jsonl, with the machine."""
    from . import machine

    log = log or (lambda msg: print(msg, file=sys.stderr))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / CSV_NAME
    done = {(r["config"], int(r["instance"]), r["method"]) for r in read_rows(path)}
    avail = availability(specs)
    for label, why in avail.items():
        if why:
            log(f"coroute bench: method {label} unavailable: {why}")
    usable = [s for s in specs if avail[s.label] is None]
    todo = [(c, k, s, seed_base) for c in configs for k in range(instances) for s in usable
            if (c.name, k, s.label) not in done]
    skipped = sum(1 for c in configs for k in range(instances) for s in usable if (c.name, k, s.label) in done)
    header = _header(path)
    new_file = header is None
    run = machine.start_run(out, command or " ".join(sys.argv), jobs)
    threads = set()
    if todo:
        machine.write_run(out, run)
    counts = {"ran": 0, "skipped": skipped, "failed": 0,
              "unavailable": [label for label, why in avail.items() if why]}
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), desc="bench", unit="run", file=sys.stderr)
    with path.open("a", newline="") as f:
        # a CSV begun before a column was added keeps its own columns
        writer = csv.DictWriter(f, fieldnames=header or FIELDS, extrasaction="ignore")
        if new_file:
            writer.writeheader()

        refused = {}

        def record(row):
            if bar is not None:
                bar.update(1)
            if row["status"] == UNAVAILABLE:
                if row["method"] not in refused:
                    refused[row["method"]] = row["message"]
                    log(f"coroute bench: method {row['method']} unavailable: {row['message']}")
                    counts["unavailable"].append(row["method"])
                return
            row["run"] = run["run"]
            writer.writerow(row)
            f.flush()
            counts["ran"] += 1
            if row["status"] != OK:
                counts["failed"] += 1
            if bar is not None:
                bar.set_postfix_str(f"{row['config']} {row['method']}", refresh=False)

        if jobs <= 1 or len(todo) <= 1:
            for args in todo:
                row = run_one(*args)
                if args[2].method.startswith("drl") and machine.torch_threads():  # the learned planners
                    threads.add(machine.torch_threads())
                record(row)
        else:
            env_threads = os.environ.get("OMP_NUM_THREADS")
            os.environ.setdefault("OMP_NUM_THREADS", "1")
            # each worker's torch threads: learning/planner.py takes at most 2, or COROUTE_TORCH_THREADS
            threads.add(int(os.environ.get("COROUTE_TORCH_THREADS") or min(2, int(os.environ["OMP_NUM_THREADS"]))))
            try:
                with ProcessPoolExecutor(max_workers=jobs) as pool:
                    futures = [pool.submit(_run_one_star, a) for a in todo]
                    for fut in as_completed(futures):
                        record(fut.result())
            finally:
                if env_threads is None:
                    os.environ.pop("OMP_NUM_THREADS", None)
    if bar is not None:
        bar.close()
    if todo:
        if threads:
            run["machine"]["torch_threads"] = max(threads) if len(threads) == 1 else "-".join(map(str, sorted(threads)))
        try:
            run["machine"]["load_avg_end"] = round(os.getloadavg()[0], 2)
        except OSError:
            pass
        run["rows"] = counts["ran"]
        machine.write_run(out, run)
    return counts
