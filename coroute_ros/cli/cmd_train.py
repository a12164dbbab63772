"""`coroute train`: REINFORCE training of the DRL policy (see coroute_ros/learning/train.py).

Single process:            coroute train --minutes 60 --out runs/train
Resume:                    coroute train --minutes 60 --out runs/train --resume
Several processes (DDP):   torchrun --nproc_per_node 2 -m coroute_ros train --minutes 10 ...
Ship a checkpoint:         coroute train --export runs/train/best.pt --to models/coroute_drl.pt
"""
from __future__ import annotations

from ..problem.errors import InputError


def _pairs(text: str, what: str) -> tuple:
    out = []
    for item in text.split(","):
        try:
            a, b = (int(x) for x in item.strip().split(":" if ":" in item else "-"))
        except ValueError:
            raise InputError(what, f"expected a comma-separated list like 15:5,45:15, got {item!r}") from None
        if a < 0 or b < 1:
            raise InputError(what, f"bad entry {item!r}")
        out.append((a, b))
    if not out:
        raise InputError(what, "must not be empty")
    return tuple(out)


def _floats(text: str, what: str, n: int) -> tuple:
    try:
        out = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise InputError(what, f"expected comma-separated numbers, got {text!r}") from None
    if len(out) != n or any(w < 0 for w in out) or sum(out) <= 0:
        raise InputError(what, f"needs {n} non-negative weights with a positive sum")
    return out


def register(sub):
    p = sub.add_parser("train", help="train the DRL routing policy (REINFORCE)")
    p.add_argument("--out", default="runs/train", help="run folder: checkpoints, curve.csv, curve.png")
    p.add_argument("--minutes", type=float, default=None, help="stop after this much wall time")
    p.add_argument("--steps", type=int, default=None, help="stop at this many optimiser steps")
    p.add_argument("--epoch-steps", type=int, default=50, help="steps per epoch (LR decay, validation)")
    p.add_argument("--baseline", choices=("shared", "rollout"), default="shared",
                   help="shared: POMO-style mean of K samples (default); rollout: the paper's greedy rollout")
    p.add_argument("--samples", type=int, default=8, help="K samples per instance for the shared baseline")
    p.add_argument("--batch-nodes", type=int, default=5120, help="rows x nodes per batch (sets the batch size)")
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--lr-decay", type=float, default=0.995)
    p.add_argument("--sizes", default=None, help="aerial:ground list, e.g. 15:5,45:15,75:25")
    p.add_argument("--size-weights", default=None)
    p.add_argument("--teams", default=None, help="uavs:ugvs list, e.g. 1:1,2:1,2:2,4:2")
    p.add_argument("--team-weights", default=None)
    p.add_argument("--warmup-steps", type=int, default=200, help="first size only before this step")
    p.add_argument("--agent-selection", choices=("sortie", "mf"), default="sortie")
    p.add_argument("--assignment", choices=("proximity", "earliest", "mixed"), default="proximity",
                   help="UAV-to-UGV assignment rule of the environment (mixed: drawn per batch)")
    p.add_argument("--dist", choices=("uniform", "gaussian", "rayleigh"), default="uniform")
    p.add_argument("--vehicles", choices=("paper", "random"), default="paper",
                   help="paper: the default vehicles; random: each instance draws a vehicle set (battery 0.6-1.8x, "
                        "UAV 7-16 m/s, UGV 2.5-8 m/s, recharge 5-30 min, some linear) and the model is vehicle-aware")
    p.add_argument("--new-lr-scale", type=float, default=1.0,
                   help="learning-rate factor of the vehicle inputs (zero-initialised on a warm start)")
    p.add_argument("--ugv-aware", action="store_true",
                   help="give the UAV's dynamic bias when a UGV could be at each node (new inputs, zero-initialised "
                        "on a warm start; learning rate as the vehicle inputs')")
    p.add_argument("--paper-share", type=float, default=0.3,
                   help="with --vehicles random: the share of instances that keep the paper's vehicles")
    p.add_argument("--val-per-config", type=int, default=16)
    p.add_argument("--val-samples", type=int, default=16, help="also validate best-of-K sampling (0: greedy only)")
    p.add_argument("--ckpt-minutes", type=float, default=3.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="auto", help="auto (CUDA when present), cpu, cuda, cuda:1 ...")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads per process")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt if it exists")
    p.add_argument("--init", default=None, metavar="MODEL", help="warm start from a model or checkpoint file")
    p.add_argument("--no-progress", action="store_true", help="no tqdm bar")
    p.add_argument("--export", default=None, metavar="CKPT", help="write CKPT's weights as a shipped model and exit")
    p.add_argument("--to", default="models/coroute_drl.pt", help="with --export: the model file")
    p.set_defaults(func=run)


