"""`coroute status`: print the planner's mission status (once, or --follow)."""
from __future__ import annotations

import json
import time

from . import _ros


def register(sub):
    p = sub.add_parser("status", help="print the running mission's status (ROS 2)")
    p.add_argument("--follow", action="store_true", help="keep printing every status message")
    p.add_argument("--json", action="store_true", help="print the raw JSON")
    p.add_argument("--timeout", type=float, default=10.0)
    _ros.add_domain_arg(p)
    p.set_defaults(func=run)


def line(st: dict) -> str:
    pm = st.get("predicted_mission_s")
    lat = st.get("last_replan_latency_s")
    parts = [f"t {st.get('t', 0) / 60:6.1f} min", f"rev {st.get('revision')}",
             f"predicted {pm / 60:.1f} min" if pm else "predicted -",
             f"visited {st.get('visited')}/{st.get('tasks')}", f"pending {st.get('pending_changes')}",
             f"team {len(st['team']['uavs'])}-{len(st['team']['ugvs'])}",
             f"replans {st.get('replans')}", f"last replan {lat * 1000:.0f} ms" if lat is not None else "",
             f"method {st.get('method_in_use') or st.get('method')}"]
    if st.get("fallback"):
        parts.append(f"fallback: {st['fallback']}")
    if st.get("last_refusal"):
        r = st["last_refusal"]
        parts.append(f"last refusal: {r['topic']}: {r['field']}: {r['reason']}")
    return " | ".join(p for p in parts if p)


def run(args) -> int:
    with _ros.ros_client(args) as node:
        if not node.wait_for(lambda: node.status is not None, args.timeout):
            print(f"coroute status: no status within {args.timeout:.0f} s", flush=True)
            return 2
        seen = 0
        while True:
            if node.status_count > seen:
                seen = node.status_count
                print(json.dumps(node.status) if args.json else line(node.status), flush=True)
            if not args.follow:
                node.exit_code = 0
                return 0
            node.spin_for(0.2)
            time.sleep(0)
