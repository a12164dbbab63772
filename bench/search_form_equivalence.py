"""Behaviour check for the one search plan form: the same plans, no slower.

Two trees (the commit before the change, e.g. `git worktree add /tmp/wt-before f05cbf7`, and this
one) each get a worker process (the tree on PYTHONPATH); the same requests go to both, alternating
per instance (A B, then B A), so both see the same machine load. Per seeded instance
(generate(45, 15, 2, 1) and generate(15, 5, 1, 1), seeds 10000 + k) the methods are:
- greedy-construct;
- polish-greedy: a full polish descent (no deadline, rounds=0: deterministic) from greedy's plan;
- polish-greedy-r2: the same with two perturbation rounds (rounds=2, no deadline: deterministic);
- drl-nopolish: DRL with 1024 samples, no polish (deterministic for a seed);
- polish-drl: a full polish descent (rounds=0, no deadline) from drl-nopolish's plan;
- drl: DRL(1024) with its default polish (one descent cut by a deadline that is a share of the
  sampling time: not deterministic);
- bilevel-det: bilevel-ts made deterministic (OR-Tools' local search set to greedy descent, a 60 s
  limit that no stage reaches, improve.py's search limited to 2 perturbation rounds);
- bilevel-ts: bilevel-ts as shipped, 1 s time limit (not deterministic: its searches stop on time).
Identical step lists are expected of the deterministic methods, mean mission times within 0.3 %
of the others; wall seconds are reported per method (median per instance, and the total).

Usage (repository root, the venv's python):
  python bench/search_form_equivalence.py --before /tmp/wt-before --after . --count 20 --reps 2 \
      --out /tmp/search_form
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CONFIGS = (("U45G15 2-1", 45, 15, 2, 1), ("U15G5 1-1", 15, 5, 1, 1))
SEED0 = 10000
METHODS = ("greedy-construct", "polish-greedy", "polish-greedy-r2", "drl-nopolish", "polish-drl", "drl",
           "bilevel-det", "bilevel-ts")
DETERMINISTIC = ("greedy-construct", "polish-greedy", "polish-greedy-r2", "drl-nopolish", "polish-drl",
                 "bilevel-det")


def deterministic_bilevel():
    """OR-Tools' routing searches stop at their first local optimum (greedy descent) and the group
    search after 2 perturbation rounds: search_core_equivalence.py's (one copy of the patching)."""
    from search_core_equivalence import deterministic_bilevel as patched

    return patched()


