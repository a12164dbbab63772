"""`coroute planner`: run the planner node (same as the `planner` console script)."""
from __future__ import annotations

from . import _ros


def register(sub):
    p = sub.add_parser("planner", help="run the planner node (ROS 2)",
                       description="Run the planner node. Any --ros-args ... at the end go to rclpy as they are "
                       "(-p name:=value, --params-file, -r from:=to, -r __ns:=/team_a).")
    p.add_argument("--params-file", help="ROS parameters file, e.g. config/planner.yaml")
    p.add_argument("--instance", help="instance file to plan (else --scenario)")
    p.add_argument("--scenario", help="generated scenario UxGy[-dist][-sSEED], e.g. U45G15-uniform-s0")
    p.add_argument("--uavs", type=int)
    p.add_argument("--ugvs", type=int)
    p.add_argument("--method", help="planning method (default drl, falls back to greedy-construct)")
    p.add_argument("--samples", type=int)
    p.add_argument("--budget", type=float, help="replan time budget, wall seconds")
    p.add_argument("--state-file", help="persist the mission here and resume from it")
    _ros.add_domain_arg(p)
    p.set_defaults(func=run)


def run(args) -> int:
    _ros.setup_env(args)
    from ..ros.planner_node import main
    params = {"instance_file": args.instance, "scenario": args.scenario, "uavs": args.uavs, "ugvs": args.ugvs,
              "method": args.method, "samples": args.samples,
              "replan_time_budget": None if args.budget is None else float(args.budget),
              "state_file": args.state_file}
    return main(["planner"] + _ros.ros_args(params, args.params_file, args.ros_args))