def run(args) -> int:
    from pathlib import Path

    if args.export:
        from ..learning.train import export_model

        if not Path(args.export).exists():
            raise InputError("--export", f"no checkpoint {args.export}")
        meta = export_model(args.export, args.to)
        print(f"wrote {args.to} (step {meta['step']}, {meta['instances']} instances)")
        return 0
    from ..learning.train import DEFAULT_SIZE_WEIGHTS, DEFAULT_SIZES, DEFAULT_TEAM_WEIGHTS, DEFAULT_TEAMS, \
        TrainConfig, train

    if args.minutes is None and args.steps is None:
        raise InputError("--minutes", "give --minutes or --steps (or both)")
    for name in ("samples", "epoch_steps", "batch_nodes", "threads"):
        if getattr(args, name) < 1:
            raise InputError("--" + name.replace("_", "-"), "must be >= 1")
    if not args.new_lr_scale > 0:
        raise InputError("--new-lr-scale", f"must be > 0, got {args.new_lr_scale}")
    if not 0.0 <= args.paper_share <= 1.0:
        raise InputError("--paper-share", f"must be between 0 and 1, got {args.paper_share}")
    if not args.lr > 0:
        raise InputError("--lr", "must be > 0")
    sizes = _pairs(args.sizes, "--sizes") if args.sizes else DEFAULT_SIZES
    teams = _pairs(args.teams, "--teams") if args.teams else DEFAULT_TEAMS
    for a, g in sizes:
        if not 3 <= g <= 28:
            raise InputError("--sizes", f"ground points must be 3..28, got {g}")
    sw = _floats(args.size_weights, "--size-weights", len(sizes)) if args.size_weights else \
        (DEFAULT_SIZE_WEIGHTS if sizes == DEFAULT_SIZES else tuple(1.0 for _ in sizes))
    tw = _floats(args.team_weights, "--team-weights", len(teams)) if args.team_weights else \
        (DEFAULT_TEAM_WEIGHTS if teams == DEFAULT_TEAMS else tuple(1.0 for _ in teams))
    cfg = TrainConfig(out=args.out, minutes=args.minutes, steps=args.steps, epoch_steps=args.epoch_steps,
                      baseline=args.baseline, samples=args.samples if args.baseline == "shared" else 1,
                      batch_nodes=args.batch_nodes, lr=args.lr, lr_decay=args.lr_decay, sizes=sizes,
                      size_weights=sw, teams=teams, team_weights=tw, warmup_steps=args.warmup_steps,
                      dist=args.dist, vehicles=args.vehicles, paper_share=args.paper_share,
                      new_lr_scale=args.new_lr_scale, ugv_aware=args.ugv_aware,
                      agent_selection=args.agent_selection, assignment=args.assignment,
                      val_per_config=args.val_per_config,
                      val_samples=args.val_samples,
                      ckpt_minutes=args.ckpt_minutes, seed=args.seed, device=args.device, threads=args.threads,
                      resume=args.resume, init=args.init, progress=not args.no_progress)
    if args.init and not Path(args.init).exists():
        raise InputError("--init", f"no model file {args.init}")
    result = train(cfg)
    import os

    if int(os.environ.get("RANK", "0")) == 0:
        print(f"trained to step {result['step']} ({result['instances']} instances, "
              f"{result['wall_s'] / 60:.1f} min); best val ratio {result['best_val']:.4f}; run folder {result['out']}")
    return 0
