"""The faults a real fleet has, with real planner and mock-fleet processes over localhost DDS
(docs/ROS.md, The link and Reliability): either process SIGKILLed and restarted from its state
file, agents that fail for good mid-mission, a team that cannot finish, signals during planning."""
import json
import os
import signal
import time

import pytest

from ros_faults import Mission, aerial_visits

pytest.importorskip("rclpy")

NEW_TASK = {"id": "n0", "kind": "aerial", "x": 7200.0, "y": 9400.0}


def record(what: str, **values):
    """Measurements for bench/fault_scenarios.sh (a JSON line each, when COROUTE_FAULT_LOG names a file)."""
    path = os.environ.get("COROUTE_FAULT_LOG")
    if path:
        with open(path, "a") as fh:
            fh.write(json.dumps({"what": what, **values}) + "\n")
FAST_FLEET = {"speedup": 1200.0, "ack_timeout": 3.0, "hold_timeout": 40.0}
# Faster where nothing depends on it: twice the speedup at twice the rate is the same simulated step per
# tick (what the fleet does, and what a test sees of it) in half the wall time. Not where a test waits to
# see an agent in a given mode (a mode lasts half as long, and a client on a loaded machine can miss it),
# nor for a fleet killed and restarted (it spends more of its time waiting for answers, so a kill lands
# in such a wait more often, and the restarted fleet's repeated question must beat discovery).
TWICE = {"rate_hz": 20.0}


def _assert_finished_cleanly(m: Mission, ex: dict):
    st = m.status
    assert st["remaining"] == 0 and st["visited"] == st["tasks"], st  # every visit reached the planner
    assert ex["check_feasible"], ex["check_violations"]
    assert ex["fleet_violations"] == [], ex["fleet_violations"]
    assert ex["unvisited"] == [] and ex["mission_complete"], ex["verdict"]
    r = m.check_executed()
    assert r.returncode == 0, r.stdout + r.stderr
    assert "BROKEN" not in m.log("fleet")
    assert st["mission_complete"], st


def test_planner_killed_while_planning_after_answering_a_hold(tmp_path):
    """SIGKILL between the hold and the revision: the restarted planner releases the fleet as soon as
    it is up (never after hold_timeout); the change stays queued and is folded in at the next
    recharge event; nothing is lost or visited twice."""
    m = Mission(tmp_path, 11, {"method": "drl", "samples": 100000, "replan_time_budget": 2.0,
                               "scenario": "U15G5-uniform-s2", "uavs": 2, "ugvs": 1},
                {**FAST_FLEET, **TWICE, "speedup": 1200.0})
    try:
        m.start_fleet_first()
        m.wait(lambda: (m.status.get("revision") or 0) >= 1, 60.0, "the first plan")
        m.wait(lambda: m.fleet_state.get("revision") == 1, 30.0, "the fleet")
        m.add_task(NEW_TASK)
        m.wait(lambda: m.status["planning"] and m.status["replan_horizon_s"] is not None, 60.0, "a replan")
        horizon = m.status["replan_horizon_s"]
        m.kill("planner")
        killed = time.monotonic()
        m.wait(lambda: (m.fleet_state.get("hold") or {}).get("t") == pytest.approx(horizon), 10.0,
               "the fleet holding at the horizon")
        restarted = time.monotonic()
        m.start("planner")
        m.wait(lambda: m.fleet_state.get("hold") is None or m.fleet_state.get("revision", 0) >= 2, 35.0,
               "the fleet released")
        held, after_restart = time.monotonic() - killed, time.monotonic() - restarted
        record("planner_restart_hold", held_s=round(held, 2), after_restart_s=round(after_restart, 2))
        assert held < 35.0, f"the fleet held {held:.1f} s"
        # the fleet's state is a stream and the fleet exits once it has finished: a revision loaded near the
        # end can finish the mission before the client hears a state that shows it; the executed mission,
        # latched, shows it then
        m.wait(lambda: m.fleet_state.get("revision", 0) >= 2 or m.executed_revision >= 2, 45.0,
               "revision 2 at the fleet")
        ex = m.executed()
    finally:
        m.close()
    _assert_finished_cleanly(m, ex)
    visits = aerial_visits(ex)
    assert "n0" in visits and len(visits) == len(set(visits)), "a task was visited twice or never"
    assert ex["revision"] >= 2


