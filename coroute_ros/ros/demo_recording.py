"""The demo's mission bag: `coroute record` as a child process, started before the planner and
stopped (SIGINT: the bag is closed complete) once the executed mission is in."""
from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from pathlib import Path


class DemoRecording:
    def __init__(self, out: Path, env: dict, namespace: str = "/"):
        self.bag = out / "mission_bag"
        if self.bag.exists():  # the demo rewrites its --out folder, the bag with it
            shutil.rmtree(self.bag)
        self._log = open(out / "recorder.log", "w")
        self._proc = subprocess.Popen([sys.executable, "-m", "coroute_ros", "record", "--out", str(self.bag),
                                       "--namespace", namespace], env=env, stdout=self._log, stderr=subprocess.STDOUT)
        self.result = None

    def stop(self, timeout_s: float = 15.0) -> dict:
        """Stop and say what is in the bag: {"bag", "ok", "messages", "topics"} (once; later calls repeat it)."""
        if self.result is not None:
            return self.result
        if self._proc.poll() is None:
            self._proc.send_signal(signal.SIGINT)
        try:
            rc = self._proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            rc = None
        self._log.close()
        self.result = {"bag": str(self.bag), "ok": rc == 0, "messages": None, "topics": None}
        meta = self.bag / "metadata.yaml"
        if rc == 0 and meta.is_file():
            import yaml
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            self.result.update(messages=info["message_count"], topics=len(info["topics_with_message_count"]))
        return self.result
