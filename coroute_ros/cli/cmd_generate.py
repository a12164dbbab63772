"""`coroute generate`: instances of the paper's scenario."""
from __future__ import annotations

from pathlib import Path

from ..problem.errors import InputError
from ..problem.generator import DISTRIBUTIONS, generate


def register(sub):
    p = sub.add_parser("generate", help="generate UxGy instances of the paper's scenario")
    p.add_argument("--tasks", type=int, required=True, help="aerial task points (x of UxGy)")
    p.add_argument("--ground", type=int, required=True,
                   help="ground task points (y of UxGy): 3..28 on the paper's roads, 1..nodes on others")
    p.add_argument("--roads", default="paper",
                   help="road network: paper (default), grid:RxC[:SPACING_M] or planar:N[:SEED]")
    p.add_argument("--uavs", type=int, default=1)
    p.add_argument("--ugvs", type=int, default=1)
    p.add_argument("--dist", choices=DISTRIBUTIONS, default="uniform")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--count", type=int, default=None, help="write COUNT files (seeds SEED..) into folder PATH")
    p.add_argument("-o", "--output", required=True, help="instance file, or a folder with --count")
    p.set_defaults(func=run)


def run(args) -> int:
    out = Path(args.output)
    if args.count is None:
        inst = generate(args.tasks, args.ground, args.uavs, args.ugvs, args.dist, args.seed, roads=args.roads)
        out.parent.mkdir(parents=True, exist_ok=True)
        inst.save(out)
        print(f"wrote {out} ({inst.name}, team {args.uavs}-{args.ugvs})")
        return 0
    if args.count < 1:
        raise InputError("--count", f"must be >= 1, got {args.count}")
    out.mkdir(parents=True, exist_ok=True)
    for k in range(args.count):
        inst = generate(args.tasks, args.ground, args.uavs, args.ugvs, args.dist, args.seed + k, roads=args.roads)
        inst.save(out / f"{inst.name}.json")
    print(f"wrote {args.count} instances to {out}/")
    return 0
