"""Stopping the node processes that the demo, the soak bench and the end-to-end tests start."""
from __future__ import annotations

import subprocess


def stop_processes(procs, logs=(), grace_s: float = 10.0) -> None:
    """SIGTERM the processes still running, wait up to `grace_s` each (then SIGKILL), close the logs."""
    procs = [p for p in procs if p is not None]
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(grace_s)
        except subprocess.TimeoutExpired:
            p.kill()
    for f in logs:
        f.close()
