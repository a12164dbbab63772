"""The training loop: a few tiny steps, a checkpoint, resuming from it, both baselines, the t-test."""
import csv
import math

import pytest

torch = pytest.importorskip("torch")

from fake_env import FakeEnv  # noqa: E402

from coroute_ros.learning.paired_ttest import (  # noqa: E402
    one_sided_paired_ttest,
    student_t_cdf,
)
from coroute_ros.learning.train import TrainConfig, Trainer, export_model  # noqa: E402

torch.set_num_threads(1)

TINY_MODEL = dict(d=16, heads=2, layers=1, ff=32)


def tiny_cfg(tmp_path, **kw):
    base = dict(out=str(tmp_path / "run"), steps=4, epoch_steps=2, samples=4, batch_nodes=8 * 4 * 4,
                sizes=((4, 3), (6, 4)), size_weights=(1.0, 1.0), teams=((1, 1),), team_weights=(1.0,),
                warmup_steps=1, val_per_config=3, val_configs=((4, 3, 1, 1),), ttest_size=8,
                progress=False, threads=1, model=TINY_MODEL)
    base.update(kw)
    return TrainConfig(**base)


def env_factory():
    try:
        from coroute_ros.learning.env import CorouteEnv

        return CorouteEnv()
    except ImportError:
        return FakeEnv()


def test_train_checkpoint_resume_and_curve(tmp_path):
    cfg = tiny_cfg(tmp_path)
    out = Trainer(cfg, env_factory()).run()
    assert out["step"] == 4 and out["epoch"] == 2 and out["instances"] > 0
    run = tmp_path / "run"
    assert (run / "last.pt").exists() and (run / "best.pt").exists()
    assert (run / "curve.png").exists()
    rows = list(csv.DictReader(open(run / "curve.csv")))
    assert len(rows) == 3 and "val_ratio" in rows[0]
    ck = torch.load(run / "last.pt", weights_only=False)
    assert ck["step"] == 4 and not list(run.glob("*.tmp*"))
    # resume: continues from step 4 to 6, keeping the curve and the LR schedule
    cfg2 = tiny_cfg(tmp_path, steps=6, resume=True)
    t2 = Trainer(cfg2, env_factory())
    assert t2.step == 4 and t2.epoch == 2
    assert math.isclose(t2.opt.param_groups[0]["lr"], cfg.lr * cfg.lr_decay ** 2)
    out2 = t2.run()
    assert out2["step"] == 6 and out2["instances"] > out["instances"]
    assert len(list(csv.DictReader(open(run / "curve.csv")))) == 4
    # export a slim shipped model and load it back
    meta = export_model(run / "last.pt", tmp_path / "model.pt", {"note": "test"})
    assert meta["step"] == 6
    from coroute_ros.learning.policy import CoroutePolicy

    payload = torch.load(tmp_path / "model.pt", weights_only=False)
    assert "optimizer" not in payload
    CoroutePolicy.from_checkpoint(payload)


def test_rollout_baseline_with_ttest_update(tmp_path):
    cfg = tiny_cfg(tmp_path, baseline="rollout", samples=1, steps=2, epoch_steps=1)
    t = Trainer(cfg, env_factory())
    out = t.run()
    assert out["step"] == 2 and t.baseline is not None
    p = t.update_baseline()
    assert 0.0 <= p <= 1.0


def test_minutes_limit_stops(tmp_path):
    cfg = tiny_cfg(tmp_path, steps=None, minutes=0.0)
    out = Trainer(cfg, env_factory()).run()
    assert out["step"] == 0 and (tmp_path / "run" / "last.pt").exists()


def test_student_t_and_paired_ttest():
    assert math.isclose(student_t_cdf(0.0, 10), 0.5, abs_tol=1e-9)
    assert math.isclose(student_t_cdf(2.228, 10), 0.975, abs_tol=1e-3)  # table value
    assert math.isclose(student_t_cdf(-1.812, 10), 0.05, abs_tol=1e-3)
    assert math.isclose(student_t_cdf(1.96, 10_000), 0.975, abs_tol=1e-3)
    g = torch.Generator().manual_seed(0)
    ref = torch.rand(200, generator=g) * 100 + 1000
    assert one_sided_paired_ttest(ref - 5.0 + torch.rand(200, generator=g), ref) < 0.05
    assert one_sided_paired_ttest(ref + 5.0, ref) > 0.5


def test_cli_train_registers_and_refuses_bad_input(tmp_path, capsys):
    from coroute_ros.cli.main import main

    assert main(["train", "--out", str(tmp_path / "x"), "--lr", "0", "--steps", "1"]) == 2
    assert main(["train", "--out", str(tmp_path / "x")]) == 2
    assert main(["train", "--export", str(tmp_path / "nope.pt")]) == 2
    assert "error" in capsys.readouterr().err


def test_sigterm_saves_and_stops(tmp_path):
    import os
    import signal

    cfg = tiny_cfg(tmp_path, steps=10_000)
    t = Trainer(cfg, env_factory())
    real_step = t.train_step

    def step_then_signal():
        info = real_step()
        if t.step == 3:
            os.kill(os.getpid(), signal.SIGTERM)  # as `kill PID` would
        return info

    t.train_step = step_then_signal
    before = signal.getsignal(signal.SIGTERM)
    out = t.run()
    assert out["step"] == 3
    ck = torch.load(tmp_path / "run" / "last.pt", weights_only=False)
    assert ck["step"] == 3
    assert signal.getsignal(signal.SIGTERM) == before  # handler restored


def test_random_vehicle_training_grows_and_trains_the_vehicle_inputs(tmp_path):
    """A warm start from a model without vehicle inputs: the trainer makes the model vehicle-aware,
    the new inputs start at zero (the same scores as the start model) and learn at the scaled rate,
    and validation adds the vehicle sets."""
    from coroute_ros.learning.policy import CoroutePolicy
    from coroute_ros.learning.train import atomic_save

    start = CoroutePolicy(**TINY_MODEL)
    init = tmp_path / "start.pt"
    atomic_save({"config": start.config, "model": start.state_dict()}, init)
    cfg = tiny_cfg(tmp_path, vehicles="random", paper_share=0.2, new_lr_scale=10.0, init=str(init), lr=1e-3,
                   val_configs=((4, 3, 1, 1),), sizes=((15, 5),), size_weights=(1.0,), teams=((2, 1),),
                   warmup_steps=0, val_per_config=2, val_samples=2,
                   val_vehicle_configs=((4, 3, 2, 1, "battery-0.7x"), (4, 3, 1, 1, "linear-recharge-10min")))
    trainer = Trainer(cfg)
    policy = trainer.policy
    assert policy.vehicle_aware and not policy.vehicle_embed.weight.any()
    lrs = sorted(g["lr"] for g in trainer.opt.param_groups)
    assert lrs == pytest.approx([1e-3, 1e-2])
    trainer.run()
    assert policy.vehicle_embed.weight.abs().sum() > 0 and policy.node_bias_vehicle.weight.abs().sum() > 0
    row = trainer.curve[-1]
    for a, g, u, v, veh in cfg.val_vehicle_configs:
        assert f"val_U{a}G{g}_{u}-{v}_{veh}" in row
    assert {"val2_paper", "val2_vehicles"} <= set(row)
