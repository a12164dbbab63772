"""Stopping the node processes an end-to-end test started, whatever state they are in."""
import subprocess


def stop_processes(procs, logs=()) -> None:
    """SIGTERM the processes still running, wait up to 10 s each (then SIGKILL), close the logs."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
    for f in logs:
        f.close()
