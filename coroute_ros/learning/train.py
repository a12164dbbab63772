"""REINFORCE training of the routing policy (paper Algorithm 1) with two baselines.

- `--baseline shared` (default here): POMO-style shared baseline. K samples of each instance;
  the baseline of each is the mean cost of the K. No second network, no greedy rollout, so
  every decoded step trains the policy: the cheap choice on CPU.
- `--baseline rollout`: the paper's greedy-rollout baseline network pi_phi, replaced by the
  policy after an epoch when a one-sided paired t-test (p < 0.05) says the policy is better on
  a fresh evaluation set.

Advantages are relative ((cost - baseline) / baseline) so mixed problem sizes weigh alike. Adam, LR decayed
x`lr_decay` per epoch. Sizes and teams are drawn per batch (a curriculum that starts at U15G5 and mixes in
larger sizes), so one model serves U15G5..U75G25 and teams 1-1..6-4. Checkpoints are written atomically
(storage/atomic_file.py: tmp file, fsync, rename) every few minutes, at each epoch end and on exit; `--resume`
continues from the latest. The training curve goes to curve.csv and curve.png in the run folder. Under
`torchrun --nproc_per_node K` the policy is wrapped in DistributedDataParallel (gloo on CPU, NCCL on CUDA);
rank 0 validates, logs and saves.
"""
from __future__ import annotations

import copy
import csv
import os
import random
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch

from ..storage.atomic_file import replace_atomic
from .paired_ttest import one_sided_paired_ttest
from .policy import CoroutePolicy
from .rollout import PolicyRollout, rollout

MINUTE = 60.0
DEFAULT_SIZES = ((15, 5), (30, 10), (45, 15), (60, 20), (75, 25))
DEFAULT_SIZE_WEIGHTS = (0.40, 0.20, 0.20, 0.10, 0.10)
DEFAULT_TEAMS = ((1, 1), (2, 1), (2, 2), (4, 2), (3, 2), (5, 3), (6, 4), (3, 1))
DEFAULT_TEAM_WEIGHTS = (0.18, 0.18, 0.18, 0.18, 0.08, 0.08, 0.06, 0.06)
VAL_CONFIGS = ((15, 5, 1, 1), (15, 5, 2, 1), (15, 5, 2, 2), (15, 5, 4, 2), (45, 15, 1, 1), (45, 15, 2, 2))
# validation with other vehicles (problem/vehicle_sets.py), used when training on random vehicle sets
VAL_VEHICLE_CONFIGS = ((15, 5, 2, 1, "battery-0.7x"), (15, 5, 2, 1, "ugv-3mps-recharge-25min"),
                       (45, 15, 2, 1, "uav-14mps"), (45, 15, 2, 1, "linear-recharge-10min"))


@dataclass
class TrainConfig:
    out: str = "runs/train"
    minutes: float | None = None
    steps: int | None = None
    epoch_steps: int = 50
    baseline: str = "shared"  # shared | rollout
    samples: int = 8  # K per instance (shared baseline)
    batch_nodes: int = 5120  # rows * nodes per batch (rows = instances * K)
    lr: float = 1e-4
    lr_decay: float = 0.995
    grad_clip: float = 1.0
    sizes: tuple = DEFAULT_SIZES
    size_weights: tuple = DEFAULT_SIZE_WEIGHTS
    teams: tuple = DEFAULT_TEAMS
    team_weights: tuple = DEFAULT_TEAM_WEIGHTS
    warmup_steps: int = 200  # U15G5 only before this, then the size mixture
    dist: str = "uniform"
    agent_selection: str = "sortie"
    assignment: str = "proximity"  # or "earliest", or "mixed": drawn per batch
    vehicles: str = "paper"  # or "random": each instance draws a vehicle set (learning/vehicle_features.py)
    paper_share: float = 0.3  # with vehicles="random": the share of instances with the paper's vehicles
    new_lr_scale: float = 1.0  # learning-rate factor of the vehicle inputs (CoroutePolicy.VEHICLE_PARAMETERS)
    ugv_aware: bool = False  # grow (or keep) the UAV bias's UGV inputs (CoroutePolicy ugv_aware)
    val_per_config: int = 16
    val_samples: int = 16  # also report best-of-K sampled validation (0/1: greedy only)
    val_configs: tuple = VAL_CONFIGS
    val_vehicle_configs: tuple = VAL_VEHICLE_CONFIGS  # added with vehicles="random"
    ttest_size: int = 256
    ckpt_minutes: float = 3.0
    seed: int = 0
    device: str = "auto"
    threads: int = 2
    resume: bool = False
    init: str | None = None  # warm start: weights of a model/checkpoint file (ignored when resuming)
    progress: bool = True
    model: dict = field(default_factory=dict)  # CoroutePolicy kwargs


