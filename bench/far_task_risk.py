"""How safely can a disturbed world's farthest task be served at all? (docs/RESULTS.md, A world that is not the model)

For each mission of the disturbance suite (bench/disturbances.py, U15G5 2-1 by default), the task
farthest from any ground point is flown out and back from its nearest one: the shortest sortie that
serves it. The best policy there sees the outbound leg's draw before it reaches the task (the
planner's watch measures a leg after 300 m) and flies on only if it can come back; the return leg's
draw is seen only once it is flown, and no ground point is nearer. With the outbound leg at the
world's mean, the UAV is lost when the return leg draws more than the battery left above the
reserve: the chance of that, per mission, for each preset (log-normal legs: power x speed noise).

Usage: python bench/far_task_risk.py [--missions 100] [--reserve 0.03] [--presets windy,gusty]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from statistics import NormalDist

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coroute_ros.bench.disturbances import mission_instance  # noqa: E402
from coroute_ros.mission.disturbance import PRESETS  # noqa: E402
from coroute_ros.problem.rules import rules_of  # noqa: E402


def farthest_round_trip(inst) -> float:
    """The share of a full battery the farthest task's out-and-back from its nearest ground point takes."""
    rules = rules_of(inst)
    ground = [t for t in inst.tasks if t.is_ground]
    far = max(min(math.hypot(t.x - g.x, t.y - g.y) for g in ground) for t in inst.tasks if not t.is_ground)
    return rules.energy_j(2.0 * far) / rules.full_j


def loss_chance(share: float, preset: str, reserve: float) -> float:
    """P(the return leg empties the battery) with the outbound leg at the world's mean draw."""
    d = PRESETS[preset]
    mean = (1.0 + d.uav_power_bias) / (1.0 + d.uav_speed_bias)  # energy per metre = power / speed
    sigma = math.hypot(d.uav_power_noise, d.uav_speed_noise)
    health = d.battery_health
    leg = share / 2.0 * mean  # each leg at the mean, in full batteries
    room = health - reserve - leg  # what the return leg may draw
    if room <= 0:
        return 1.0
    # the leg's factor is log-normal with mean one: log X ~ N(-sigma^2 / 2, sigma^2)
    return 1.0 - NormalDist(-0.5 * sigma * sigma, sigma).cdf(math.log(room / leg))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=100)
    ap.add_argument("--reserve", type=float, default=0.03)
    ap.add_argument("--presets", default="windy,gusty")
    args = ap.parse_args(argv)
    shares = sorted(farthest_round_trip(mission_instance(15, 5, 2, 1, 10000 + k)[0]) for k in range(args.missions))
    print(f"{args.missions} U15G5 2-1 missions: the farthest task's round trip takes {shares[len(shares) // 2]:.0%} "
          f"of the battery (median), {shares[-1]:.0%} at most")
    for preset in args.presets.split(","):
        chances = [loss_chance(s, preset, args.reserve) for s in shares]
        print(f"{preset}: one visit of the farthest task loses the UAV with more than 1 % chance in "
              f"{sum(c > 0.01 for c in chances)} missions, more than 0.1 % in {sum(c > 0.001 for c in chances)}; "
              f"mean {sum(chances) / len(chances):.2%}")


if __name__ == "__main__":
    main()
