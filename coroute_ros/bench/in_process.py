"""A mission in one process: the planner node's coordinator (mission/coordinator.py) and the mock
fleet's body (mission/simulated_fleet.py), joined as the two nodes join them over DDS (numbered events,
acknowledgements, a hold until the replan lands) but with no DDS between them, so hundreds of
missions fit in minutes. The disturbance sweep and the soak drive missions through it.
"""
from __future__ import annotations

import time

from ..mission.coordinator import MissionCoordinator, Outbox
from ..mission.simulated_fleet import Fleet
from ..mission.link import EventOutbox


class InProcessMission:
    """`coordinator` planned with `plan_fn(instance, seconds) -> (plan, method)` (None: its
    settings' method), flown by a simulated fleet in `world` (mission/disturbance.World; None:
    the model). `observe(event)` sees every fleet event before the coordinator does."""

    def __init__(self, coordinator: MissionCoordinator, plan_fn=None, world=None, observe=None):
        self.coord = coordinator
        self.plan_fn = plan_fn
        self.observe = observe
        for job in coordinator.start().jobs:
            coordinator.run_job(job, plan_fn)
        cur = coordinator.model.current
        self.fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed, world=world)
        self.link = EventOutbox()  # numbers the fleet's events, as the mock fleet node does

    def tell(self, events) -> Outbox:
        """The fleet's events to the coordinator, acknowledged as the planner node's timer does."""
        out = Outbox()
        for e in events:
            if self.observe is not None:
                self.observe(e)
            out.extend(self.coord.on_event(self.link.add(e.to_dict())))
        out.extend(self.coord.flush_acks())
        for sync in out.syncs:
            self.link.ack(sync["run"], sync["acked"])
        return out

    def look(self) -> Outbox:
        """The coordinator reads the fleet's state (its watch looks) and ticks, as at a node's timer."""
        out = self.coord.on_fleet_state(self.fleet.state_report(hidden=self.dead()))
        out.extend(self.coord.tick())
        return out

    def dead(self) -> set:
        return {name for name, a in self.fleet.agents.items() if a.dead}

    def replan(self, job):
        """Run the coordinator's replan `job` and hand its revision to the fleet, which flies on to
        the job's horizon first (it was held there): (the job's outbox, wall seconds, the fleet's
        problems with the revision, the outbox of the events flown meanwhile: they may start the
        next replan). No revision (refused): the fleet keeps the plan it has."""
        start = time.perf_counter()
        done = self.coord.run_job(job, self.plan_fn)
        seconds = time.perf_counter() - start
        meanwhile = Outbox()
        if not done.plans:
            return done, seconds, None, meanwhile
        rev = done.plans[-1].revision
        f = self.fleet
        while f.next_event_time() is not None and f.next_event_time() < job.horizon_s - 1e-3:
            meanwhile.extend(self.tell(f.advance(job.horizon_s, before=True)))
        return done, seconds, f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number), meanwhile

    def run_jobs(self, jobs):
        """Run replan `jobs` and every replan they lead to, in order, as the planner node's worker
        does: yields (job, its outbox, wall seconds, the fleet's problems with its revision)."""
        queue = list(jobs)
        while queue:
            job = queue.pop(0)
            done, seconds, problems, meanwhile = self.replan(job)
            queue.extend(meanwhile.jobs)
            yield job, done, seconds, problems
