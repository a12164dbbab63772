"""The planner-fleet link without ROS (coroute_ros/mission/link.py): events are kept until
acknowledged and processed once, in order, across restarts of either side."""
from coroute_ros.mission.link import EventInbox, EventOutbox, sync_message


def test_events_are_sent_again_until_acknowledged():
    out = EventOutbox(run="r1", resend_s=0.5)
    a, b = out.add({"type": "visit", "point": "a1"}), out.add({"type": "visit", "point": "a2"})
    assert (a["seq"], b["seq"]) == (1, 2) and a["oldest"] == 1 and a["run"] == "r1"
    out.sent_now(10.0)
    assert out.due(10.2) == []  # sent just now
    assert [e["seq"] for e in out.due(10.6)] == [1, 2]  # no ack yet: both again, in order
    out.ack("r1", 1)
    assert [e["seq"] for e in out.due(11.2)] == [2]
    out.ack("other-run", 2)  # an ack for another fleet run changes nothing
    assert [e["seq"] for e in out.due(11.8)] == [2]
    out.ack("r1", 2)
    assert out.due(12.4) == [] and out.unacked == []


def test_the_inbox_processes_each_event_once_and_in_order():
    inbox = EventInbox()
    ev = lambda seq, oldest=1, run="r1": {"run": run, "seq": seq, "oldest": oldest}  # noqa: E731
    assert inbox.accept(ev(1)) and inbox.accept(ev(2))
    assert not inbox.accept(ev(2))  # a repeat
    assert not inbox.accept(ev(4))  # after a gap: it comes again once 3 is in
    assert inbox.accept(ev(3)) and inbox.accept(ev(4)) and inbox.acked == 4
    # a new fleet run (no state file) is taken up from its oldest kept event
    assert not inbox.accept(ev(2, 1, "r2")) and inbox.accept(ev(1, 1, "r2")) and inbox.run == "r2"
    # the fleet dropped events it kept too long: the planner goes on from the oldest it still has
    assert not inbox.accept(ev(9, 7, "r2")) and inbox.accept(ev(7, 7, "r2")) and inbox.acked == 7
    assert not inbox.accept({"run": "r2", "seq": True}) and not inbox.accept({"run": "r2", "seq": "8"})


def test_both_sides_resume_from_their_saved_state():
    out = EventOutbox(run="r1")
    for p in ("a1", "a2", "a3"):
        out.add({"type": "visit", "point": p})
    out.ack("r1", 1)
    again = EventOutbox.from_dict(out.to_dict())  # the fleet restarted from its state file
    assert again.run == "r1" and [e["seq"] for e in again.due(0.0)] == [2, 3]
    assert again.add({"type": "visit"})["seq"] == 4
    inbox = EventInbox(run="r1", acked=2)
    resumed = EventInbox.from_dict(inbox.to_dict())  # the planner restarted from its state file
    assert not resumed.accept({"run": "r1", "seq": 2, "oldest": 2}) and resumed.accept({"run": "r1", "seq": 3})


def test_the_sync_message_holds_the_planners_whole_word():
    inbox = EventInbox(run="r1", acked=5)
    d = sync_message(3, inbox, {"event": 5, "hold_s": 100.0, "revision": 2}, {"t": 100.0, "revision": 2},
                     1, None, "p1")
    assert d == {"seq": 3, "planner": "p1", "run": "r1", "acked": 5,
                 "answer": {"event": 5, "hold_s": 100.0, "revision": 2}, "hold": {"t": 100.0, "revision": 2},
                 "revision": 1, "verdict": None}