# ---- small utilities ------------------------------------------------------------------------
def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def atomic_save(payload, path) -> None:
    """torch.save, crash-safe (a checkpoint is the old one or the whole new one)."""
    replace_atomic(path, lambda tmp: torch.save(payload, tmp))


def git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# ---- the trainer ----------------------------------------------------------------------------
class Trainer:
    def __init__(self, cfg: TrainConfig, env=None):
        from .instance_batch import InstanceBatch

        self.cfg = cfg
        self.InstanceBatch = InstanceBatch
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        self.device = pick_device(cfg.device)
        if self.world > 1:
            import torch.distributed as dist

            if not dist.is_initialized():
                backend = "nccl" if self.device.type == "cuda" else "gloo"
                dist.init_process_group(backend)
            if self.device.type == "cuda":
                local = int(os.environ.get("LOCAL_RANK", "0"))
                torch.cuda.set_device(local)
                self.device = torch.device("cuda", local)
        if self.device.type == "cpu":
            torch.set_num_threads(max(1, cfg.threads))
        if env is None:
            from .env import CorouteEnv

            if cfg.assignment == "mixed":  # each batch draws the UAV-to-UGV assignment rule
                env = [CorouteEnv(agent_selection=cfg.agent_selection, assignment=a)
                       for a in CorouteEnv.ASSIGNMENTS]
            else:
                env = CorouteEnv(agent_selection=cfg.agent_selection, assignment=cfg.assignment)
        self.envs = list(env) if isinstance(env, (list, tuple)) else [env]
        self.env = self.envs[0]  # validation and the t-test use the first
        torch.manual_seed(cfg.seed)
        model_cfg = dict(cfg.model)
        if cfg.init and not (cfg.resume and (Path(cfg.out) / "last.pt").exists()):
            model_cfg = torch.load(cfg.init, map_location="cpu", weights_only=False).get("config", model_cfg)
        if cfg.vehicles == "random":
            model_cfg["vehicle_aware"] = True  # a warm start from a model without vehicle inputs grows them
        if cfg.ugv_aware:
            model_cfg["ugv_aware"] = True
        self.policy = CoroutePolicy(**model_cfg).to(self.device)
        self.baseline = None
        if cfg.baseline == "rollout":
            self.baseline = copy.deepcopy(self.policy).eval()
        elif cfg.baseline != "shared":
            raise ValueError(f"unknown baseline {cfg.baseline!r}")
        # the zero-initialised vehicle inputs of a warm start may learn faster than the trained weights
        fresh = [p for n, p in self.policy.named_parameters() if n.startswith(CoroutePolicy.VEHICLE_PARAMETERS)]
        rest = [p for n, p in self.policy.named_parameters() if not n.startswith(CoroutePolicy.VEHICLE_PARAMETERS)]
        groups = [{"params": rest, "lr": cfg.lr, "scale": 1.0}]
        if fresh:
            groups.append({"params": fresh, "lr": cfg.lr * cfg.new_lr_scale, "scale": cfg.new_lr_scale})
        self.opt = torch.optim.Adam(groups, lr=cfg.lr)
        self.step = 0
        self.epoch = 0
        self.instances = 0
        self.wall = 0.0
        self.best_val = float("inf")
        self.curve: list = []
        self.out = Path(cfg.out)
        self.model = PolicyRollout(self.policy)  # forward: a whole rollout
        if self.world > 1:
            from torch.nn.parallel import DistributedDataParallel as DDP

            self.model = DDP(self.model, find_unused_parameters=True,
                             device_ids=[self.device.index] if self.device.type == "cuda" else None)
        if cfg.resume and (self.out / "last.pt").exists():
            self.load(self.out / "last.pt")
        elif cfg.init:
            ck = torch.load(cfg.init, map_location="cpu", weights_only=False)
            self.policy.load_compatible(ck["model"])
            if self.baseline is not None:
                self.baseline.load_compatible(ck["model"])
        self._val = None
        self._stop = False

    # ---- data ---------------------------------------------------------------------------
    def _to(self, batch):
        return batch.to(self.device) if hasattr(batch, "to") else batch

    def draw_config(self, step: int):
        """(aerial, ground, uavs, ugvs) for this step, the same on every rank."""
        rng = random.Random(self.cfg.seed * 1_000_003 + step)
        if step < self.cfg.warmup_steps:
            aerial, ground = self.cfg.sizes[0]
        else:
            aerial, ground = rng.choices(self.cfg.sizes, weights=self.cfg.size_weights)[0]
        uavs, ugvs = rng.choices(self.cfg.teams, weights=self.cfg.team_weights)[0]
        return aerial, ground, uavs, ugvs

    def rows_for(self, nodes: int) -> int:
        k = self.cfg.samples if self.cfg.baseline == "shared" else 1
        return max(2, self.cfg.batch_nodes // (nodes * k))

    def make_batch(self, step: int):
        aerial, ground, uavs, ugvs = self.draw_config(step)
        b = self.rows_for(aerial + ground)
        g = torch.Generator().manual_seed(self.cfg.seed * 7919 + step * 104_729 + self.rank * 15_485_863 + 1)
        batch = self.InstanceBatch.random(b, aerial, ground, uavs, ugvs, generator=g, dist=self.cfg.dist,
                                          vehicles=self.cfg.vehicles, paper_share=self.cfg.paper_share)
        return self._to(batch), (aerial, ground, uavs, ugvs)

    def validation_set(self):
        if self._val is None:
            from ..planners.greedy_construct import plan_greedy_construct
            from ..problem.generator import generate
            from ..problem.vehicle_sets import vehicle_set

            configs = [(*c, "paper") for c in self.cfg.val_configs]
            if self.cfg.vehicles == "random":
                configs += list(self.cfg.val_vehicle_configs)
            sets = []
            for (a, gr, u, v, veh) in configs:
                insts = [generate(a, gr, u, v, self.cfg.dist, seed=900_000 + k, params=vehicle_set(veh))
                         for k in range(self.cfg.val_per_config)]
                ref = [plan_greedy_construct(i).mission_time_s for i in insts]
                name = f"U{a}G{gr}_{u}-{v}" + ("" if veh == "paper" else f"_{veh}")
                sets.append((name, self._to(self.InstanceBatch.from_instances(insts)), sum(ref) / len(ref) / MINUTE))
            self._val = sets
        return self._val

    # ---- one step -------------------------------------------------------------------------
    def train_step(self):
        cfg = self.cfg
        batch, conf = self.make_batch(self.step)
        self.policy.train()
        k = cfg.samples if cfg.baseline == "shared" else 1
        env = self.envs[random.Random(cfg.seed * 31 + self.step).randrange(len(self.envs))]
        cost, logp = self.model(batch, env, k, "sample")
        b = cost.shape[0] // k
        if cfg.baseline == "shared":
            base = cost.view(b, k).mean(1, keepdim=True).expand(b, k).reshape(-1)
        else:
            with torch.no_grad():
                bc = self.baseline.encode(batch)
                base, _, _ = rollout(self.baseline, self.env, batch, bc, 1, "greedy")
        adv = ((cost - base) / base.clamp(min=1.0)).detach()
        loss = (adv * logp).mean()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        gn = torch.nn.utils.clip_grad_norm_(self.policy.parameters(), cfg.grad_clip)
        self.opt.step()
        self.step += 1
        self.instances += b * self.world
        feasible = float((cost < self.env.penalty_s).float().mean()) if hasattr(self.env, "penalty_s") else float("nan")
        return {"cost_min": float(cost.detach().mean()) / MINUTE, "loss": float(loss.detach()), "grad_norm": float(gn),
                "feasible": feasible, "config": conf}

    @torch.no_grad()
    def validate(self) -> dict:
        self.policy.eval()
        out = {}
        ratios, sampled = [], []
        for name, batch, ref in self.validation_set():
            cache = self.policy.encode(batch)
            cost, _, _ = rollout(self.policy, self.env, batch, cache, 1, "greedy")
            pen = getattr(self.env, "penalty_s", float("inf"))
            feas = cost < pen
            m = float(cost.mean()) / MINUTE
            out[f"val_{name}"] = round(m, 2)
            out[f"feas_{name}"] = round(float(feas.float().mean()), 3)
            out[f"greedy_construct_{name}"] = round(ref, 2)
            ratios.append(m / ref)
            if self.cfg.val_samples > 1:  # best of K samples: closer to what DRL(N) decoding gets
                g = torch.Generator(device=cache.h.device).manual_seed(12345)
                sc, _, _ = rollout(self.policy, self.env, batch, cache, self.cfg.val_samples, "sample", g)
                best = sc.view(-1, self.cfg.val_samples).min(1).values
                ms = float(best.mean()) / MINUTE
                out[f"val{self.cfg.val_samples}_{name}"] = round(ms, 2)
                sampled.append(ms / ref)
        out["val_ratio"] = round(sum(ratios) / len(ratios), 4)
        if sampled:
            out[f"val{self.cfg.val_samples}_ratio"] = round(sum(sampled) / len(sampled), 4)
            paper = len(self.cfg.val_configs)
            if len(sampled) > paper:  # the paper's vehicles and the other sets apart, to watch both
                out[f"val{self.cfg.val_samples}_paper"] = round(sum(sampled[:paper]) / paper, 4)
                out[f"val{self.cfg.val_samples}_vehicles"] = round(sum(sampled[paper:]) / (len(sampled) - paper), 4)
        self.policy.train()
        return out

    def epoch_end(self):
        cfg = self.cfg
        self.epoch += 1
        for group in self.opt.param_groups:
            group["lr"] = cfg.lr * group.get("scale", 1.0) * cfg.lr_decay ** self.epoch
        if self.baseline is not None:
            self.update_baseline()

    @torch.no_grad()
    def update_baseline(self):
        """Paper lines 17-19: phi <- theta if a one-sided paired t-test says the policy is better."""
        g = torch.Generator().manual_seed(self.cfg.seed * 31 + self.epoch)
        aerial, ground, uavs, ugvs = self.draw_config(self.step)
        batch = self._to(self.InstanceBatch.random(self.cfg.ttest_size, aerial, ground, uavs, ugvs,
                                                   generator=g, dist=self.cfg.dist))
        self.policy.eval()
        pc, _, _ = rollout(self.policy, self.env, batch, self.policy.encode(batch), 1, "greedy")
        bc, _, _ = rollout(self.baseline, self.env, batch, self.baseline.encode(batch), 1, "greedy")
        self.policy.train()
        p = one_sided_paired_ttest(pc, bc)
        if float(pc.mean()) < float(bc.mean()) and p < 0.05:
            self.baseline.load_state_dict(self.policy.state_dict())
            self.baseline.eval()
        return p

    # ---- checkpoints ----------------------------------------------------------------------
    def payload(self) -> dict:
        return {
            "format": "coroute.drl/1",
            "config": self.policy.config,
            "model": {k: v.detach().cpu() for k, v in self.policy.state_dict().items()},
            "optimizer": self.opt.state_dict(),
            "baseline": None if self.baseline is None else self.baseline.state_dict(),
            "step": self.step, "epoch": self.epoch, "instances": self.instances,
            "wall_s": self.wall, "best_val": self.best_val, "curve": self.curve,
            "train_config": {k: v for k, v in vars(self.cfg).items()},
            "agent_selection": self.cfg.agent_selection,
            "git_commit": git_commit(),
            "rng": torch.get_rng_state(),
        }

    def save(self, name: str = "last.pt", payload=None):
        if self.rank != 0:
            return
        atomic_save(payload or self.payload(), self.out / name)

    def load(self, path):
        ck = torch.load(path, map_location="cpu", weights_only=False)
        self.policy.load_state_dict(ck["model"])
        self.opt.load_state_dict(ck["optimizer"])
        for group in self.opt.param_groups[1:]:  # a resumed run may give the vehicle inputs another rate
            group["scale"] = self.cfg.new_lr_scale
        if self.baseline is not None and ck.get("baseline") is not None:
            self.baseline.load_state_dict(ck["baseline"])
        self.step, self.epoch, self.instances = ck["step"], ck["epoch"], ck["instances"]
        self.wall, self.best_val, self.curve = ck["wall_s"], ck["best_val"], ck["curve"]
        if ck.get("rng") is not None:
            torch.set_rng_state(ck["rng"])

    def write_curve(self):
        if self.rank != 0 or not self.curve:
            return
        keys = []
        for row in self.curve:
            keys += [k for k in row if k not in keys]

        def write(tmp):
            with open(tmp, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=keys)
                w.writeheader()
                w.writerows(self.curve)

        replace_atomic(self.out / "curve.csv", write)
        try:
            plot_curve(self.curve, self.out / "curve.png")
        except Exception as e:  # plotting must never stop training
            print(f"curve plot failed: {e}")

    # ---- main loop ------------------------------------------------------------------------
    def run(self) -> dict:
        cfg = self.cfg
        self.out.mkdir(parents=True, exist_ok=True)
        start_wall = self.wall
        t0 = time.time()
        last_ckpt = time.time()
        deadline = None if cfg.minutes is None else t0 + cfg.minutes * MINUTE - (self.wall - start_wall)
        target = cfg.steps
        bar = None
        if cfg.progress and self.rank == 0:
            try:
                from tqdm import tqdm

                bar = tqdm(total=target, initial=self.step, unit="step", mininterval=10, dynamic_ncols=False)
            except ImportError:
                bar = None

        def on_term(signum, frame):
            self._stop = True

        # SIGTERM/SIGINT: finish the step, save, stop (under DDP every rank agrees on stopping, below)
        old = {sig: signal.signal(sig, on_term) for sig in (signal.SIGTERM, signal.SIGINT)}
        if self.rank == 0 and not self.curve:
            self.curve.append(self._log_row({}, time.time() - t0 + start_wall, validate=True))
            self.write_curve()
        run_cost = None
        stats = []
        try:
            while True:
                if target is not None and self.step >= target:
                    break
                if deadline is not None and time.time() >= deadline:
                    self._stop = True  # decided together with the other ranks below
                if self.world > 1:
                    import torch.distributed as dist

                    flag = torch.tensor([1.0 if self._stop else 0.0], device=self.device)
                    dist.all_reduce(flag, op=dist.ReduceOp.MAX)
                    self._stop = bool(flag.item() > 0)
                if self._stop:
                    break
                info = self.train_step()
                run_cost = info["cost_min"] if run_cost is None else 0.9 * run_cost + 0.1 * info["cost_min"]
                stats.append((info["grad_norm"], info["feasible"], info["loss"]))
                self.wall = start_wall + time.time() - t0
                if bar is not None:
                    a, g, u, v = info["config"]
                    bar.set_postfix_str(f"U{a}G{g} {u}-{v} cost {info['cost_min']:.0f} feas {info['feasible']:.2f}",
                                        refresh=False)
                    bar.update(1)
                if self.step % cfg.epoch_steps == 0:
                    self.epoch_end()
                    if self.rank == 0:
                        gn, fe, lo = (sum(x) / len(x) for x in zip(*stats)) if stats else (0.0, 0.0, 0.0)
                        stats = []
                        row = self._log_row({"train_cost_min": round(run_cost, 2), "grad_norm": round(gn, 4),
                                             "train_feasible": round(fe, 4), "loss": round(lo, 5)},
                                            self.wall, validate=True)
                        self.curve.append(row)
                        self.write_curve()
                        score = row.get(f"val{cfg.val_samples}_ratio", row["val_ratio"])
                        if score < self.best_val:
                            self.best_val = score
                            self.save("best.pt")
                        self.save()
                        last_ckpt = time.time()
                        print(f"[epoch {self.epoch} step {self.step}] " +
                              " ".join(f"{k}={v}" for k, v in row.items() if k.startswith(("val", "train"))),
                              flush=True)
                elif time.time() - last_ckpt > cfg.ckpt_minutes * MINUTE:
                    self.save()
                    last_ckpt = time.time()
        finally:
            self.wall = start_wall + time.time() - t0
            self.save()
            self.write_curve()
            if bar is not None:
                bar.close()
            for sig, handler in old.items():
                signal.signal(sig, handler)
        return {"step": self.step, "epoch": self.epoch, "instances": self.instances, "wall_s": self.wall,
                "best_val": self.best_val, "out": str(self.out)}

    def _log_row(self, extra: dict, wall: float, validate: bool) -> dict:
        row = {"step": self.step, "epoch": self.epoch, "instances": self.instances, "wall_s": round(wall, 1),
               "lr": self.opt.param_groups[0]["lr"], **extra}
        if validate:
            row.update(self.validate())
        return row


def plot_curve(curve: list, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    steps = [r["step"] for r in curve]
    for key in [k for k in curve[-1] if k.startswith("val_U")]:
        name = key[4:]
        ys = [r.get(key, float("nan")) for r in curve]
        line, = ax1.plot(steps, ys, label=name)
        ref = curve[-1].get(f"greedy_construct_{name}")
        if ref is not None:
            ax1.axhline(ref, ls=":", color=line.get_color(), lw=0.8)
    ax1.set_xlabel("step")
    ax1.set_ylabel("greedy-decode mission time (min), dotted: greedy-construct")
    ax1.legend(fontsize=7)
    ax2.plot(steps, [r.get("val_ratio", float("nan")) for r in curve], label="greedy decode / greedy-construct")
    for key in [k for k in curve[-1] if k.startswith("val") and k.endswith("_ratio") and k != "val_ratio"]:
        ax2.plot(steps, [r.get(key, float("nan")) for r in curve], label=key.replace("_ratio", "").replace(
            "val", "best of ") + " / greedy-construct")
    ax2.legend(fontsize=7, loc="upper right")
    tc = [r.get("train_cost_min") for r in curve]
    if any(v is not None for v in tc):
        ax3 = ax2.twinx()
        ax3.plot(steps, [float("nan") if v is None else v for v in tc], color="gray", lw=0.8, label="train cost")
        ax3.set_ylabel("train sample cost (min)")
    ax2.set_xlabel("step")
    ax2.set_ylabel("mean ratio to greedy-construct")
    fig.tight_layout()
    replace_atomic(path, lambda tmp: fig.savefig(tmp, dpi=90, format="png"))
    plt.close(fig)


def export_model(checkpoint, out, note: dict | None = None) -> dict:
    """Write the slim shipped model (weights + config + metadata, no optimizer) atomically."""
    ck = torch.load(checkpoint, map_location="cpu", weights_only=False)
    meta = {k: ck.get(k) for k in ("step", "epoch", "instances", "wall_s", "best_val", "git_commit",
                                   "agent_selection")}
    meta["train_config"] = ck.get("train_config")
    meta["curve_last"] = ck["curve"][-1] if ck.get("curve") else None
    meta.update(note or {})
    payload = {"format": "coroute.drl/1", "config": ck["config"],
               "model": ck["model"],
               "meta": meta}
    atomic_save(payload, out)
    return meta


def train(cfg: TrainConfig, env=None) -> dict:
    trainer = Trainer(cfg, env)
    try:
        return trainer.run()
    finally:
        if trainer.world > 1:
            import torch.distributed as dist

            if dist.is_initialized():
                dist.barrier()
                dist.destroy_process_group()
