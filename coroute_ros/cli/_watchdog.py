"""A deadline for the ROS subcommands: the middleware (discovery, node teardown) can block inside C
code, and a command given --timeout must still end, with one line saying what it was stuck on.

Two layers, because a C call may or may not hold the GIL while it blocks:
- a Python timer thread prints the line and exits with the command's code (the GIL is free, as it
  is while rclpy waits);
- faulthandler's own C thread ends the process HARD_STOP_AFTER_S later if that timer could not run,
  writing every thread's stack to stderr (the only way to learn where such a hang was).
"""
from __future__ import annotations

import faulthandler
import os
import sys
import threading

HARD_STOP_AFTER_S = 10.0  # after the deadline, for a hang that holds the GIL


class Watchdog:
    def __init__(self, command: str):
        self.command = command
        self.doing = "starting up"  # the step under way, for the message; the caller keeps it current
        self._timer = None
        self._hard = False

    def arm(self, seconds: float, code: int = 2, answered: bool = False, hard_after: float | None = None):
        """From now, end the process after `seconds` with exit status `code` (`answered`: the command
        has printed its answer, so the message is only a warning); if the GIL is held then, end it
        `hard_after` (HARD_STOP_AFTER_S) later, with exit status 1."""
        self.disarm()
        self._timer = threading.Timer(seconds, self._fire, args=(seconds, code, answered))
        self._timer.daemon = True
        self._timer.start()
        hard_after = HARD_STOP_AFTER_S if hard_after is None else hard_after
        faulthandler.dump_traceback_later(seconds + hard_after, exit=True, file=sys.__stderr__)
        self._hard = True

    def disarm(self):
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if self._hard:
            faulthandler.cancel_dump_traceback_later()
            self._hard = False

    def _fire(self, seconds, code, answered):
        kind, outcome = ("warning", "exited anyway") if answered else ("error", "gave up")
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        print(f"{self.command}: {kind}: the ROS middleware was still {self.doing} after {seconds:.0f} s; {outcome} "
              "(PYTHONFAULTHANDLER=1 shows where)", file=sys.stderr)
        if faulthandler.is_enabled():
            faulthandler.dump_traceback(file=sys.__stderr__, all_threads=True)
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
