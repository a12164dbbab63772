"""Behaviour check for refactors of the timing rules : the same plans, no slower.

Two trees (e.g. a worktree of the commit before the refactor and the current one) each record, on
the same seeded instances, the plans of greedy-construct, drl (1024 samples; with polish=0 and with
the default one-descent polish), a full polish descent (no deadline, rounds=0, from the polish=0 drl
plan: deterministic), and bilevel-ts with a short fixed time limit, with wall times. The trees run
alternately (A B A B ...) in one invocation, so both see the same machine load; then the plans are
compared (identical step lists, or mean mission times within 0.3 % where a method is not
deterministic: the A runs against each other say which are) and the timings (median over rounds).

Usage (from the repository root, the venv's python):
  python bench/kernel_equivalence.py run --before /path/to/old/tree --after . --out /tmp/keq --rounds 2
  python bench/kernel_equivalence.py record --out DIR     # one tree: the tree on PYTHONPATH
  python bench/kernel_equivalence.py compare --before DIR_A [DIR_A2 ...] --after DIR_B [DIR_B2 ...]
  python bench/kernel_equivalence.py interleave --before OLD --after . --method bilevel-ts --configs 2 --reps 2
     (one worker process per tree, requests alternating per instance: for methods that are not
      deterministic, e.g. bilevel-ts under a time limit, whose results follow the machine's load)
  PYTHONPATH=. python bench/kernel_equivalence.py inprocess --before OLD   # CPU of drl and polish,
     both trees in one process (the fairest timing on a shared machine)
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CONFIGS = (("U15G5", 15, 5, 1, 1), ("U15G5", 15, 5, 2, 2), ("U45G15", 45, 15, 2, 1))
SEED0 = 10000
METHODS = ("greedy-construct", "drl-nopolish", "drl", "polish", "bilevel-ts")
TIMED = ("drl-nopolish", "drl", "polish")


def record(out: Path, count: int, bilevel_limit: float) -> None:
    import torch

    torch.set_num_threads(1)
    from coroute_ros.heuristics.polish import polish
    from coroute_ros.methods.registry import plan as plan_method
    from coroute_ros.problem.generator import generate
    from coroute_ros.learning.planner import load_model

    load_model()
    rows = {}
    for label, aerial, ground, uavs, ugvs in CONFIGS:
        for k in range(count):
            inst = generate(aerial, ground, uavs, ugvs, seed=SEED0 + k)
            key = f"{label} {uavs}-{ugvs} s{SEED0 + k}"
            got = {}
            t = time.perf_counter()
            got["greedy-construct"] = (plan_method(inst, "greedy-construct"), time.perf_counter() - t)
            t = time.perf_counter()
            base = plan_method(inst, "drl", samples=1024, polish=0, seed=k)
            got["drl-nopolish"] = (base, time.perf_counter() - t)
            t = time.perf_counter()
            got["drl"] = (plan_method(inst, "drl", samples=1024, seed=k), time.perf_counter() - t)
            t = time.perf_counter()
            polished = polish(inst, base, time.perf_counter() + 600.0, seed=k, rounds=0)
            got["polish"] = (polished or base, time.perf_counter() - t)
            t = time.perf_counter()
            got["bilevel-ts"] = (plan_method(inst, "bilevel-ts", time_limit=bilevel_limit, seed=k),
                                 time.perf_counter() - t)
            rows[key] = {m: {"mission_time_s": p.mission_time_s, "seconds": s,
                             "uavs": p.to_dict()["uavs"], "ugvs": p.to_dict()["ugvs"],
                             "fallback": p.planner.get("fallback")} for m, (p, s) in got.items()}
            print(key, " ".join(f"{m} {r['mission_time_s'] / 60:.2f}" for m, r in rows[key].items()), flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "plans.json").write_text(json.dumps(rows, indent=0))


def serve() -> None:
    """Worker: one JSON request per stdin line {"cfg": i, "k": k, "method": m, "limit": s}, one
    JSON answer per stdout line {"mission_time_s", "seconds", "steps"} (the tree on PYTHONPATH)."""
    import torch

    torch.set_num_threads(1)
    from coroute_ros.heuristics.polish import polish
    from coroute_ros.methods.registry import plan as plan_method
    from coroute_ros.problem.generator import generate
    from coroute_ros.learning.planner import load_model

    load_model()
    print("ready", flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        label, aerial, ground, uavs, ugvs = CONFIGS[req["cfg"]]
        inst = generate(aerial, ground, uavs, ugvs, seed=SEED0 + req["k"])
        method, k = req["method"], req["k"]
        if method == "polish":  # a full descent from the deterministic polish=0 drl plan, timed alone
            base = plan_method(inst, "drl", samples=1024, polish=0, seed=k)
            t, c = time.perf_counter(), time.process_time()
            p = polish(inst, base, time.perf_counter() + 600.0, seed=k, rounds=0) or base
        else:
            if method.startswith("bilevel"):
                opts = {"time_limit": req["limit"], "seed": k}
            elif method == "drl-nopolish":
                method, opts = "drl", {"samples": 1024, "polish": 0, "seed": k}
            elif method == "drl":
                opts = {"samples": 1024, "seed": k}
            else:
                opts = {}
            t, c = time.perf_counter(), time.process_time()
            p = plan_method(inst, method, **opts)
        print(json.dumps({"mission_time_s": p.mission_time_s, "seconds": time.perf_counter() - t,
                          "cpu_s": time.process_time() - c,
                          "steps": [p.to_dict()["uavs"], p.to_dict()["ugvs"]]}), flush=True)


def interleave(before: Path, after: Path, method: str, cfgs: list, count: int, reps: int, limit: float) -> None:
    """The same requests to a worker of each tree, alternating per instance (A B, then B A), so
    both see the same load; prints means and median seconds per configuration."""
    workers = {}
    for side, tree in (("A", before), ("B", after)):
        env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "COROUTE_TORCH_THREADS": "1"}
        w = subprocess.Popen([sys.executable, __file__, "serve"], env=env, cwd=tree, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
        assert w.stdout.readline().strip() == "ready"
        workers[side] = w
    got = {"A": {}, "B": {}}
    for rep in range(reps):
        for c in cfgs:
            for k in range(count):
                order = ("A", "B") if (rep + k) % 2 == 0 else ("B", "A")
                for side in order:
                    w = workers[side]
                    w.stdin.write(json.dumps({"cfg": c, "k": k, "method": method, "limit": limit}) + "\n")
                    w.stdin.flush()
                    got[side].setdefault((c, k), []).append(json.loads(w.stdout.readline()))
    for w in workers.values():
        w.stdin.close()
        w.wait()
    print(f"{method}, {reps} rep(s), interleaved per instance", flush=True)
    for c in cfgs:
        label, _, _, u, g = CONFIGS[c]
        row = []
        for side in ("A", "B"):
            res = [r for k in range(count) for r in got[side][(c, k)]]
            row.append((statistics.mean(r["mission_time_s"] for r in res) / 60,
                        statistics.median(r["seconds"] for r in res), statistics.median(r["cpu_s"] for r in res),
                        sum(r["cpu_s"] for r in res)))
        same = sum(all(a["steps"] == b["steps"] for a, b in zip(got["A"][(c, k)], got["B"][(c, k)]))
                   for k in range(count))
        per_rep = {side: [round(statistics.mean(got[side][(c, k)][r]["mission_time_s"] for k in range(count)) / 60, 2)
                          for r in range(reps)] for side in ("A", "B")}
        print(f"  {label} {u}-{g}: mean A {row[0][0]:.2f} B {row[1][0]:.2f} min "
              f"({100 * (row[1][0] / row[0][0] - 1):+.2f} %), "
              f"median s A {row[0][1]:.3f} B {row[1][1]:.3f}, median cpu s A {row[0][2]:.3f} B {row[1][2]:.3f} "
              f"(total cpu B/A {row[1][3] / row[0][3]:.3f}), identical {same}/{count}; per repetition A {per_rep['A']} "
              f"B {per_rep['B']}")


def inprocess(before: Path, count: int, reps: int) -> None:
    """CPU time of the same calls in ONE process holding both trees (the old package copied under
    the name coroute_base), alternating per call: separate processes on a shared machine showed a
    steady 5-10 % difference between two copies of the same code (core placement), this does not.
    Times drl (1024 samples, polish=0 and the default polish) and a full polish descent."""
    import shutil
    import tempfile

    import torch

    torch.set_num_threads(1)
    os.environ["COROUTE_TORCH_THREADS"] = "1"
    tmp = Path(tempfile.mkdtemp())
    shutil.copytree(before / "coroute_ros", tmp / "coroute_base")
    sys.path.insert(0, str(tmp))
    import coroute_base.heuristics.polish as old_polish_mod
    import coroute_base.learning.planner as old_planner
    import coroute_base.problem.generator as old_gen
    import coroute_base.simulation.plan as old_plan_mod
    from coroute_ros.heuristics.polish import polish as new_polish
    from coroute_ros.learning.planner import load_model
    from coroute_ros.methods.registry import plan as new_plan
    from coroute_ros.problem import generator as new_gen

    model = str(Path(__file__).resolve().parents[1] / "models" / "coroute_drl.pt")
    load_model(model)
    old_planner.load_model(model)
    calls = {
        "drl polish=0": (lambda inst, k: old_planner.plan_drl(inst, samples=1024, polish=0, seed=k, model=model),
                         lambda inst, k: new_plan(inst, "drl", samples=1024, polish=0, seed=k, model=model)),
        "drl": (lambda inst, k: old_planner.plan_drl(inst, samples=1024, seed=k, model=model),
                lambda inst, k: new_plan(inst, "drl", samples=1024, seed=k, model=model)),
    }
    print(f"in one process, {count} instances x {reps} repetitions per configuration, CPU seconds")
    for label, aerial, ground, uavs, ugvs in CONFIGS:
        insts = {"old": [old_gen.generate(aerial, ground, uavs, ugvs, seed=SEED0 + k) for k in range(count)],
                 "new": [new_gen.generate(aerial, ground, uavs, ugvs, seed=SEED0 + k) for k in range(count)]}
        bases = [new_plan(i, "drl", samples=1024, polish=0, seed=k, model=model) for k, i in enumerate(insts["new"])]
        fns = dict(calls)
        fns["polish descent"] = (
            lambda inst, k: old_polish_mod.polish(inst, old_plan_mod.Plan.from_dict(bases[k].to_dict()),
                                                  time.perf_counter() + 600, seed=k, rounds=0),
            lambda inst, k: new_polish(inst, bases[k], time.perf_counter() + 600, seed=k, rounds=0))
        for name, (old_fn, new_fn) in fns.items():
            cpu, same = {"old": 0.0, "new": 0.0}, 0
            for rep in range(reps):
                for k in range(count):
                    got = {}
                    order = [("old", old_fn), ("new", new_fn)]
                    if (k + rep) % 2:
                        order.reverse()
                    for side, fn in order:
                        c = time.process_time()
                        p = fn(insts[side][k], k)
                        cpu[side] += time.process_time() - c
                        got[side] = None if p is None else (p.to_dict()["uavs"], p.to_dict()["ugvs"])
                    same += got["old"] == got["new"]
            print(f"  {label} {uavs}-{ugvs} {name:15s} cpu old {cpu['old']:7.3f} new {cpu['new']:7.3f} "
                  f"new/old {cpu['new'] / cpu['old']:.3f}  identical plans {same}/{count * reps}", flush=True)
    shutil.rmtree(tmp, ignore_errors=True)


def _load(d: Path) -> dict:
    return json.loads((Path(d) / "plans.json").read_text())


def compare(befores: list, afters: list) -> bool:
    """Print plan identity and timing per method; True when every method is identical or within 0.3 %."""
    a0 = _load(befores[0])
    runs_a, runs_b = [_load(d) for d in befores], [_load(d) for d in afters]
    ok = True
    print(f"{'method':18s} {'deterministic(A)':>16s} {'identical A/B':>14s} {'mean A min':>11s} {'mean B min':>11s} "
          f"{'diff %':>7s} {'median s A':>10s} {'median s B':>10s}")
    for m in METHODS:
        keys = list(a0)
        det = all(r[k][m]["uavs"] == a0[k][m]["uavs"] and r[k][m]["ugvs"] == a0[k][m]["ugvs"]
                  for r in runs_a[1:] for k in keys)
        same = sum(all(rb[k][m]["uavs"] == ra[k][m]["uavs"] and rb[k][m]["ugvs"] == ra[k][m]["ugvs"]
                       for ra, rb in zip(runs_a, runs_b)) for k in keys)
        mean_a = statistics.mean(r[k][m]["mission_time_s"] for r in runs_a for k in keys) / 60
        mean_b = statistics.mean(r[k][m]["mission_time_s"] for r in runs_b for k in keys) / 60
        diff = 100 * (mean_b - mean_a) / mean_a
        # per instance: the median over rounds, then the median over instances
        med = [statistics.median(statistics.median(r[k][m]["seconds"] for r in runs) for k in keys)
               for runs in (runs_a, runs_b)]
        within = same == len(keys) or abs(diff) <= 0.3
        ok &= within
        print(f"{m:18s} {str(det):>16s} {same:>8d}/{len(keys):<5d} {mean_a:11.2f} {mean_b:11.2f} {diff:7.3f} "
              f"{med[0]:10.3f} {med[1]:10.3f}")
        if m in TIMED:
            tot = [sum(r[k][m]["seconds"] for r in runs for k in keys) / len(runs) for runs in (runs_a, runs_b)]
            print(f"{'':18s} total seconds per round: A {tot[0]:.2f}  B {tot[1]:.2f}  (B/A {tot[1] / tot[0]:.3f})")
    fb = [(k, m) for r in runs_b for k in r for m in METHODS if r[k][m]["fallback"]]
    print("fallbacks after:", len(fb))
    return ok


def main() -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--count", type=int, default=10)
    r.add_argument("--bilevel-limit", type=float, default=1.0)
    c = sub.add_parser("compare")
    c.add_argument("--before", nargs="+", type=Path, required=True)
    c.add_argument("--after", nargs="+", type=Path, required=True)
    u = sub.add_parser("run")
    u.add_argument("--before", type=Path, required=True)
    u.add_argument("--after", type=Path, required=True)
    u.add_argument("--out", type=Path, required=True)
    u.add_argument("--rounds", type=int, default=2)
    u.add_argument("--count", type=int, default=10)
    u.add_argument("--bilevel-limit", type=float, default=1.0)
    sub.add_parser("serve")
    ip = sub.add_parser("inprocess")
    ip.add_argument("--before", type=Path, required=True)
    ip.add_argument("--count", type=int, default=8)
    ip.add_argument("--reps", type=int, default=2)
    i = sub.add_parser("interleave")
    i.add_argument("--before", type=Path, required=True)
    i.add_argument("--after", type=Path, required=True)
    i.add_argument("--method", nargs="+", default=["bilevel-ts"])
    i.add_argument("--configs", type=int, nargs="+", default=[0, 1, 2], help="indices into CONFIGS")
    i.add_argument("--count", type=int, default=10)
    i.add_argument("--reps", type=int, default=1)
    i.add_argument("--bilevel-limit", type=float, default=1.0)
    a = ap.parse_args()
    if a.cmd == "serve":
        serve()
        return 0
    if a.cmd == "inprocess":
        inprocess(a.before, a.count, a.reps)
        return 0
    if a.cmd == "interleave":
        for method in a.method:
            interleave(a.before, a.after, method, a.configs, a.count, a.reps, a.bilevel_limit)
        return 0
    if a.cmd == "record":
        record(a.out, a.count, a.bilevel_limit)
        return 0
    if a.cmd == "compare":
        return 0 if compare(a.before, a.after) else 1
    dirs = {"A": [], "B": []}
    for i in range(a.rounds):
        for side, tree in (("A", a.before), ("B", a.after)):
            out = a.out / f"{side}{i}"
            env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "COROUTE_TORCH_THREADS": "1"}
            print(f"== round {i} tree {side} ({tree})", flush=True)
            subprocess.run([sys.executable, __file__, "record", "--out", str(out), "--count", str(a.count),
                            "--bilevel-limit", str(a.bilevel_limit)], env=env, cwd=tree, check=True)
            dirs[side].append(out)
    return 0 if compare(dirs["A"], dirs["B"]) else 1


if __name__ == "__main__":
    sys.exit(main())
