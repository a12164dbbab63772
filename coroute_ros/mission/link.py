"""The planner-fleet link without fire-and-forget (docs/ROS.md, *The link*), with no ROS in it.

Two rules make every message survive a peer that starts late or restarts:
- What the planner tells the fleet is *state*, not a stream of commands: one latched message
  (`sync_message`) that always holds the whole of it (events processed, the answer to the event
  the fleet waits on, the hold it wants, the revision it has published, its verdict on the
  mission). A peer that (re)connects gets the latest one; sending it twice changes nothing.
- What the fleet tells the planner is a numbered event log (`EventOutbox`): each event is kept
  and sent again until the planner's sync says it is processed (`acked`); the planner processes
  events strictly in order, each once (`EventInbox`), so a repeat or a gap is harmless.
Both ends persist their side (the fleet its outbox, the planner its inbox and sync) with their
state files, so a SIGKILL loses nothing that the peer was told.
"""
from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass, field

OUTBOX_KEEP = 5000  # events kept unacknowledged at most (a planner down for long: fleet state fills the gap)


def new_run_id() -> str:
    """Names one run of a node: a fleet's is kept across restarts through its state file (event
    numbers are per run); a planner's names the request ids it assigns."""
    return f"{os.getpid()}-{uuid.uuid4().hex[:8]}"


@dataclass
class EventOutbox:
    """The fleet's numbered events, kept until the planner acknowledges them."""

    run: str = field(default_factory=new_run_id)
    seq: int = 0  # of the last event added
    unacked: list = field(default_factory=list)  # event dicts, seq ascending
    resend_s: float = 0.5
    _sent_at: float = -1e18

    def add(self, event: dict) -> dict:
        """Number `event`, keep it, and return it as sent."""
        self.seq += 1
        self.unacked.append({"run": self.run, "seq": self.seq, **event})
        del self.unacked[:-OUTBOX_KEEP]
        return self._stamped(self.unacked[-1])

    def _stamped(self, e: dict) -> dict:
        # `oldest`: where a planner that has heard nothing of this run (or lost track) starts
        return {**e, "oldest": self.unacked[0]["seq"] if self.unacked else e["seq"]}

    def ack(self, run, acked) -> None:
        if run == self.run and isinstance(acked, int):
            self.unacked = [e for e in self.unacked if e["seq"] > acked]

    def due(self, now: float | None = None) -> list:
        """Every unacknowledged event, once each `resend_s` (first call: at once)."""
        now = time.monotonic() if now is None else now
        if not self.unacked or now - self._sent_at < self.resend_s:
            return []
        self._sent_at = now
        return [self._stamped(e) for e in self.unacked]

    def sent_now(self, now: float | None = None) -> None:
        """A fresh event went out: the next resend waits a full period."""
        self._sent_at = time.monotonic() if now is None else now

    def to_dict(self) -> dict:
        return {"run": self.run, "seq": self.seq, "unacked": list(self.unacked)}

    @classmethod
    def from_dict(cls, d: dict) -> "EventOutbox":
        return cls(str(d["run"]), int(d["seq"]), [dict(e) for e in d.get("unacked", [])])


@dataclass
class EventInbox:
    """The planner's side of the event log: which event comes next."""

    run: str | None = None
    acked: int = 0  # every event of `run` up to this seq is processed

    def accept(self, event: dict) -> bool:
        """True if `event` is the next one to process (and count it processed); False for a repeat
        or an event after a gap (it comes again, in order). A new fleet run starts over from its
        oldest kept event, and so does a run whose next event the fleet no longer keeps."""
        run, seq, oldest = event.get("run"), event.get("seq"), event.get("oldest", 1)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in (seq, oldest)):
            return False
        if run != self.run or self.acked + 1 < oldest:
            if seq != oldest:
                return False
            self.run, self.acked = run, seq - 1
        if seq != self.acked + 1:
            return False
        self.acked = seq
        return True

    def to_dict(self) -> dict:
        return {"run": self.run, "acked": self.acked}

    @classmethod
    def from_dict(cls, d: dict | None) -> "EventInbox":
        d = d or {}
        return cls(d.get("run"), int(d.get("acked", 0)))


def sync_message(seq: int, inbox: EventInbox, answer: dict | None, hold: dict | None, revision: int | None,
                 verdict: dict | None, planner_run: str) -> dict:
    """The planner's whole word to the fleet, latched: `hold` {t, revision, reason} while a replan the
    fleet must wait for is under way; `revision` the latest one published; `verdict` set once the
    planner has decided the mission is over ({"complete": bool, "reason": ...})."""
    return {"seq": seq, "planner": planner_run, "run": inbox.run, "acked": inbox.acked, "answer": answer,
            "hold": hold, "revision": revision, "verdict": verdict}
