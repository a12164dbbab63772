"""Referee for the one search core: every search gives the same plan as the tree before, no slower.

Two trees (the commit before the change, e.g. `git worktree add /tmp/search_old <commit>`, and this
one) each get a worker process (the tree on PYTHONPATH). The same requests go to both, the order
alternating per instance (A B, then B A), so both see the same machine load. Every method is
deterministic: seeded, iteration-bounded (rounds, patience or a local optimum), and given a
deadline no run reaches (DEADLINE_S); OR-Tools' searches inside the bilevel heuristic stop at their
first local optimum (greedy descent). Each plan is hashed (its step lists) and timed (the start
plan a search improves is built outside the clock).

Methods, on the configurations of CONFIGS they apply to:
- greedy-construct: the constructive planner;
- polish / polish-r2: polish from greedy-construct's plan, one descent (rounds=0) / two
  perturbation rounds (rounds=2);
- polish-drl: polish (rounds=0) from the learned planner's plan (1024 samples, no polish, no
  re-sampling, no pair or order-and-split search: bench/drl_fingerprint.py's plans);
- improve: the group search (improve_groups, 2 rounds) on greedy-construct's plan (one UGV);
- split: the order-and-split search (resplit, patience 30) from greedy-construct's plan (1-1);
- pair: the pair search (pair_plan, patience (5, 1)) from greedy-construct's plan (n-n);
- bilevel: bilevel-ts made deterministic (greedy descent, a 60 s limit no stage reaches, the
  group search limited to 2 perturbation rounds).
With --fingerprint, bench/drl_fingerprint.py also runs in each tree and the two outputs are compared.

Usage (repository root, the venv's python):
  python bench/search_core_equivalence.py --before /tmp/search_old --after . --count 4 \
      --out bench/results/search_core
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

# name, (aerial, ground, uavs, ugvs), battery reserve
CONFIGS = (("U45G15 2-1", (45, 15, 2, 1), 0.0), ("U15G5 1-1", (15, 5, 1, 1), 0.0),
           ("U15G5 2-2", (15, 5, 2, 2), 0.0), ("U45G15 4-2", (45, 15, 4, 2), 0.0),
           ("U30G10 2-1 r10", (30, 10, 2, 1), 0.1))
SEED0 = 10000
DEADLINE_S = 600.0
METHODS = ("greedy-construct", "polish", "polish-r2", "polish-drl", "improve", "split", "pair", "bilevel")


def applies(method: str, team: tuple) -> bool:
    uavs, ugvs = team[2], team[3]
    if method == "improve":
        return ugvs == 1
    if method == "split":
        return uavs == 1 and ugvs == 1
    if method == "pair":
        return uavs >= 2 and uavs == ugvs
    return True


@contextlib.contextmanager
def deterministic_bilevel():
    """OR-Tools' routing searches stop at their first local optimum (greedy descent) and the group
    search after 2 perturbation rounds, so with a long time limit nothing depends on the clock."""
    from ortools.constraint_solver import routing_enums_pb2

    import coroute_ros.heuristics.bilevel as bl
    import coroute_ros.heuristics.evrptw as ev
    import coroute_ros.heuristics.improve as im
    import coroute_ros.heuristics.tsp as tsp

    descent = routing_enums_pb2.LocalSearchMetaheuristic.GREEDY_DESCENT
    check, groups = tsp._metaheuristic, im.improve_groups

    def metaheuristic(name):
        check(name)
        return descent

    def improve_groups(*args, rounds=None, **kw):
        return groups(*args, rounds=2 if rounds is None else rounds, **kw)

    saved = [(m, "_metaheuristic", metaheuristic) for m in (tsp, ev, bl) if hasattr(m, "_metaheuristic")]
    saved += [(m, "improve_groups", improve_groups) for m in (bl, im) if hasattr(m, "improve_groups")]
    old = [(m, n, getattr(m, n)) for m, n, _ in saved]
    for m, n, f in saved:
        setattr(m, n, f)
    try:
        yield
    finally:
        for m, n, f in old:
            setattr(m, n, f)


def instance(cfg: int, k: int):
    import dataclasses

    from coroute_ros.problem.generator import generate
    from coroute_ros.problem.params import VehicleParams

    _, (a, g, u, v), reserve = CONFIGS[cfg]
    return generate(a, g, u, v, seed=SEED0 + k, params=dataclasses.replace(VehicleParams(), battery_reserve=reserve))


def run_method(inst, method: str, k: int):
    """(plan, seconds) of one method; the start plan of a search is built outside the clock."""
    import numpy as np

    from coroute_ros.heuristics.plan_forms import groups_of, read_plan, write_plan
    try:
        from coroute_ros.methods.registry import plan as plan_method
    except ImportError:  # a tree from before the registry left planners/
        from coroute_ros.planners.registry import plan as plan_method

    deadline = lambda: time.perf_counter() + DEADLINE_S  # noqa: E731 (a deadline no run reaches)
    base = plan_method(inst, "greedy-construct")
    if method == "polish-drl":
        base = plan_method(inst, "drl", samples=1024, polish=0, resample=0, pairs=0, resplit=0, seed=k)
    t = time.perf_counter()
    if method == "greedy-construct":
        p = plan_method(inst, method)
    elif method.startswith("polish"):
        from coroute_ros.heuristics.polish import polish

        p = polish(inst, base, deadline(), seed=k, rounds=2 if method == "polish-r2" else 0) or base
    elif method == "improve":
        from coroute_ros.heuristics.improve import improve_groups

        form = read_plan(inst, base)
        out = improve_groups(inst, form, groups_of(form.sorties), deadline(), np.random.default_rng(k), rounds=2)
        p = write_plan(inst, out, {})
    elif method == "split":
        from coroute_ros.heuristics.split import resplit

        p = resplit(inst, base, deadline(), seed=k, patience=30) or base
    elif method == "pair":
        from coroute_ros.heuristics.pair_split import pair_plan

        p = pair_plan(inst, base, deadline(), seed=k, patience=(5, 1)) or base
    elif method == "bilevel":
        with deterministic_bilevel():
            p = plan_method(inst, "bilevel-ts", time_limit=60.0, seed=k)
    else:
        raise ValueError(method)
    return p, time.perf_counter() - t


def serve() -> None:
    """Worker: one JSON request per stdin line {"cfg", "k", "method"}, one JSON answer per line."""
    import torch

    torch.set_num_threads(1)
    from coroute_ros.learning.planner import load_model
    from coroute_ros.simulation.simulator import simulate

    load_model()
    print("ready", flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        inst = instance(req["cfg"], req["k"])
        plan, seconds = run_method(inst, req["method"], req["k"])
        d = plan.to_dict()
        steps = json.dumps([d["uavs"], d["ugvs"]], sort_keys=True)
        print(json.dumps({"mission_time_s": simulate(inst, plan).mission_time_s, "seconds": seconds,
                          "sha": hashlib.sha1(steps.encode()).hexdigest()[:16],
                          "fallback": plan.planner.get("fallback")}), flush=True)


def fingerprints(tree: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "COROUTE_TORCH_THREADS": "1"}
    out = subprocess.run([sys.executable, str(Path(__file__).resolve().parent / "drl_fingerprint.py")], env=env,
                         cwd=tree, capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def run(before: Path, after: Path, count: int, reps: int, out: Path, methods, fingerprint: bool) -> bool:
    workers = {}
    for side, tree in (("A", before), ("B", after)):
        env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "COROUTE_TORCH_THREADS": "1"}
        w = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "serve"], env=env, cwd=tree,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert w.stdout.readline().strip() == "ready"
        workers[side] = w
    got = {}  # (side, method, cfg, k) -> [answer per rep]
    for rep in range(reps):
        for c, (name, team, _) in enumerate(CONFIGS):
            for k in range(count):
                for m in methods:
                    if not applies(m, team):
                        continue
                    for side in (("A", "B") if (rep + k) % 2 == 0 else ("B", "A")):
                        w = workers[side]
                        w.stdin.write(json.dumps({"cfg": c, "k": k, "method": m}) + "\n")
                        w.stdin.flush()
                        got.setdefault((side, m, c, k), []).append(json.loads(w.stdout.readline()))
                    a, b = got["A", m, c, k][-1], got["B", m, c, k][-1]
                    minutes = f"{a['mission_time_s'] / 60:.2f}/{b['mission_time_s'] / 60:.2f} min"
                    print(f"rep {rep} {name} k={k} {m}: {minutes} {a['seconds']:.3f}/{b['seconds']:.3f} s "
                          f"{'same' if a['sha'] == b['sha'] else 'DIFFERENT'}", flush=True)
    for w in workers.values():
        w.stdin.close()
        w.wait()
    ok = True
    lines = ["| config | method | identical plans | mean mission before (min) | mean mission after (min) "
             "| total s before | total s after | time ratio after/before |", "|---|---|---|---|---|---|---|---|"]
    for c, (name, team, _) in enumerate(CONFIGS):
        for m in methods:
            if not applies(m, team):
                continue
            ans = {s: [x for k in range(count) for x in got[s, m, c, k]] for s in ("A", "B")}
            same = sum(a["sha"] == b["sha"] for a, b in zip(ans["A"], ans["B"]))
            mean = {s: statistics.mean(r["mission_time_s"] for r in ans[s]) / 60 for s in ans}
            tot = {s: sum(r["seconds"] for r in ans[s]) / reps for s in ans}
            ok &= same == len(ans["A"])
            lines.append(f"| {name} | {m} | {'yes' if same == len(ans['A']) else 'no'} ({same}/{len(ans['A'])}) "
                         f"| {mean['A']:.3f} | {mean['B']:.3f} | {tot['A']:.2f} | {tot['B']:.2f} "
                         f"| {tot['B'] / max(tot['A'], 1e-9):.3f} |")
    grand = {s: sum(r["seconds"] for (side, *_), v in got.items() if side == s for r in v) / reps for s in "AB"}
    fb = sum(1 for v in got.values() for r in v if r["fallback"])
    lines += ["", f"{count} seeds per configuration (seeds {SEED0}..{SEED0 + count - 1}), {reps} repetition(s), "
              f"requests alternating per instance (A = {before}, B = {after}); fallbacks: {fb}; "
              f"all seconds: {grand['A']:.2f} before, {grand['B']:.2f} after ({grand['B'] / grand['A']:.3f}); "
              f"all plans identical: {ok}"]
    if fingerprint:
        fa, fb_ = fingerprints(before), fingerprints(after)
        same = fa == fb_
        ok &= same
        lines.append(f"bench/drl_fingerprint.py: {len(fa)} plans, identical in both trees: {same}")
    text = "\n".join(lines)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(text + "\n")
    with open(out / "runs.jsonl", "w") as f:
        for (side, m, c, k), v in sorted(got.items()):
            for rep, r in enumerate(v):
                f.write(json.dumps({"tree": side, "config": CONFIGS[c][0], "seed": SEED0 + k, "method": m,
                                    "rep": rep, **r}) + "\n")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd")
    sub.add_parser("serve")
    ap.add_argument("--before", type=Path)
    ap.add_argument("--after", type=Path, default=Path("."))
    ap.add_argument("--count", type=int, default=4)
    ap.add_argument("--reps", type=int, default=1)
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--fingerprint", action="store_true")
    ap.add_argument("--out", type=Path, default=Path("bench/results/search_core"))
    a = ap.parse_args()
    if a.cmd == "serve":
        serve()
        return 0
    return 0 if run(a.before, a.after, a.count, a.reps, a.out, a.methods, a.fingerprint) else 1


if __name__ == "__main__":
    sys.exit(main())
