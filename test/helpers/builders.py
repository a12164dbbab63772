"""Hand-made instances with round numbers so expected times can be computed by hand.

Road: a straight line of nodes at x = 0, 1000, 2000 m (y = 0). UAV 10 m/s drawing 1 W -> 0.1 J/m;
UGV 5 m/s; recharge 100 s; battery 1000 J (10 km of flight).
"""
from coroute_ros.planners.greedy_construct import construct
from coroute_ros.problem.instance import Instance, MissionState, UavState, UgvState
from coroute_ros.simulation.simulator import simulate

PARAMS = {"uav_speed": 10.0, "ugv_speed": 5.0, "uav_battery_j": 1000.0, "uav_power_w": 1.0, "recharge_s": 100.0}


def tiny_doc(aerial=((0.0, 3000.0),), uavs=("uav0",), ugvs=("ugv0",), params=None, state=None):
    tasks = [{"id": "g0", "kind": "ground", "road_node": 0},
             {"id": "g1", "kind": "ground", "road_node": 2}]
    tasks += [{"id": f"a{i}", "kind": "aerial", "x": x, "y": y} for i, (x, y) in enumerate(aerial)]
    return {
        "schema": "coroute.instance/1", "name": "tiny", "frame_id": "map",
        "params": {**PARAMS, **(params or {})},
        "roads": {"nodes": [[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]], "edges": [[0, 1], [1, 2]]},
        "tasks": tasks, "depot": "g0",
        "team": {"uavs": list(uavs), "ugvs": list(ugvs)}, "state": state,
    }


def tiny_instance(**kw) -> Instance:
    return Instance.from_dict(tiny_doc(**kw))


def plan_doc(uavs, ugvs, mission_time_s=None):
    return {"schema": "coroute.plan/1", "instance": "tiny", "planner": {}, "mission_time_s": mission_time_s,
            "uavs": uavs, "ugvs": ugvs}


def frozen_mid_mission(inst: Instance, cut: float):
    """Run greedy-construct, freeze every agent where it is at fraction `cut` of the mission, and
    return (the instance with that mid-mission `state`, the freeze time)."""
    result = simulate(inst, construct(inst).to_plan({}))
    t_cut = cut * result.mission_time_s
    visited, uav_states, ugv_states = {inst.depot}, {}, {}
    for name in inst.team.uavs:
        at, ready, battery = inst.depot, 0.0, inst.params.uav_battery_j
        for timing in result.timelines[name]:
            if timing.arrive_s > t_cut:
                break
            visited.add(timing.point)
            at = timing.point
            if timing.action == "recharge":
                ready, battery = timing.end_s, inst.params.uav_battery_j
            else:
                ready, battery = timing.arrive_s, timing.battery_j
        uav_states[name] = UavState(at, max(ready, 0.0), battery)
    for name in inst.team.ugvs:
        node, ready = inst.task(inst.depot).road_node, 0.0
        for timing in result.timelines[name]:
            if timing.start_s > t_cut:
                break
            node, ready = timing.road_path[-1], timing.end_s
        ugv_states[name] = UgvState(node, ready)
    return inst.with_state(MissionState(t_cut, frozenset(visited), uav_states, ugv_states)), t_cut
