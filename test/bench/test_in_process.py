"""bench/in_process.py, the harness the disturbance sweep and the soak fly missions through: a
replan that an event flown while the fleet catches up to a horizon starts is run, as the planner
node's worker runs it (it was dropped, and the mission sat with the coordinator planning for ever)."""
from types import SimpleNamespace

from coroute_ros.bench.in_process import InProcessMission
from coroute_ros.mission.coordinator import Outbox, ReplanJob
from coroute_ros.mission.link import EventOutbox


class FakeFleet:
    """Two events before the first job's horizon; the second starts another replan."""

    def __init__(self):
        self.pending = [10.0, 20.0]
        self.loaded = []

    def next_event_time(self):
        return self.pending[0] if self.pending else None

    def advance(self, t, before=False):
        t0 = self.pending.pop(0)
        return [SimpleNamespace(t=t0, to_dict=lambda t0=t0: {"t": t0, "type": "visit"})]

    def load(self, instance, plan, effective_s, committed, number):
        self.loaded.append(number)
        return []


class FakeCoordinator:
    def __init__(self):
        self.ran = []

    def run_job(self, job, plan_fn=None):
        self.ran.append(job.reason)
        rev = SimpleNamespace(instance=None, plan=None, effective_s=job.horizon_s, committed={}, number=len(self.ran))
        return Outbox(plans=[SimpleNamespace(revision=rev)])

    def on_event(self, ev):
        out = Outbox()
        if ev["t"] == 20.0:
            out.jobs.append(ReplanJob("replan", 40.0, "an event flown meanwhile"))
        return out

    def flush_acks(self):
        return Outbox()


def test_a_replan_started_while_the_fleet_catches_up_is_run():
    mission = InProcessMission.__new__(InProcessMission)
    mission.coord, mission.plan_fn, mission.observe = FakeCoordinator(), None, None
    mission.fleet, mission.link = FakeFleet(), EventOutbox()
    ran = [job.reason for job, done, _, problems in mission.run_jobs([ReplanJob("replan", 30.0, "first")])]
    assert ran == ["first", "an event flown meanwhile"]
    assert mission.fleet.loaded == [1, 2]
