"""The planner node answers messages while a plan is being computed (planning is off the executor
thread), refuses replans it must not publish, and keeps the changes queued: in-process, over DDS on
localhost."""
import json
import threading

import pytest

rclpy = pytest.importorskip("rclpy")

from ros_in_process import planner_in_process  # noqa: E402

SCENARIO = {"scenario": "U15G5-uniform-s1"}


def test_messages_are_answered_while_planning(monkeypatch):
    from coroute_ros.methods import registry
    from coroute_ros.planners.greedy_construct import plan_greedy_construct

    release, started = threading.Event(), threading.Event()

    def slow(inst, **_):
        started.set()
        assert release.wait(30.0)
        return plan_greedy_construct(inst)

    monkeypatch.setattr(registry, "get_planner", lambda method: slow if method == "slow" else plan_greedy_construct)
    monkeypatch.setattr(registry, "available_methods", lambda: ["slow", "greedy-construct"])
    with planner_in_process(37, {"method": "slow", **SCENARIO}, "coroute_test_responsive") as (planner, client):
        try:
            assert started.wait(30.0)
            assert client.wait_for(lambda: client.pub_tasks.get_subscription_count() > 0 and client.status is not None,
                                   20.0)
            # while the plan is computed: a good message is queued, a bad one refused, and status says planning
            ok = client.send("tasks", json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial",
                                                                          "x": 7200.0, "y": 9400.0}]}), 20.0)
            bad = client.send("team", json.dumps({"op": "set", "uavs": [], "ugvs": ["ugv0"]}), 20.0)
            assert ok["accepted"] is True and bad["accepted"] is False
            assert bad["status"]["planning"] is True and bad["status"]["revision"] is None
            assert bad["status"]["pending_changes"] == 1
            release.set()
            assert client.wait_for(lambda: client.status["revision"] == 1 and not client.status["planning"], 30.0)
            assert client.status["method_in_use"] == "slow"
        finally:
            release.set()  # the planner's worker must not stay blocked through the teardown


def test_replan_with_no_feasible_plan_is_refused_and_keeps_the_changes(monkeypatch):
    """A recharge event with a change queued: the planner answers with a hold, every planner returns
    an infeasible plan, so the old plan stays, the fleet is released, the change stays queued and
    the status says why."""
    from std_msgs.msg import String

    from coroute_ros.methods import registry
    from coroute_ros.planners.greedy_construct import plan_greedy_construct
    from coroute_ros.ros import interfaces
    from coroute_ros.simulation.plan import Plan

    broken = {"on": False}

    def planner(inst, **_):
        return Plan(inst.name, {}, {}) if broken["on"] else plan_greedy_construct(inst)

    from coroute_ros.mission import coordinator

    monkeypatch.setattr(registry, "get_planner", lambda method: planner)
    monkeypatch.setattr(coordinator, "fallback_plan", planner)  # the coordinator's own second try
    with planner_in_process(53, {"method": "greedy-construct", **SCENARIO}, "coroute_test_refused",
                            follow=(interfaces.STATUS, interfaces.SYNC)) as (node, client):
        events = client.create_publisher(String, interfaces.EVENTS, interfaces.RELIABLE)
        assert client.wait_for(lambda: client.status["revision"] == 1 and client.pub_tasks.get_subscription_count() > 0
                               and events.get_subscription_count() > 0, 20.0)
        ok = client.send("tasks", json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial",
                                                                      "x": 7200.0, "y": 9400.0}]}), 20.0)
        assert ok["accepted"]
        broken["on"] = True
        cur = node.model.current
        uav, ugv = "uav0", "ugv0"
        k = next(i for i, s in enumerate(cur.plan.uavs[uav]) if s.action == "recharge")
        t = cur.timelines[uav][k]
        events.publish(String(data=json.dumps({"run": "f1", "seq": 1, "type": "recharge_start", "t": t.start_s,
                                               "agent": uav, "ugv": ugv, "point": t.point, "end_s": t.end_s})))
        # the latched sync: first the hold for revision 2, then no hold with revision 1 still current (released)
        assert client.wait_for(lambda: any(m["hold"] is None and m["answer"] and m["revision"] == 1
                                           for m in client.received.get(interfaces.SYNC, [])), 20.0)
        acks = [m for m in client.received[interfaces.SYNC] if (m.get("answer") or {}).get("event") == 1]
        assert acks and acks[0]["answer"]["hold_s"] == pytest.approx(t.end_s) and acks[0]["answer"]["revision"] == 2
        assert acks[0]["hold"]["t"] == pytest.approx(t.end_s) and acks[0]["acked"] == 1
        assert client.wait_for(lambda: not client.status["planning"] and client.status["last_refusal"]
                               and client.status["last_refusal"]["topic"] == "replan", 20.0)
        st = client.status
        assert st["revision"] == 1 and st["pending_changes"] == 1
        assert "infeasible" in st["last_refusal"]["reason"]


def test_replan_is_dropped_when_the_fleet_went_past_the_horizon():
    """The fleet's state shows it beyond the replanning horizon without holding for the new
    revision (it could not hold, e.g. the planner had just restarted): publishing that plan would
    rewrite steps agents have already started, so it is dropped and the change stays queued; once
    the fleet reports the hold, the same change becomes revision 2."""
    from std_msgs.msg import String

    from coroute_ros.ros import interfaces

    with planner_in_process(71, {"method": "greedy-construct", **SCENARIO}, "coroute_test_past_horizon",
                            follow=(interfaces.STATUS, interfaces.SYNC)) as (node, client):
        events = client.create_publisher(String, interfaces.EVENTS, interfaces.RELIABLE)
        state = client.create_publisher(String, interfaces.FLEET_STATE, interfaces.STREAM)
        assert client.wait_for(lambda: client.status["revision"] == 1 and events.get_subscription_count() > 0
                               and state.get_subscription_count() > 0, 20.0)
        ok = client.send("tasks", json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial",
                                                                      "x": 7200.0, "y": 9400.0}]}), 20.0)
        assert ok["accepted"]
        cur = node.model.current
        k = next(i for i, s in enumerate(cur.plan.uavs["uav0"]) if s.action == "recharge")
        t = cur.timelines["uav0"][k]

        def fleet_at(t_s, hold):
            state.publish(String(data=json.dumps({"t": t_s, "revision": 1, "agents": {}, "hold": hold})))
            return node.coordinator.fleet_state.get("t") == t_s

        assert client.wait_for(lambda: fleet_at(t.end_s + 300.0, None), 10.0)
        events.publish(String(data=json.dumps({"run": "f1", "seq": 1, "type": "recharge_start", "t": t.start_s,
                                               "agent": "uav0", "ugv": "ugv0", "point": t.point, "end_s": t.end_s})))
        assert client.wait_for(lambda: any((m.get("answer") or {}).get("event") == 1
                                           for m in client.received.get(interfaces.SYNC, [])), 20.0)
        assert client.wait_for(lambda: not node.coordinator.planning, 20.0)  # set before the answer went out
        assert node.model.current.number == 1 and node.model.has_pending()

        assert client.wait_for(lambda: fleet_at(t.start_s + 1.0, {"t": t.end_s, "revision": 2}), 10.0)
        events.publish(String(data=json.dumps({"run": "f1", "seq": 2, "type": "recharge_start", "t": t.start_s + 1.0,
                                               "agent": "uav0", "ugv": "ugv0", "point": t.point, "end_s": t.end_s})))
        assert client.wait_for(lambda: client.status["revision"] == 2 and not client.status["planning"], 20.0)
        assert client.status["pending_changes"] == 0 and node.model.current.effective_s == pytest.approx(t.end_s)
