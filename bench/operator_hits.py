"""What each search operator earns: per operator, how many of its passes improved the plan and the
seconds its passes took, inside whole planner runs (bench/results/search_core/operators).

Every pass of an operator goes through the search engine's `run` (heuristics/search/engine.py),
which this script wraps to count; the planners themselves run unchanged, at their defaults, on the
table-1 instances of each configuration (problem/generator.py, seeds from 10000). A pass that
improves is one whose operator found a better plan than every operator before it in the descent
had (the descent goes back to the first operator after any improvement), so an operator that never
improves in any configuration and start is one the searches could do without.

Usage: python bench/operator_hits.py [--instances 3] [--methods drl,bilevel-ts,construct-search]
                                     [--configs U15G5-2-1,U45G15-2-2,U45G15-1-1,U45G15-4-2] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import coroute_ros.heuristics.search.engine as engine  # noqa: E402
from coroute_ros.methods.registry import plan as plan_method  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402

SEED0 = 10000


class PassCounter:
    """Wraps engine.run: per operator class, passes, improving passes and seconds."""

    def __init__(self):
        self.passes, self.hits, self.seconds = Counter(), Counter(), Counter()
        self._run = engine.run

    def __call__(self, op, search) -> bool:
        t = time.perf_counter()
        improved = self._run(op, search)
        name = type(op).__name__
        self.seconds[name] += time.perf_counter() - t
        self.passes[name] += 1
        self.hits[name] += bool(improved)
        return improved

    def take(self) -> dict:
        out = {k: {"passes": self.passes[k], "improving": self.hits[k], "seconds": round(self.seconds[k], 3)}
               for k in sorted(self.passes)}
        self.passes.clear(), self.hits.clear(), self.seconds.clear()
        return out


def parse_config(name: str) -> tuple:
    """'U45G15-2-2' -> (45, 15, 2, 2)."""
    size, uavs, ugvs = name.split("-")
    aerial, ground = size[1:].split("G")
    return int(aerial), int(ground), int(uavs), int(ugvs)


def summary(rows: list) -> str:
    ops = sorted({op for r in rows for op in r["operators"]})
    cells = sorted({(r["config"], r["method"]) for r in rows})
    lines = ["| operator | " + " | ".join(f"{c} {m}" for c, m in cells) + " | improving passes, all |",
             "|---|" + "---|" * (len(cells) + 1)]
    for op in ops:
        row, total = [], 0
        for c, m in cells:
            got = [r["operators"].get(op) for r in rows if (r["config"], r["method"]) == (c, m)]
            hits = sum(g["improving"] for g in got if g)
            passes = sum(g["passes"] for g in got if g)
            total += hits
            row.append(f"{hits} / {passes}" if passes else "-")
        lines.append(f"| {op} | " + " | ".join(row) + f" | {total} |")
    return ("Improving passes / passes per operator, summed over the instances of each configuration and "
            "method.\n\n" + "\n".join(lines) + "\n")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=3)
    ap.add_argument("--methods", default="drl,bilevel-ts,construct-search")
    ap.add_argument("--configs", default="U15G5-2-1,U45G15-2-2,U45G15-1-1,U45G15-4-2")
    ap.add_argument("--out", type=Path, default=None, help="folder for summary.md and runs.jsonl")
    args = ap.parse_args(argv)
    import torch
    torch.set_num_threads(2)
    counter = PassCounter()
    engine.run = counter
    rows = []
    for config in args.configs.split(","):
        a, g, u, v = parse_config(config)
        for k in range(args.instances):
            inst = generate(a, g, u, v, seed=SEED0 + k)
            for method in args.methods.split(","):
                plan = plan_method(inst, method)
                rows.append({"config": config, "instance": k, "method": method,
                             "mission_time_min": round(plan.mission_time_s / 60, 2), "operators": counter.take()})
                print(json.dumps(rows[-1]), flush=True)
    text = summary(rows)
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "summary.md").write_text(f"# The search operators' share\n\n{text}")
        (args.out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
