"""The mock fleet stopped by SIGTERM at a random moment of a mission, N times: how many exits are
not clean (exit status != 0). With rclpy's own signal handlers about 1 stop in 10 raced the
context's shutdown (RCLError "failed to initialize wait set" out of spin(), exit 1); the fleet
handles the signals itself, as the planner does, and this counts what is left.

Usage: PYTHONPATH=$PWD .venv/bin/python bench/fleet_signal_race.py --runs 20
"""
from __future__ import annotations

import argparse
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_faults import Mission  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    bad = 0
    for i in range(args.runs):
        m = Mission(Path(tempfile.mkdtemp()), 60 + i % 20, {"method": "greedy-construct",
                                                            "scenario": "U15G5-uniform-s0"},
                    {"speedup": 400.0})
        try:
            m.start("planner")
            m.start("fleet")
            time.sleep(rng.uniform(2.0, 6.0))
            code = m.kill("fleet", signal.SIGTERM)
            if code != 0:
                bad += 1
                print(f"run {i}: exit {code}: {m.log('fleet')[-300:]}", flush=True)
        finally:
            m.close()
    print(f"{bad} of {args.runs} stops not clean")
    return 0


if __name__ == "__main__":
    sys.exit(main())
