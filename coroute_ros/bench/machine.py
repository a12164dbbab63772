"""Where and how a benchmark ran: one JSON line per `coroute bench` run in OUT/runs.jsonl.

Every row of OUT/results.csv names its run (the `run` column), so a figure taken from the CSV can
say which code, command and machine gave it: the CPU model, the cores, the torch threads a plan used,
the worker processes and the load average. Absolute times are only comparable within one run.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

RUNS_NAME = "runs.jsonl"


def cpu_model() -> str:
    """The CPU's model name (/proc/cpuinfo, else the platform's word for it)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown CPU"


def _git(*args) -> str:
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True, timeout=10,
                             cwd=Path(__file__).resolve().parents[2])
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def torch_threads() -> int | None:
    """torch.get_num_threads() of this process, if torch is loaded (a plan sets it; see
    learning/planner.py `_set_threads`)."""
    torch = sys.modules.get("torch")
    return torch.get_num_threads() if torch is not None else None


def machine(jobs: int) -> dict:
    try:
        load = round(os.getloadavg()[0], 2)
    except OSError:
        load = None
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "jobs": jobs, "torch_threads": None,
            "load_avg_start": load, "python": platform.python_version()}


def start_run(out_dir, command: str, jobs: int) -> dict:
    """A new run record (not yet written): its id is the UTC time it started."""
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    if os.environ.get("COROUTE_TORCH_THREADS"):  # what the learned planners use (learning/planner.py)
        command = f"COROUTE_TORCH_THREADS={os.environ['COROUTE_TORCH_THREADS']} {command}"
    commit = _git("rev-parse", "--short", "HEAD")
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no", "--", "coroute_ros", "models"))
    return {"run": stamp, "date": stamp[:10], "commit": commit, "dirty": dirty, "command": command,
            "machine": machine(jobs)}


def write_run(out_dir, record: dict) -> None:
    """Add or replace (same id) a run record in OUT/runs.jsonl."""
    path = Path(out_dir) / RUNS_NAME
    runs = [r for r in read_runs(out_dir).values() if r["run"] != record["run"]] + [record]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in runs))


def read_runs(out_dir) -> dict:
    """run id -> record, in the order written."""
    path = Path(out_dir) / RUNS_NAME
    if not path.exists():
        return {}
    runs = {}
    for line in path.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            runs[r["run"]] = r
    return runs


def describe(record: dict) -> str:
    """'AMD EPYC, 2 cores, 1 torch thread, 1 job' (what is known of a run's machine)."""
    m = record.get("machine") or {}
    parts = [m.get("cpu") or "a machine whose CPU model was not recorded"]
    if m.get("cores"):
        parts.append(f"{m['cores']} cores")
    t = m.get("torch_threads")
    if t:
        parts.append(f"{t} torch thread{'s' if t != 1 else ''}" + (" per job" if (m.get("jobs") or 1) > 1 else ""))
    if m.get("jobs"):
        parts.append(f"{m['jobs']} job{'s' if m['jobs'] != 1 else ''}")
    if m.get("load_avg_start") is not None:
        parts.append(f"load average {m['load_avg_start']} at the start")
    if m.get("note"):
        parts.append(m["note"])
    return ", ".join(parts)


def times_known(record: dict | None) -> bool:
    """Whether a run's absolute times may be quoted: only with the CPU model it ran on."""
    return bool(record and (record.get("machine") or {}).get("cpu"))
