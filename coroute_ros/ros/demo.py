"""`coroute demo`: the paper's case study over real DDS on localhost.

The mock fleet and the planner run as separate processes (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST,
their own ROS_DOMAIN_ID); this process is a third node that plays the script: a 2 UAV-1 UGV mission
on a U45G15 scenario, new task points published mid-mission, then the team changed to 1-1 and later
to 4-2, each change folded in by the planner at the next recharge event.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path


from ..mission.measured import UNMEASURED_RESERVE
from ..mission.status_line import status_line
from ..problem.generator import generate, task_points_within_reach
from ..problem.params import VehicleParams
from ..simulation.plan import Plan
from ..simulation.simulator import simulate
from . import interfaces
from .demo_recording import DemoRecording
from .processes import stop_processes

# the case study drawn within the reserve the planner keeps in a world not yet measured
FLOWN = VehicleParams(battery_reserve=UNMEASURED_RESERVE)


def _plan_with_timings(d: dict) -> Plan:
    plan = Plan.from_dict(d)
    plan.timings = {}
    for key in ("uavs", "ugvs"):
        for name, steps in d.get(key, {}).items():
            plan.timings[name] = [{k: s.get(k, 0.0) for k in ("arrive_s", "start_s", "end_s")} for s in steps]
    return plan


def run_demo(out: Path, domain_id: int, speedup: float, method: str, samples: int, seed: int,
             timeout: float, budget: float, quiet: bool = False, model: str = "", record: bool = True,
             namespace: str = "", road_map=None, disturbance: str = "none", disturbance_seed: int = 0) -> int:
    """`road_map` (a maps.roads_file.RoadMap): play the case study on that real map instead;
    `disturbance`: the world the mock fleet plays (mission/disturbance.py)."""
    out.mkdir(parents=True, exist_ok=True)
    env = interfaces.local_env(domain_id)
    os.environ.update({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(domain_id)})
    if road_map is not None:
        from ..maps.scenario import generate_on_map
        inst = generate_on_map(road_map, 45, 15, 2, 1, "uniform", seed, params=FLOWN)
        if not quiet and road_map.geo.attribution:
            print(f"demo: {road_map.name} roads: {road_map.geo.attribution}", file=sys.stderr)
    else:
        inst = generate(45, 15, 2, 1, "uniform", seed, params=FLOWN)
    inst_path = out / "instance.json"
    inst.save(inst_path)
    py = sys.executable
    t_wall0 = time.monotonic()
    fleet_log, planner_log = open(out / "fleet.log", "w"), open(out / "planner.log", "w")
    recording = DemoRecording(out, env, namespace or "/") if record else None
    in_ns = ["-r", f"__ns:={namespace}"] if namespace else []  # every topic of the mission under it
    planner = subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args"] + in_ns + ["-p",
                                                                                                   f"instance_file:={inst_path}",
                                "-p", f"method:={method}", "-p", f"samples:={int(samples)}",
                                "-p", f"replan_time_budget:={float(budget)}"] + (["-p",
                                                                                  f"model:={model}"] if model else []),
                               env=env, stdout=planner_log, stderr=subprocess.STDOUT)
    import rclpy

    from .client import Client

    rclpy.init(args=[])
    node = Client("coroute_demo", follow=(interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                          interfaces.FLEET_STATE), namespace=namespace)
    code = 1
    fleet = None
    try:
        # the fleet starts once the first plan is known, fast enough to play the mission in about a minute
        if not node.wait_for(lambda: interfaces.PLAN in node.last or planner.poll() is not None, min(60.0,
                                                                                                     timeout / 2)):
            print("demo: the planner published no plan in time (see planner.log)", file=sys.stderr)
            return 1
        if interfaces.PLAN not in node.last:
            print(f"demo: the planner exited ({planner.poll()}); see {out / 'planner.log'}", file=sys.stderr)
            return 1
        if speedup is None:
            speedup = min(3000.0, max(100.0, node.last[interfaces.PLAN]["mission_time_s"] * 1.3 / 65.0))
        fleet = subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args"] + in_ns + [
                                  "-p", f"speedup:={float(speedup)}", "-p", f"out_dir:={out}",
                                  "-p", "exit_on_complete:=true", "-p", f"disturbance:={disturbance}",
                                  "-p", f"disturbance_seed:={int(disturbance_seed)}"],
                                 env=env, stdout=fleet_log, stderr=subprocess.STDOUT)
        if not quiet:
            print(f"demo: mock fleet at {speedup:.0f}x (domain {domain_id}, logs in {out})", file=sys.stderr)
        code = _play(node, inst, out, timeout, t_wall0, seed, quiet, fleet, planner, recording, inst.geo)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        if recording is not None:
            recording.stop()
        stop_processes((planner, fleet), (fleet_log, planner_log), grace_s=5.0)
    return code


def _play(node, inst, out, timeout, t_wall0, seed, quiet, fleet, planner, recording, geo=None) -> int:
    tty = sys.stderr.isatty() and not quiet

    def say(s, progress=False):
        if not (quiet and progress):
            print(s, file=sys.stderr, flush=True)
    first = node.last[interfaces.PLAN]
    t1 = first["mission_time_s"]
    say(f"demo: revision 1 by {first['method']}: {len(inst.team.uavs)} UAV-{len(inst.team.ugvs)} UGV on {inst.name}, "
        f"predicted {t1 / 60:.1f} min")
    script = [
        ("tasks", 0.20, json.dumps({"op": "add", "tasks": task_points_within_reach(inst, 6, seed)}),
         "6 new task points"),
        ("team", 0.35, json.dumps({"op": "set", "uavs": ["uav0"], "ugvs": ["ugv0"]}), "team -> 1 UAV-1 UGV"),
        ("team", 0.50, json.dumps({"op": "set", "uavs": ["uav0", "uav2", "uav3", "uav4"], "ugvs": ["ugv0", "ugv1"]}),
         "team -> 4 UAV-2 UGV"),
    ]
    sent_rev = 1
    last_print = 0.0
    deadline = t_wall0 + timeout
    while time.monotonic() < deadline:
        node.spin_for(0.1)
        st = node.status or {}
        fs = node.last.get(interfaces.FLEET_STATE, {})
        t = fs.get("t", 0.0)
        rev = (node.last.get(interfaces.PLAN) or {}).get("revision", 1)
        if script and rev >= sent_rev and t >= script[0][1] * t1:
            topic, _, text, what = script.pop(0)
            verdict = node.send(topic, text, 5.0)
            ok = verdict["accepted"]
            say(("\n" if tty else "") + f"demo: at {t / 60:.1f} min sent {what}: "
                + ("queued" if ok else f"REFUSED {verdict['detail']}"))
            sent_rev = rev + 1
        if interfaces.EXECUTED in node.last:
            break
        now = time.monotonic()
        if st and now - last_print > (0.25 if tty else 5.0):
            last_print = now
            msg = f"[{now - t_wall0:5.1f} s] " + status_line({**st, "t": t})
            if tty:
                print("\r" + msg[:150].ljust(150), end="", file=sys.stderr, flush=True)
            else:
                say(msg, progress=True)
        if fleet.poll() not in (None, 0) or planner.poll() is not None:
            say(f"\ndemo: a node exited early (fleet {fleet.poll()}, planner {planner.poll()}); see logs in {out}")
            return 1
    if tty:
        print(file=sys.stderr)
    if interfaces.EXECUTED not in node.last:
        say(f"demo: not finished within {timeout:.0f} s")
        return 1
    node.spin_for(0.3)
    return _summary(node, out, t_wall0, say, recording, geo)


def _summary(node, out, t_wall0, say, recording=None, geo=None) -> int:
    from ..viz.mission_figure import mission_figure
    from ..problem.instance import Instance

    ex = node.last[interfaces.EXECUTED]
    inst = Instance.from_dict(ex["instance"])
    plan = _plan_with_timings(ex["plan"])
    res = simulate(inst, plan)
    plan.mission_time_s = ex["mission_time_s"]  # for the figure: what the fleet measured
    st = node.status or {}
    revs = []
    for d in node.received.get(interfaces.PLAN, []):
        if any(r["number"] == d["revision"] for r in revs):
            continue
        revs.append({"number": d["revision"], "effective_s": d["effective_s"],
                     "instance": Instance.from_dict(d["instance"]), "plan": _plan_with_timings(d["plan"]),
                     "new_tasks": d.get("new_tasks", []), "mission_time_s": d["mission_time_s"],
                     "active": d.get("active_team"), "latency_s": d.get("latency_s"), "method": d.get("method")})
    png = out / "mission.png"
    mission_figure(revs, (inst, plan), png)
    map_png = None
    if geo is not None:  # on a real map: the executed mission on the true road shapes, with the map's credit
        from ..viz.routes_plot import save_routes_png
        inst.geo = inst.geo or geo
        map_png = out / "map_routes.png"
        save_routes_png(inst, plan, res, map_png, f"{inst.name}: executed mission, {ex['mission_time_s'] / 60:.1f} min")
    bag = recording.stop() if recording is not None else None
    wall = time.monotonic() - t_wall0
    lat = [r["latency_s"] for r in revs[1:]]
    summary = {
        "instance": inst.name, "mission_time_s": ex["mission_time_s"], "revisions": len(revs),
        "replans": len(revs) - 1, "replan_latencies_s": lat, "initial_plan_s": revs[0]["latency_s"] if revs else None,
        "methods": sorted({r["method"] for r in revs}), "fallback": st.get("fallback"),
        "tasks": len(inst.tasks), "unvisited": ex["unvisited"], "all_visited": not ex["unvisited"],
        "check_feasible": res.feasible, "check_violations": [str(v) for v in res.violations],
        "check_mission_time_s": res.mission_time_s, "fleet_violations": ex["fleet_violations"],
        "wall_s": round(wall, 1), "figure": str(png), "bag": bag,
    }
    if map_png is not None:
        summary["map_figure"] = str(map_png)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    say("")
    say(f"mission time      {ex['mission_time_s'] / 60:.1f} min (executed by the fleet)")
    say(f"plan revisions    {len(revs)} ({summary['replans']} replans; methods {', '.join(summary['methods'])})")
    if lat:
        say("replan latency    " + ", ".join(f"{x * 1000:.0f} ms" for x in lat)
            + f" (initial plan {summary['initial_plan_s'] * 1000:.0f} ms)")
    if st.get("fallback"):
        say(f"fallback          {st['fallback']}")
    say(f"tasks             {len(inst.tasks) - len(ex['unvisited'])}/{len(inst.tasks)} visited"
        + ("" if not ex["unvisited"] else f"; MISSING {ex['unvisited']}"))
    verdict = "feasible" if res.feasible else f"INFEASIBLE: {res.violations[0]}"
    if res.feasible and abs(res.mission_time_s - ex["mission_time_s"]) > 0.1:
        verdict += (f" (it recomputes {res.mission_time_s / 60:.1f} min: an agent waited idle before a replan, "
                    "which coroute.plan/1 cannot state)")
    say(f"executed mission  {verdict} by the simulator (coroute check {out / 'executed_instance.json'} "
        f"{out / 'executed_plan.json'})")
    if ex["fleet_violations"]:
        say(f"fleet violations  {len(ex['fleet_violations'])}: {ex['fleet_violations'][0]}")
    say(f"figure            {png}" + (f", {map_png} (map data © OpenStreetMap contributors, ODbL)" if map_png else ""))
    if bag is not None:
        say(f"mission bag       {bag['bag']} ({bag['messages']} messages on {bag['topics']} topics, MCAP)" if bag["ok"]
            else f"mission bag       FAILED (see {out / 'recorder.log'})")
    say(f"wall time         {wall:.1f} s")
    ok = res.feasible and not ex["unvisited"] and not ex["fleet_violations"] and (bag is None or bag["ok"])
    return 0 if ok else 1