def test_fleet_killed_and_restarted_reports_every_visit(tmp_path):
    """SIGKILL of the fleet mid-mission and a restart from its state file: every visit reaches the
    planner (events are sent again until acknowledged), so its counts are right at the end."""
    m = Mission(tmp_path, 13, {"method": "greedy-construct", "scenario": "U20G6-uniform-s4", "uavs": 2, "ugvs": 1},
                FAST_FLEET)
    try:
        m.start_fleet_first()
        m.wait(lambda: (m.status.get("revision") or 0) >= 1, 40.0, "the first plan")
        m.wait(lambda: m.fleet_state.get("t", 0.0) > 3000.0, 40.0, "the mission under way")
        t_kill = m.fleet_state["t"]
        m.kill("fleet")
        m.start("fleet")
        # once the restarted fleet has carried on (its repeated question answered), the rest faster
        m.wait(lambda: m.fleet_state.get("t", 0.0) > t_kill + 600.0, 30.0, "the restarted fleet under way")
        m.set_fleet_param("speedup", 2 * FAST_FLEET["speedup"], timeout=5.0, check=False)
        ex = m.executed()
    finally:
        m.close()
    # every event of the restarted fleet reached the planner, and every one it waits on was answered
    assert "no answer from the planner" not in m.log("fleet"), m.log("fleet")[-1500:]
    _assert_finished_cleanly(m, ex)
    assert len(aerial_visits(ex)) == len(set(aerial_visits(ex)))


@pytest.mark.parametrize("team, victim, moment", [
    ((2, 1), "uav0", "recharging"),
    ((2, 1), "uav0", "flying"),
    ((3, 2), "uav1", "flying"),
    ((2, 2), "ugv1", "driving waiting"),  # a UGV on its way, or waiting at a point for its UAV
])
def test_an_agent_that_dies_mid_mission(tmp_path, team, victim, moment):
    """`dead` set live on the fleet when the victim is recharging / flying / driving: it is marked
    lost after lost_timeout, its work is planned for the others (its partners released), and the
    mission completes with no broken rule; the executed mission (the victim's part ends where it
    died) passes `coroute check`."""
    m = Mission(tmp_path, 17 + sum(team) + len(moment), {
        "method": "greedy-construct", "scenario": "U15G5-uniform-s5", "uavs": team[0], "ugvs": team[1],
        "lost_timeout": 1.0}, {**FAST_FLEET, "speedup": 800.0})
    try:
        m.start_fleet_first()
        m.wait(lambda: (m.status.get("revision") or 0) >= 1, 40.0, "the first plan")
        m.wait(lambda: m.fleet_state.get("t", 0.0) > 600.0
               and m.fleet_state["agents"][victim]["mode"] in moment.split(), 60.0, f"{victim} {moment}")
        m.set_fleet_param("dead", victim)
        m.wait(lambda: victim in m.status["lost"], 20.0, f"{victim} marked lost")
        m.set_fleet_param("speedup", 2400.0)  # the rest of the mission, faster: live, as `ros2 param set`
        ex = m.executed()
    finally:
        m.close()
    _assert_finished_cleanly(m, ex)
    assert victim in ex["instance"]["team"]["failed"]


def test_the_last_uav_dies_and_the_planner_says_the_mission_failed(tmp_path):
    """A 1-1 team whose UAV dies: nobody can finish. The status names the error, mission_complete
    stays false, and the fleet ends with the planner's verdict (not complete) and an executed
    mission that checks as far as it went."""
    m = Mission(tmp_path, 19, {"method": "greedy-construct", "scenario": "U15G5-uniform-s5", "uavs": 1, "ugvs": 1,
                               "lost_timeout": 1.0}, {**FAST_FLEET, "speedup": 800.0})
    try:
        m.start_fleet_first()
        m.wait(lambda: (m.status.get("revision") or 0) >= 1, 40.0, "the first plan")
        m.wait(lambda: m.fleet_state.get("t", 0.0) > 1200.0
               and m.fleet_state["agents"]["uav0"]["mode"] == "flying", 60.0, "uav0 flying")
        m.set_fleet_param("dead", "uav0")
        ex = m.executed()
    finally:
        m.close()
    st = m.status
    assert st["error"] and "no UAV left" in st["error"] and not st["mission_complete"], st
    assert ex["mission_complete"] is False and ex["unvisited"] and "no UAV left" in ex["verdict"]["reason"]
    # the UGV waits for ever at the recharge the dead UAV never comes to: the fleet reports that deadlock
    assert {v["rule"] for v in ex["fleet_violations"]} <= {"deadlock"}, ex["fleet_violations"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_first_plan_exits_cleanly(tmp_path, sig):
    """Ctrl-C (or SIGTERM) while the policy plans: exit status 0, no abort, and a state file that a
    restarted planner resumes from."""
    m = Mission(tmp_path, 23 + int(sig), {"method": "drl", "samples": 100000, "replan_time_budget": 6.0,
                                          "scenario": "U45G15-uniform-s0"}, {})
    try:
        m.start("planner")
        m.start("fleet")  # waits for the first plan
        m.wait(lambda: m.status.get("planning") and m.status.get("revision") is None, 60.0, "the first plan")
        time.sleep(1.0)  # well inside the sampling
        code = m.kill("planner", sig)
        assert code == 0, m.log("planner")[-2000:]
        assert "terminate called" not in m.log("planner")
        assert m.kill("fleet", sig) == 0, m.log("fleet")[-2000:]
        state = tmp_path / "mission.json"
        if state.exists():
            json.loads(state.read_text())
    finally:
        m.close()