def serve() -> None:
    """Worker: one JSON request per stdin line {"cfg", "k", "method"}, one JSON answer per line."""
    import torch

    torch.set_num_threads(1)
    from coroute_ros.heuristics.polish import polish
    from coroute_ros.learning.planner import load_model
    from coroute_ros.methods.registry import plan as plan_method
    from coroute_ros.problem.generator import generate

    load_model()
    print("ready", flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        _, aerial, ground, uavs, ugvs = CONFIGS[req["cfg"]]
        k, method = req["k"], req["method"]
        inst = generate(aerial, ground, uavs, ugvs, seed=SEED0 + k)
        if method.startswith("polish"):  # the base is not timed
            base = (plan_method(inst, "greedy-construct") if "greedy" in method
                    else plan_method(inst, "drl", samples=1024, polish=0, seed=k))
            t = time.perf_counter()
            p = polish(inst, base, time.perf_counter() + 600.0, seed=k,
                       rounds=2 if method.endswith("r2") else 0) or base
        else:
            t = time.perf_counter()
            if method == "greedy-construct":
                p = plan_method(inst, method)
            elif method == "drl-nopolish":
                p = plan_method(inst, "drl", samples=1024, polish=0, seed=k)
            elif method == "drl":
                p = plan_method(inst, "drl", samples=1024, seed=k)
            elif method == "bilevel-det":
                with deterministic_bilevel():
                    p = plan_method(inst, "bilevel-ts", time_limit=60.0, seed=k)
            else:
                p = plan_method(inst, "bilevel-ts", time_limit=1.0, seed=k)
        seconds = time.perf_counter() - t
        d = p.to_dict()
        print(json.dumps({"mission_time_s": p.mission_time_s, "seconds": seconds, "steps": [d["uavs"], d["ugvs"]],
                          "fallback": p.planner.get("fallback")}), flush=True)


def run(before: Path, after: Path, count: int, reps: int, out: Path, methods) -> bool:
    workers = {}
    for side, tree in (("A", before), ("B", after)):
        env = {**os.environ, "PYTHONPATH": str(tree.resolve()), "COROUTE_TORCH_THREADS": "1"}
        w = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "serve"], env=env, cwd=tree,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert w.stdout.readline().strip() == "ready"
        workers[side] = w
    got = {}  # (side, method, cfg, k) -> [answer per rep]
    for rep in range(reps):
        for c in range(len(CONFIGS)):
            for k in range(count):
                for m in methods:
                    order = ("A", "B") if (rep + k) % 2 == 0 else ("B", "A")
                    for side in order:
                        w = workers[side]
                        w.stdin.write(json.dumps({"cfg": c, "k": k, "method": m}) + "\n")
                        w.stdin.flush()
                        got.setdefault((side, m, c, k), []).append(json.loads(w.stdout.readline()))
                print(f"rep {rep} {CONFIGS[c][0]} k={k} " + " ".join(
                    f"{m} {got['A', m, c, k][-1]['mission_time_s'] / 60:.2f}"
                    f"/{got['B', m, c, k][-1]['mission_time_s'] / 60:.2f}"
                    for m in methods), flush=True)
    for w in workers.values():
        w.stdin.close()
        w.wait()
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "per_instance.csv", "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["config", "seed", "method", "rep", "mission_s_before", "mission_s_after", "identical",
                     "seconds_before", "seconds_after"])
        for m in methods:
            for c, cfg in enumerate(CONFIGS):
                for k in range(count):
                    for r, (a, b) in enumerate(zip(got["A", m, c, k], got["B", m, c, k])):
                        wr.writerow([cfg[0], SEED0 + k, m, r, f"{a['mission_time_s']:.3f}",
                                     f"{b['mission_time_s']:.3f}",
                                     int(a["steps"] == b["steps"]), f"{a['seconds']:.4f}", f"{b['seconds']:.4f}"])
    ok = True
    lines = ["| config | method | deterministic (A vs A) | identical plans A/B | mean before (min) | mean after (min) "
             "| diff % | median s before | median s after | total s before | total s after | after/before |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, cfg in enumerate(CONFIGS):
        for m in methods:
            ans = {s: [got[s, m, c, k] for k in range(count)] for s in ("A", "B")}
            det = all(r["steps"] == reps_[0]["steps"] for reps_ in ans["A"] for r in reps_)
            same = sum(all(a["steps"] == b["steps"] for a, b in zip(ra, rb)) for ra, rb in zip(ans["A"], ans["B"]))
            mean = {s: statistics.mean(r["mission_time_s"] for x in ans[s] for r in x) / 60 for s in ans}
            med = {s: statistics.median(statistics.median(r["seconds"] for r in x) for x in ans[s]) for s in ans}
            tot = {s: sum(r["seconds"] for x in ans[s] for r in x) / reps for s in ans}
            diff = 100 * (mean["B"] / mean["A"] - 1)
            within = same == count if m in DETERMINISTIC else abs(diff) <= 0.3
            ok &= within
            lines.append(f"| {cfg[0]} | {m} | {det} | {same}/{count} | {mean['A']:.2f} | {mean['B']:.2f} | {diff:+.3f} "
                         f"| {med['A']:.3f} | {med['B']:.3f} | {tot['A']:.2f} | {tot['B']:.2f} | "
                         f"{tot['B'] / tot['A']:.3f} |")
    fb = sum(1 for (s, m, c, k), v in got.items() for r in v if r["fallback"])
    lines.append("")
    lines.append(f"{count} instances per configuration, {reps} repetition(s), requests alternating per instance "
                 f"(A = {before}, B = {after}); fallbacks: {fb}; all within: {ok}")
    text = "\n".join(lines)
    print(text)
    (out / "summary.md").write_text(text + "\n")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd")
    sub.add_parser("serve")
    ap.add_argument("--before", type=Path)
    ap.add_argument("--after", type=Path, default=Path("."))
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--out", type=Path, default=Path("/tmp/search_form"))
    a = ap.parse_args()
    if a.cmd == "serve":
        serve()
        return 0
    return 0 if run(a.before, a.after, a.count, a.reps, a.out, a.methods) else 1


if __name__ == "__main__":
    sys.exit(main())
