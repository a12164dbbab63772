"""Fine-tune the shipped policy on scenarios of one real map (REINFORCE, shared baseline, from the
shipped weights): the policy was trained on the paper's network only. Reproduces
models/coroute_drl_helsinki.pt (its card: models/coroute_drl_helsinki.md).

Usage: .venv/bin/python bench/finetune_map.py --map bench/results/map_helsinki/helsinki.json \
        --out runs/helsinki --minutes 30 --threads 1

Training instances are `generate_on_map` with seeds from 2_000_000 on (never the benchmark's
10000..); validation uses seeds 900_000..; the teams are the paper's four. Export the best
checkpoint with `coroute train --export runs/helsinki/best.pt --to models/<name>.pt`.
"""
from __future__ import annotations

import argparse
import random
import sys

import torch

from coroute_ros.learning.train import MINUTE, TrainConfig, Trainer
from coroute_ros.maps.roads_file import RoadMap
from coroute_ros.maps.scenario import generate_on_map

TRAIN_SEED_BASE = 2_000_000
VAL_SEED_BASE = 900_000


class MapTrainer(Trainer):
    def __init__(self, cfg: TrainConfig, road_map: RoadMap):
        self.road_map = road_map
        super().__init__(cfg)

    def make_batch(self, step: int):
        aerial, ground, uavs, ugvs = self.draw_config(step)
        b = self.rows_for(aerial + ground)
        base = TRAIN_SEED_BASE + step * 1000
        insts = [generate_on_map(self.road_map, aerial, ground, uavs, ugvs, self.cfg.dist, base + i) for i in range(b)]
        return self._to(self.InstanceBatch.from_instances(insts)), (aerial, ground, uavs, ugvs)

    def validation_set(self):
        if self._val is None:
            from coroute_ros.planners.greedy_construct import plan_greedy_construct
            sets = []
            for (a, g, u, v) in self.cfg.val_configs:
                insts = [generate_on_map(self.road_map, a, g, u, v, self.cfg.dist, VAL_SEED_BASE + k)
                         for k in range(self.cfg.val_per_config)]
                ref = [plan_greedy_construct(i).mission_time_s for i in insts]
                sets.append((f"U{a}G{g}_{u}-{v}", self._to(self.InstanceBatch.from_instances(insts)),
                             sum(ref) / len(ref) / MINUTE))
            self._val = sets
        return self._val


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--minutes", type=float, default=30.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--init", default="models/coroute_drl.pt")
    p.add_argument("--resume", action="store_true")
    a = p.parse_args(argv)
    road_map = RoadMap.load(a.map)
    g = len(road_map.ground_nodes)
    cfg = TrainConfig(out=a.out, minutes=a.minutes, epoch_steps=20, samples=8, batch_nodes=5120, lr=a.lr,
                      sizes=((45, g),), size_weights=(1.0,), teams=((1, 1), (2, 1), (2, 2), (4, 2)),
                      team_weights=(0.2, 0.4, 0.2, 0.2), warmup_steps=0, val_per_config=16, val_samples=16,
                      val_configs=((45, g, 2, 1), (45, g, 2, 2)), threads=a.threads, init=a.init,
                      resume=a.resume, progress=False, assignment="mixed")
    random.seed(0)
    torch.manual_seed(0)
    print(MapTrainer(cfg, road_map).run(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
