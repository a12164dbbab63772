"""DistributedDataParallel: two gloo processes on loopback train a couple of tiny steps in lockstep."""
import os
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # tens of seconds

torch = pytest.importorskip("torch")

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = textwrap.dedent("""
    import os, sys, torch
    torch.set_num_threads(1)
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.train import TrainConfig, Trainer
    env = CorouteEnv()
    cfg = TrainConfig(out={out!r}, steps=2, epoch_steps=1, samples=2, batch_nodes=7 * 2 * 3,
                      sizes=((4, 3),), size_weights=(1.0,), teams=((1, 1),), team_weights=(1.0,),
                      warmup_steps=0, val_per_config=2, val_configs=((4, 3, 1, 1),), progress=False,
                      threads=1, device="cpu", model=dict(d=16, heads=2, layers=1, ff=32))
    t = Trainer(cfg, env)
    assert t.world == 2, t.world
    out = t.run()
    rank = int(os.environ["RANK"])
    torch.save({{k: v.detach() for k, v in t.policy.named_parameters()}}, os.path.join({out!r}, f"rank{{rank}}.pt"))
    import torch.distributed as dist
    dist.barrier()
    dist.destroy_process_group()
    print("rank", rank, "done", out["step"], out["instances"])
""")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_ddp_two_processes_gloo(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    script = tmp_path / "ddp_train.py"
    script.write_text(SCRIPT.format(out=str(out)))
    env = dict(os.environ, MASTER_ADDR="127.0.0.1", OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT),
               GLOO_SOCKET_IFNAME="lo")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_addr", "127.0.0.1",
           "--master_port", str(free_port()), str(script)]
    proc = subprocess.run(cmd, cwd=str(ROOT), env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    # (the ranks' stdout lines may interleave; their weight files say both finished)
    assert (out / "rank0.pt").exists() and (out / "rank1.pt").exists()
    a = torch.load(out / "rank0.pt")
    b = torch.load(out / "rank1.pt")
    for k in a:  # gradients were all-reduced: both replicas hold the same weights (BN running stats may differ)
        assert torch.allclose(a[k].float(), b[k].float(), atol=1e-6), k
    assert (out / "last.pt").exists()
    ck = torch.load(out / "last.pt", weights_only=False)
    assert ck["step"] == 2 and ck["instances"] == 3 * 2 * 2  # 3 instances x 2 ranks x 2 steps
