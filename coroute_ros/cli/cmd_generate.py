"""`coroute generate`: instances of the paper's scenario, on the paper's roads or on a real map."""
from __future__ import annotations

from pathlib import Path

from ..problem.errors import InputError, InstanceError
from ..problem.generator import DISTRIBUTIONS, generate


def register(sub):
    p = sub.add_parser("generate", help="generate UxGy instances of the paper's scenario")
    p.add_argument("--tasks", type=int, required=True, help="aerial task points (x of UxGy)")
    p.add_argument("--ground", type=int, default=None,
                   help="ground task points (y of UxGy): 3..28 on the paper's roads, 1..nodes on others; "
                        "on a map, at most its ground points (default all)")
    p.add_argument("--roads", default="paper",
                   help="road network: paper (default), grid:RxC[:SPACING_M] or planar:N[:SEED]")
    p.add_argument("--map", help="a roads file from `coroute map import`: the scenario on that real map")
    p.add_argument("--uavs", type=int, default=1)
    p.add_argument("--ugvs", type=int, default=1)
    p.add_argument("--dist", choices=DISTRIBUTIONS, default="uniform")
    p.add_argument("--vehicles", default="paper",
                   help="a named vehicle set (paper, battery-0.7x, uav-14mps, linear-recharge-10min, ...: "
                        "problem/vehicle_sets.py); edit the file's params for your own")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--count", type=int, default=None, help="write COUNT files (seeds SEED..) into folder PATH")
    p.add_argument("-o", "--output", required=True, help="instance file, or a folder with --count")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..problem.vehicle_sets import vehicle_set

    out = Path(args.output)
    try:
        params = vehicle_set(args.vehicles)
    except InstanceError as e:
        raise InputError("--vehicles", e.reason) from None
    if args.map:
        if args.roads != "paper":
            raise InputError("--roads", "give either --roads or --map, not both")
        from ..maps.roads_file import RoadMap
        from ..maps.scenario import generate_on_map
        road_map = RoadMap.load(args.map)

        def make(seed):
            return generate_on_map(road_map, args.tasks, args.ground, args.uavs, args.ugvs, args.dist, seed, params)
    else:
        if args.ground is None:
            raise InputError("--ground", "required without --map")

        def make(seed):
            return generate(args.tasks, args.ground, args.uavs, args.ugvs, args.dist, seed, roads=args.roads,
                            params=params)
    if args.count is None:
        inst = make(args.seed)
        out.parent.mkdir(parents=True, exist_ok=True)
        inst.save(out)
        print(f"wrote {out} ({inst.name}, team {args.uavs}-{args.ugvs})")
        return 0
    if args.count < 1:
        raise InputError("--count", f"must be >= 1, got {args.count}")
    out.mkdir(parents=True, exist_ok=True)
    for k in range(args.count):
        inst = make(args.seed + k)
        inst.save(out / f"{inst.name}.json")
    print(f"wrote {args.count} instances to {out}/")
    return 0
