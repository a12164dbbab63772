"""Mean mission time of DRL (samples N) vs greedy-construct on seeded instances per config (model card figures).

Usage: python bench/eval_drl.py [--count 20] [--samples 1024] [--greedy] [--configs 15:5:1:1,...]
"""
import json, argparse
import torch
ap = argparse.ArgumentParser()
ap.add_argument("--model", default=None); ap.add_argument("--samples", type=int, default=1024)
ap.add_argument("--count", type=int, default=20); ap.add_argument("--configs", default="15:5:1:1,15:5:2:1,15:5:2:2,15:5:4:2,45:15:1:1,45:15:2:1,45:15:2:2,45:15:4:2")
ap.add_argument("--threads", type=int, default=1); ap.add_argument("--greedy", action="store_true"); ap.add_argument("--augment", action="store_true")
ap.add_argument("--seed0", type=int, default=1000)
a = ap.parse_args()
torch.set_num_threads(a.threads)
import os; os.environ["COROUTE_TORCH_THREADS"] = str(a.threads)
from coroute_ros.problem.generator import generate
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.learning.planner import plan_drl
from coroute_ros.simulation.simulator import simulate
PAPER = {"15:5:1:1": 218.6, "15:5:2:1": 199.7, "15:5:2:2": 154.4, "15:5:4:2": 159.9, "45:15:1:1": 355.6, "45:15:2:1": 273.9, "45:15:2:2": 232.5, "45:15:4:2": 219.3}
rows = []
for cfg in a.configs.split(","):
    x, y, u, v = map(int, cfg.split(":"))
    d, g, ts, fb = [], [], [], 0
    for k in range(a.count):
        inst = generate(x, y, u, v, seed=a.seed0 + k)
        pg = plan_greedy_construct(inst)
        p = plan_drl(inst, decode="greedy" if a.greedy else "sample", samples=a.samples, model=a.model, augment=a.augment, seed=k)
        r = simulate(inst, p); assert r.feasible
        d.append(r.mission_time_s / 60); g.append(pg.mission_time_s / 60); ts.append(p.planner["seconds"]); fb += "fallback" in p.planner
    md, mg = sum(d) / len(d), sum(g) / len(g)
    ts.sort()
    row = dict(config=f"U{x}G{y} {u}-{v}", drl=round(md, 1), greedy_construct=round(mg, 1), ratio_gc=round(md / mg, 3),
               paper_drl10240=PAPER.get(cfg), ratio_paper=round(md / PAPER[cfg], 3) if cfg in PAPER else None,
               sec_median=round(ts[len(ts) // 2], 3), sec_mean=round(sum(ts) / len(ts), 3), fallbacks=fb)
    rows.append(row); print(json.dumps(row), flush=True)
