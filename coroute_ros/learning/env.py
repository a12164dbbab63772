"""Batched torch environment for the learned planner: the paper's MDP over [S, ...] tensors.

Interface (what policy / decoding / train / planner code against):

    env = CorouteEnv(agent_selection="sortie" | "mf", assignment="proximity" | "earliest",
                     penalty_s=800 * 60)
    env.num_actions(batch) -> 2N      # 0..N-1 visit node i ; N..2N-1 recharge at ground node i
    env.max_steps(batch) -> int        # 5N + 4U + 4: every row is done after at most this many steps
    state = env.reset(batch, samples=1)   # S = B * samples rows; row r is instance r // samples
    obs = env.observe(state)           # dict, see `observe`
    state = env.step(state, action)    # action LongTensor [S]; done rows ignore it; a masked action
                                       #   of a live row raises ValueError.
                                       #   NOTE: updates `state` in place and returns it
                                       #   (state.clone() first to keep the old one)
    env.all_done(state) -> bool ; state.done [S] bool ; state.failed [S] bool (stuck or too long)
    env.cost(state) -> [S] float64 s   # mission time (+ penalty_s if failed or unfinished)
    env.mission_time(state) -> [S]     # the same without the penalty
    env.to_plans(batch, state, rows) -> list[Plan]     # coroute.plan/1, mission_time_s set, planner {}
    env.to_instance_with_state(batch, state, row) -> Instance   # mid-mission export (replanning, tests)
    random_policy(obs, generator) / nearest_policy(batch, obs) / run_policy(env, batch, samples, fn)

observe() keys: the agreed ones ("mask" [S,2N] bool, "instance_index", "visited" [S,N], "phase",
"cur_node", "fuel" f32, "clock" f32 hours, "landing" [S,N] bool, "landing_time" [S,N] f32 hours)
plus "done" and raw state views in SI units: "active_uav", "active_ugv", "uav_node", "uav_clock_s",
"uav_battery_j", "uav_landed", "uav_valid", "ugv_node", "ugv_clock_s", "ugv_valid", "battery_full_j".

Changes to the agreed interface (small, additive): `assignment="earliest"`, `state.failed`,
`mission_time`, `to_instance_with_state`, `state.clone()`, the three policy helpers, the extra
observation keys, and `InstanceBatch.instance(row)` / `.source_index` (rows of a repeated batch).

Rules are docs/PROBLEM.md's, times as the kernel (`problem/rules.py`) computes them: this is its
one allowed batched twin, held to `simulate` by test_learning_env.py's randomised comparison. A
recharge starts at max(UAV landing, UGV arrival) where the UGV leaves its previous point at the end
of its previous recharge; it lasts `recharge_duration` (recharge_s, or under the linear model
recharge_s times the fraction of the battery to refill, at least recharge_min_s) and refills the
battery. Agent selection:

* "sortie" (the paper): the UAV with the smallest clock that has work and has not flown this round
  flies a whole sortie (visits, then one recharge action = land at a ground point). When no such UAV
  is left, each landed UAV is assigned a UGV (`assignment`), and the UGVs, smallest clock first, each
  serve their assigned UAVs in the order the policy picks (UGV actions N+g: go to landing point g and
  recharge the UAV waiting there; two waiting at g: the earlier landing first). Then the next round.
* "mf" (Fan et al.): every step the next UAV in turn (row step mod #UAVs, skipping UAVs without work)
  takes one action; a landing is served at once by the UGV that `assignment` picks.

Assignment rules (decided when the UAV lands; UGVs do not move during the UAV phase):
"earliest" is the default: it beat "proximity" in every setting measured (mean mission time,
100 instances, random and nearest policies; `bench/env_speed.py assign`).
"proximity" (the paper's text): the UGV whose current position is nearest by road to the landing
point (ties, e.g. all UGVs at the depot: fewer UAVs this round, then less busy; the authors' code
instead gives every UAV to one UGV). "earliest": the UGV that can start that recharge first after
the recharges already given to it this round (ties: the less busy UGV), which balances the load.
In "mf" the same rules pick the UGV that serves the landing at once.

Masks (True = allowed): a visit needs the point unvisited and enough battery above the reserve to
reach it and then the ground point nearest to it; a landing needs a ground point within it. A UAV that is
full on the ground (it has not flown since its last recharge) must visit if it can; only when it
cannot visit anything may it relocate, to another ground point from which a full battery reaches an
unvisited point (any reachable ground point if none). A row whose active agent has no allowed action,
or that runs past max_steps, ends as failed (penalised) instead of looping.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import torch

from ..simulation.plan import Plan, recharge, visit
from .bool_ops import any_rows
from .instance_batch import InstanceBatch

HOUR = 3600.0
MASK_SLACK_J = 0.9e-6  # inside the simulator's 1e-6 J battery slack, so every allowed leg passes it
INF = float("inf")


@dataclass
class EnvState:
    batch: InstanceBatch
    inst: torch.Tensor  # [S] instance row of each sample row
    visited: torch.Tensor  # [S, N] bool (padding True)
    uav_pos: torch.Tensor  # [S, U] node
    uav_clock: torch.Tensor  # [S, U] s: free from (landing time while waiting for a recharge)
    uav_battery: torch.Tensor  # [S, U] J
    uav_airborne: torch.Tensor  # [S, U] flew since its last recharge: must land before it is done
    uav_landed: torch.Tensor  # [S, U] sortie mode: landed, waiting for its UGV
    uav_flown: torch.Tensor  # [S, U] sortie mode: flew a sortie this round
    uav_ugv: torch.Tensor  # [S, U] assigned UGV while landed (-1 none), set at the landing
    uav_valid: torch.Tensor  # [S, U]
    ugv_pos: torch.Tensor  # [S, V] node, or N + v for "still at its start road node"
    ugv_clock: torch.Tensor  # [S, V] s: end of its last recharge
    ugv_node: torch.Tensor  # [S, V] task node of its last recharge (at the start: nearest ground task)
    ugv_valid: torch.Tensor  # [S, V]
    # sortie mode, this round's assignment so far: UAVs given to each UGV, and (for "earliest") the
    # end time and place of the recharges given to it
    plan_load: torch.Tensor  # [S, V] float
    plan_free: torch.Tensor  # [S, V] s
    plan_pos: torch.Tensor  # [S, V] node (or N + v)
    phase: torch.Tensor  # [S] 0 UAV acts, 1 UGV acts
    active_uav: torch.Tensor  # [S] (-1 none)
    active_ugv: torch.Tensor  # [S] (-1 none)
    done: torch.Tensor  # [S]
    failed: torch.Tensor  # [S]
    row_steps: torch.Tensor  # [S] steps taken by each row (mf turn order)
    mask: torch.Tensor  # [S, 2N] allowed actions now
    landing: torch.Tensor  # [S, N] UGV phase: where the active UGV's UAVs wait
    landing_time_h: torch.Tensor  # [S, N] float32 hours, earliest landing there (0 elsewhere)
    stuck: torch.Tensor = None  # [S] the active agent has no allowed action (the row then fails)
    open_count: torch.Tensor = None  # [S] unvisited task points
    unvisited: torch.Tensor = None  # [S, N] ~visited, kept alongside (saves an [S, N] op a step)
    row_home: torch.Tensor = None  # [S, N] J to the nearest ground point (per-row copy of a [B, N] table)
    row_ground: torch.Tensor = None  # [S, N] is_ground
    row_battery: torch.Tensor = None  # [S] J, full battery
    row_reserve: torch.Tensor = None  # [S] J every landing keeps
    row_usable: torch.Tensor = None  # [S] J above the reserve in a full battery
    row_recharge: torch.Tensor = None  # [S] s
    row_recharge_min: torch.Tensor = None  # [S] s (linear model)
    row_linear: torch.Tensor = None  # [S] bool: the row's instance uses the linear recharge model
    any_linear: bool = False  # some row does (else the fixed duration, with no extra tensor work)
    samples: int = 1  # rows r*samples .. r*samples+samples-1 are instance r
    steps: int = 0
    log_actor: list = None  # per step [S]: UAV k, or U + v for UGV v, -1 no-op
    log_action: list = None  # per step [S]
    log_partner: list = None  # per step [S]: UGV step: UAV served ; mf landing: UGV ; else -1

    bufs: dict = None  # name -> [S, K+1] buffer whose [:, :K] view is the field (column K is a trash slot)

    def clone(self) -> "EnvState":
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "bufs":
                continue
            out[f.name] = v.clone() if isinstance(v, torch.Tensor) else (list(v) if isinstance(v, list) else v)
        c = EnvState(**out)
        c.bufs = {}
        for name, buf in self.bufs.items():
            c.bufs[name] = buf.clone()
            setattr(c, name, c.bufs[name][:, :-1])
        return c

    def _buffer(self, name: str, value: torch.Tensor) -> None:
        """Keep field `name` as a view of a buffer with one spare column, so that a masked per-row
        write is a single scatter: rows that must not change write into the spare column."""
        buf = torch.cat([value, value[:, :1]], 1)
        self.bufs[name] = buf
        setattr(self, name, buf[:, :-1])


def _at_each_row(t: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """t[r, idx[r]] for a [S, K] tensor and [S] index."""
    return t.gather(1, idx[:, None]).squeeze(1)


def _set_at_each_row(buf: torch.Tensor, idx: torch.Tensor, value) -> None:
    """buf[r, idx[r]] = value[r] (idx = the spare last column for rows that must not change)."""
    if not isinstance(value, torch.Tensor):
        buf.scatter_(1, idx[:, None], value)
    else:
        buf.scatter_(1, idx[:, None], value[:, None])


def _set_at_each_row_where(t: torch.Tensor, idx: torch.Tensor, value: torch.Tensor, rows: torch.Tensor) -> None:
    """t[r, idx[r]] = value[r] where rows[r] (in place; for small or rare updates)."""
    old = t.gather(1, idx[:, None]).squeeze(1)
    t.scatter_(1, idx[:, None], torch.where(rows, value, old)[:, None])


class CorouteEnv:
    AGENT_SELECTIONS = ("sortie", "mf")
    ASSIGNMENTS = ("proximity", "earliest")

    def __init__(self, agent_selection: str = "sortie", assignment: str = "earliest", penalty_s: float = 800 * 60):
        if agent_selection not in self.AGENT_SELECTIONS:
            raise ValueError(f"agent_selection must be one of {self.AGENT_SELECTIONS}, got {agent_selection!r}")
        if assignment not in self.ASSIGNMENTS:
            raise ValueError(f"assignment must be one of {self.ASSIGNMENTS}, got {assignment!r}")
        self.agent_selection = agent_selection
        self.assignment = assignment
        self.penalty_s = float(penalty_s)

    # ---- sizes ------------------------------------------------------------------------------
    @staticmethod
    def num_actions(batch: InstanceBatch) -> int:
        return 2 * batch.num_nodes

    @staticmethod
    def max_steps(batch: InstanceBatch) -> int:
        # visits <= N; each sortie with a visit costs a landing and a UGV step; start-airborne landings
        # and relocations (two steps each) get N + U more: beyond that a row is looping and fails
        return 5 * batch.num_nodes + 4 * batch.num_uavs + 4

    # ---- reset ------------------------------------------------------------------------------
    def reset(self, batch: InstanceBatch, samples: int = 1) -> EnvState:
        dev = batch.device
        B, N, U, V = batch.size, batch.num_nodes, batch.num_uavs, batch.num_ugvs
        inst = torch.arange(B, device=dev).repeat_interleave(samples)
        S = inst.numel()

        def rep(t):
            return t[inst].clone()

        ugv_pos = (N + torch.arange(V, device=dev)).expand(S, V).clone()
        s = EnvState(
            batch=batch, inst=inst, visited=rep(batch.visited0), uav_pos=rep(batch.uav_pos0),
            uav_clock=rep(batch.uav_clock0), uav_battery=rep(batch.uav_battery0),
            uav_airborne=rep(batch.uav_airborne0), uav_landed=torch.zeros(S, U, dtype=torch.bool, device=dev),
            uav_flown=torch.zeros(S, U, dtype=torch.bool, device=dev),
            uav_ugv=torch.full((S, U), -1, dtype=torch.long, device=dev), uav_valid=rep(batch.uav_valid),
            ugv_pos=ugv_pos, ugv_clock=rep(batch.ugv_clock0), ugv_node=rep(batch.ugv_near_node0),
            ugv_valid=rep(batch.ugv_valid), plan_load=torch.zeros(S, V, dtype=torch.float64, device=dev),
            plan_free=rep(batch.ugv_clock0), plan_pos=ugv_pos.clone(),
            phase=torch.zeros(S, dtype=torch.long, device=dev),
            active_uav=torch.full((S,), -1, dtype=torch.long, device=dev),
            active_ugv=torch.full((S,), -1, dtype=torch.long, device=dev),
            done=torch.zeros(S, dtype=torch.bool, device=dev), failed=torch.zeros(S, dtype=torch.bool, device=dev),
            row_steps=torch.zeros(S, dtype=torch.long, device=dev),
            mask=torch.zeros(S, 2 * N, dtype=torch.bool, device=dev),
            landing=torch.zeros(S, N, dtype=torch.bool, device=dev),
            landing_time_h=torch.zeros(S, N, dtype=torch.float32, device=dev),
            unvisited=~rep(batch.visited0),
            # per-row copies of small per-instance vectors used at every step (S*N, not S*N*N)
            row_home=batch.home_energy[inst], row_ground=batch.is_ground[inst],
            row_battery=batch.battery_j[inst], row_reserve=batch.reserve_j[inst], row_usable=batch.usable_j[inst],
            row_recharge=batch.recharge_s[inst],
            row_recharge_min=batch.recharge_min_s[inst], row_linear=batch.recharge_linear[inst],
            any_linear=bool(batch.recharge_linear.any()),
            open_count=(~batch.visited0).sum(1)[inst],
            samples=samples, steps=0, log_actor=[], log_action=[], log_partner=[], bufs={},
        )
        for name in ("visited", "unvisited", "uav_pos", "uav_clock", "uav_battery", "uav_airborne", "uav_landed",
                     "uav_flown", "uav_ugv", "ugv_pos", "ugv_clock", "ugv_node", "plan_load", "plan_free", "plan_pos"):
            s._buffer(name, getattr(s, name))
        self._advance(s)
        return s

    # ---- step -------------------------------------------------------------------------------
    def step(self, s: EnvState, action: torch.Tensor) -> EnvState:
        b = s.batch
        N, U = b.num_nodes, b.num_uavs
        bufs = s.bufs
        action = action.to(s.inst.device).long().reshape(-1)
        live = ~s.done
        clamped = action.clamp(0, 2 * N - 1)
        bad = live & ~(_at_each_row(s.mask, clamped) & (clamped == action))
        if bool(bad.any()):
            r = int(torch.nonzero(bad)[0])
            raise ValueError(f"row {r}: action {int(action[r])} is not allowed (masked)")
        is_land = action >= N
        node = action - N * is_land.long()
        uav_rows = live & (s.phase == 0)

        # --- the active UAV visits or lands at `node` (rows without one write to the spare column)
        a = s.active_uav.clamp(min=0)
        ia = torch.where(uav_rows, a, U)
        pos = _at_each_row(s.uav_pos, a)
        leg = (s.inst * N + pos) * N + node  # flat index into the [B, N, N] tables
        land_t = _at_each_row(s.uav_clock, a) + b.fly_time.reshape(-1)[leg]
        _set_at_each_row(bufs["uav_clock"], ia, land_t)
        _set_at_each_row(bufs["uav_battery"], ia, _at_each_row(s.uav_battery, a) - b.energy.reshape(-1)[leg])
        _set_at_each_row(bufs["uav_pos"], ia, node)
        _set_at_each_row(bufs["uav_airborne"], ia, True)
        s.open_count -= (uav_rows & ~_at_each_row(s.visited, node)).long()
        iv = torch.where(uav_rows, node, N)
        _set_at_each_row(bufs["visited"], iv, True)
        _set_at_each_row(bufs["unvisited"], iv, False)
        landing_rows = uav_rows & is_land
        actor = torch.where(uav_rows, a, -1)
        if self.agent_selection == "sortie":
            il = torch.where(landing_rows, a, U)
            _set_at_each_row(bufs["uav_landed"], il, True)
            _set_at_each_row(bufs["uav_flown"], il, True)
            _set_at_each_row(bufs["uav_ugv"], il, self._assign_landing(s, node, land_t, landing_rows))
            s.active_uav = torch.where(landing_rows, -1, s.active_uav)
            # --- the active UGV goes to landing point `node` and recharges the UAV waiting there
            ugv_rows = live & (s.phase == 1)
            v = s.active_ugv.clamp(min=0)
            waiting = s.uav_landed & (s.uav_ugv == v[:, None]) & (s.uav_pos == node[:, None])
            k = torch.where(waiting, s.uav_clock, INF).argmin(1)  # the earlier landing first
            self._recharge(s, k, v, node, ugv_rows)
            actor = torch.where(ugv_rows, U + v, actor)
            partner = torch.where(ugv_rows, k, -1)
        else:  # mf: the landing is served now by the UGV the assignment rule picks
            v = self._pick_ugv_for_landing(s, node, land_t)
            self._recharge(s, a, v, node, landing_rows)
            partner = torch.where(landing_rows, v, -1)

        s.log_actor.append(actor)
        s.log_action.append(torch.where(live, action, -1))
        s.log_partner.append(partner)
        s.row_steps += live.long()
        s.steps += 1
        self._advance(s)
        return s

    def _recharge(self, s: EnvState, k, v, node, rows) -> None:
        """UGV v drives to ground `node` and recharges UAV k there, in the rows `rows`."""
        b = s.batch
        bufs = s.bufs
        road_leg = (s.inst * (b.num_nodes + b.num_ugvs) + _at_each_row(s.ugv_pos, v)) * b.num_nodes + node
        arrive = _at_each_row(s.ugv_clock, v) + b.road_time.reshape(-1)[road_leg]
        battery = _at_each_row(s.uav_battery, k)
        end = torch.maximum(arrive, _at_each_row(s.uav_clock, k)) + _recharge_duration(s, battery)
        iv = torch.where(rows, v, b.num_ugvs)
        ik = torch.where(rows, k, b.num_uavs)
        _set_at_each_row(bufs["ugv_clock"], iv, end)
        _set_at_each_row(bufs["ugv_pos"], iv, node)
        _set_at_each_row(bufs["ugv_node"], iv, node)
        _set_at_each_row(bufs["uav_clock"], ik, end)
        _set_at_each_row(bufs["uav_battery"], ik, s.row_battery)
        _set_at_each_row(bufs["uav_airborne"], ik, False)
        _set_at_each_row(bufs["uav_landed"], ik, False)
        _set_at_each_row(bufs["uav_ugv"], ik, -1)

    # ---- UAV-to-UGV assignment --------------------------------------------------------------
    def _pick_ugv_for_landing(self, s: EnvState, node, land_t) -> torch.Tensor:
        """mf: the UGV that serves a landing at `node` at time `land_t`, by the assignment rule."""
        drive = s.batch.road_time[s.inst[:, None], s.ugv_pos, node[:, None]]  # [S, V]
        if self.assignment == "proximity":  # nearest by road; ties: the less busy UGV
            return _argmin_tie_less_busy(torch.where(s.ugv_valid, drive, INF), s.ugv_clock)
        start = torch.where(s.ugv_valid, torch.maximum(s.ugv_clock + drive, land_t[:, None]), INF)
        return _argmin_tie_less_busy(start, s.ugv_clock)

    def _assign_landing(self, s: EnvState, node, land_t, rows) -> torch.Tensor:
        """Sortie mode: the UGV that will recharge a UAV landing at `node` at `land_t` ([S]), decided
        at the landing (UGVs do not move during the UAV phase, so this equals deciding when the phase
        ends, in landing-decision order) and recorded in this round's plan_* for the rows `rows`."""
        b = s.batch
        V = b.num_ugvs
        bufs = s.bufs
        if self.assignment == "proximity":
            # the paper's text: the UGV whose current position is nearest (by road) to the landing
            # point; ties (e.g. every UGV still at the depot) go to the UGV given fewer UAVs this
            # round, then the less busy one. (The authors' code hands every UAV to one UGV.)
            drive = b.road_time[s.inst[:, None], s.ugv_pos, node[:, None]]  # [S, V]
            v = _argmin_tie_less_busy(torch.where(s.ugv_valid, drive, INF), s.plan_load * 1e7 + s.ugv_clock)
            _set_at_each_row(bufs["plan_load"], torch.where(rows, v, V), _at_each_row(s.plan_load, v) + 1)
            return v
        # "earliest": the UGV that could start this recharge first, after the recharges already given
        # to it this round (balances load; ties: the less busy UGV)
        drive = b.road_time[s.inst[:, None], s.plan_pos, node[:, None]]
        start = torch.where(s.ugv_valid, torch.maximum(s.plan_free + drive, land_t[:, None]), INF)
        v = _argmin_tie_less_busy(start, s.plan_free)
        iv = torch.where(rows, v, V)
        battery = _at_each_row(s.uav_battery, s.active_uav.clamp(min=0))  # the landing UAV's, as it landed
        _set_at_each_row(bufs["plan_free"], iv, _at_each_row(start, v) + _recharge_duration(s, battery))
        _set_at_each_row(bufs["plan_pos"], iv, node)
        return v

    # ---- agent selection and masks -----------------------------------------------------------
    def _advance(self, s: EnvState) -> None:
        """Choose the next active agent of every live row, then its mask; end rows that are finished
        or stuck."""
        open_tasks = s.open_count > 0
        if self.agent_selection == "sortie":
            self._select_uav(s, open_tasks)
            if self._select_ugv(s):
                self._select_uav(s, open_tasks)  # rows whose UGV phase just ended start the next round
        else:
            work = s.uav_valid & (s.uav_airborne | open_tasks[:, None])
            n_uav = s.uav_valid.sum(1).clamp(min=1)
            turn = (torch.arange(s.uav_valid.shape[1], device=s.inst.device) - (s.row_steps % n_uav)[:, None])
            turn = turn % s.uav_valid.shape[1]
            pick = torch.where(work, turn, 1 << 30).argmin(1)
            s.active_uav = torch.where(work.any(1), pick, torch.full_like(pick, -1))
            s.done |= ~work.any(1)
        if s.steps >= self.max_steps(s.batch):
            s.failed |= ~s.done
            s.done |= torch.ones_like(s.done)
        self._compute_mask(s)
        if bool(s.stuck.any()):
            s.failed |= s.stuck
            s.done |= s.stuck
            self._compute_mask(s)

    def _select_uav(self, s: EnvState, open_tasks) -> None:
        pick = ~s.done & (s.phase == 0) & (s.active_uav < 0)
        if not bool(pick.any()):
            return
        work = s.uav_valid & ~s.uav_landed & ~s.uav_flown & (s.uav_airborne | open_tasks[:, None])
        best = torch.where(work, s.uav_clock, INF).argmin(1)  # smallest clock (ties: lowest index)
        has = work.any(1)
        s.active_uav = torch.where(pick & has, best, s.active_uav)
        to_ugv = pick & ~has & s.uav_landed.any(1)
        s.done |= pick & ~has & ~s.uav_landed.any(1)
        if bool(to_ugv.any()):
            s.phase = torch.where(to_ugv, torch.ones_like(s.phase), s.phase)
            s.active_ugv = torch.where(to_ugv, torch.full_like(s.active_ugv, -1), s.active_ugv)

    def _select_ugv(self, s: EnvState) -> bool:
        """Keep or pick the active UGV of UGV-phase rows; True if some row starts a new round."""
        rows = ~s.done & (s.phase == 1)
        if not bool(rows.any()):
            return False
        V = s.ugv_valid.shape[1]
        owner = s.uav_ugv[:, :, None] == torch.arange(V, device=s.inst.device)  # [S, U, V]
        has_work = (owner & s.uav_landed[:, :, None]).any(1)  # [S, V]
        keep = (s.active_ugv >= 0) & _at_each_row(has_work, s.active_ugv.clamp(min=0))  # its sortie goes on
        pick = rows & ~keep
        best = torch.where(has_work, s.ugv_clock, INF).argmin(1)
        any_work = has_work.any(1)
        s.active_ugv = torch.where(pick & any_work, best, s.active_ugv)
        new_round = pick & ~any_work  # every landed UAV is recharged: UAVs fly again
        s.phase = torch.where(new_round, torch.zeros_like(s.phase), s.phase)
        s.active_ugv = torch.where(new_round, torch.full_like(s.active_ugv, -1), s.active_ugv)
        s.active_uav = torch.where(new_round, torch.full_like(s.active_uav, -1), s.active_uav)
        s.uav_flown &= ~new_round[:, None]
        if not bool(new_round.any()):
            return False
        # a new round: assignments start from where the UGVs are now
        fresh = new_round[:, None]
        s.plan_load.mul_(~fresh)
        s.plan_free.copy_(torch.where(fresh, s.ugv_clock, s.plan_free))
        s.plan_pos.copy_(torch.where(fresh, s.ugv_pos, s.plan_pos))
        return True

    def _compute_mask(self, s: EnvState) -> None:
        """s.mask [S, 2N] for the active agent of every row; boolean algebra rather than torch.where
        over [S, N] (several times faster on CPU), and the UGV part only when some row needs it.
        Returns nothing; rows whose active agent has no allowed action are flagged in s.stuck."""
        b = s.batch
        N = b.num_nodes
        S = s.inst.numel()
        a = s.active_uav.clamp(min=0)
        pos, battery = _at_each_row(s.uav_pos, a), _at_each_row(s.uav_battery, a)
        energy = b.energy.reshape(-1, N).index_select(0, s.inst * N + pos)  # [S, N]: the instance's row
        uav_phase = ~s.done & (s.phase == 0)
        # rows not in the UAV phase get a negative reach, so one comparison masks them too
        reach = torch.where(uav_phase, battery - s.row_reserve + MASK_SLACK_J, -1.0)[:, None]
        visit_ok = (energy + s.row_home <= reach) & s.unvisited
        land_ok = (energy <= reach) & s.row_ground
        can_visit = any_rows(visit_ok)
        # a UAV full on the ground (not airborne) must visit if it can, else relocate elsewhere
        fresh = ~_at_each_row(s.uav_airborne, a)
        land_ok &= ~(fresh & can_visit)[:, None]
        _set_at_each_row_where(land_ok, pos, torch.zeros_like(fresh),
                               fresh)  # no "recharge" where it already stands full
        # an airborne UAV may always land at the ground point nearest to it: the visit mask keeps it
        # in reach, and a mid-mission start is validated to reach it (within the simulator's slack)
        _set_at_each_row_where(land_ok, b.nearest_ground.reshape(-1)[s.inst * N + pos], uav_phase, uav_phase & ~fresh)
        relocating = uav_phase & fresh & ~can_visit
        s.stuck = torch.zeros_like(relocating)
        if bool(relocating.any()):
            # ground points from which a full battery serves some unvisited point: one batched
            # matmul [B, samples, N] x [B, N, N] (rows are grouped by instance, see reset)
            open_ = s.unvisited.to(torch.float32).view(b.size, s.samples, N)
            useful = (torch.bmm(open_, b.serves.transpose(1, 2)).view(S, N) > 0) & land_ok
            use = (relocating & useful.any(1))[:, None]
            land_ok = (use & useful) | (~use & land_ok)
            s.stuck = relocating & ~land_ok.any(1)  # only a relocating UAV can be left without a move

        # UGV phase: landing points of the active UGV's waiting UAVs (scatter into a spare column N)
        ugv_phase = ~s.done & (s.phase == 1)
        if self.agent_selection == "sortie" and bool(ugv_phase.any()):
            waiting = s.uav_landed & (s.uav_ugv == s.active_ugv[:, None]) & ugv_phase[:, None]
            where_ = torch.where(waiting, s.uav_pos, N)
            landing = torch.zeros(S, N + 1, dtype=torch.bool, device=s.inst.device)
            landing.scatter_(1, where_, True)
            # include_self=False: a point nobody lands at keeps 0, others get the earliest landing
            first = torch.zeros(S, N + 1, dtype=torch.float32, device=s.inst.device)
            first.scatter_reduce_(1, where_, (s.uav_clock / HOUR).to(torch.float32), "amin", include_self=False)
            s.landing = landing[:, :N]
            s.landing_time_h = first[:, :N]
            land_ok = land_ok | s.landing
        else:
            s.landing = torch.zeros(S, N, dtype=torch.bool, device=s.inst.device)
            s.landing_time_h = torch.zeros(S, N, dtype=torch.float32, device=s.inst.device)
        # a done row gets exactly one allowed (ignored) action so sampling never sees all -inf
        visit_ok[:, 0] |= s.done
        s.mask = torch.cat([visit_ok, land_ok], 1)

    # ---- observation ------------------------------------------------------------------------
    def observe(self, s: EnvState) -> dict:
        """The policy's view. Core keys (the agreed interface) are float32 in hours / fractions;
        the extra keys are the state's own tensors (no copies; do not modify them)."""
        f32 = torch.float32
        uav_phase = s.phase == 0
        a, v = s.active_uav.clamp(min=0), s.active_ugv.clamp(min=0)
        cur = torch.where(uav_phase, _at_each_row(s.uav_pos, a), _at_each_row(s.ugv_node, v))
        # the policy sees the battery above the reserve as its whole battery (learning/vehicle_features.py)
        fuel = torch.where(uav_phase, (_at_each_row(s.uav_battery, a) - s.row_reserve) / s.row_usable, 1.0)
        clock = torch.where(uav_phase, _at_each_row(s.uav_clock, a), _at_each_row(s.ugv_clock, v)) / HOUR
        return {
            "mask": s.mask, "instance_index": s.inst, "visited": s.visited, "phase": s.phase,
            "cur_node": cur, "fuel": fuel.to(f32), "clock": clock.to(f32), "done": s.done,
            "landing": s.landing, "landing_time": s.landing_time_h,
            # everything else, raw (SI units): other agents' positions, clocks and batteries
            "active_uav": s.active_uav, "active_ugv": s.active_ugv, "uav_node": s.uav_pos,
            "uav_clock_s": s.uav_clock, "uav_battery_j": s.uav_battery, "uav_landed": s.uav_landed,
            "uav_valid": s.uav_valid, "ugv_node": s.ugv_node, "ugv_clock_s": s.ugv_clock,
            "ugv_valid": s.ugv_valid, "battery_full_j": s.row_battery,
            # when and where each UGV is free after the recharges given to it this round (sortie mode;
            # mf: its clock and position; road rows N.. are the UGV starts)
            "ugv_free_s": s.plan_free if self.agent_selection == "sortie" else s.ugv_clock,
            "ugv_free_node": s.plan_pos if self.agent_selection == "sortie" else s.ugv_pos,
        }

    @staticmethod
    def all_done(s: EnvState) -> bool:
        return bool(s.done.all())

    # ---- cost -------------------------------------------------------------------------------
    @staticmethod
    def mission_time(s: EnvState) -> torch.Tensor:
        """[S] s: latest clock over all agents (and the start time), as the simulator reports it."""
        uav = torch.where(s.uav_valid, s.uav_clock, -INF).max(1).values
        ugv = torch.where(s.ugv_valid, s.ugv_clock, -INF).max(1).values
        return torch.maximum(torch.maximum(uav, ugv), s.batch.start_time[s.inst])

    def cost(self, s: EnvState) -> torch.Tensor:
        penalised = s.failed | ~s.done
        return self.mission_time(s) + torch.where(penalised, self.penalty_s, 0.0)

    # ---- export -----------------------------------------------------------------------------
    def to_plans(self, batch: InstanceBatch, s: EnvState, rows: list) -> list:
        """coroute.plan/1 plans of the given rows, replayed from the action log. A finished, not
        failed row gives a plan `simulate` accepts with the same mission time."""
        N, U = batch.num_nodes, batch.num_uavs
        if s.log_actor:
            idx = torch.as_tensor(list(rows), dtype=torch.long, device=s.inst.device)
            actor = torch.stack(s.log_actor, 1)[idx].tolist()
            action = torch.stack(s.log_action, 1)[idx].tolist()
            partner = torch.stack(s.log_partner, 1)[idx].tolist()
        else:
            actor = action = partner = [[] for _ in rows]
        times = self.mission_time(s)
        plans = []
        for j, r in enumerate(rows):
            inst = batch.instance(int(s.inst[r]))
            ids = [t.id for t in inst.tasks]
            uav_names, ugv_names = inst.team.uavs, inst.team.ugvs
            uavs = {n: [] for n in uav_names}
            ugvs = {n: [] for n in ugv_names}
            for who, act, other in zip(actor[j], action[j], partner[j]):
                if who < 0:
                    continue
                if who < U:  # a UAV step
                    if act < N:
                        uavs[uav_names[who]].append(visit(ids[act]))
                    elif other >= 0:  # mf: landing served at once by UGV `other`
                        point = ids[act - N]
                        uavs[uav_names[who]].append(recharge(point, ugv_names[other]))
                        ugvs[ugv_names[other]].append(recharge(point, uav_names[who]))
                    # sortie mode: the landing is written when its UGV serves it
                else:
                    point = ids[act - N]
                    uavs[uav_names[other]].append(recharge(point, ugv_names[who - U]))
                    ugvs[ugv_names[who - U]].append(recharge(point, uav_names[other]))
            plans.append(Plan(inst.name, uavs, ugvs, float(times[r]), {}))
        return plans

    def to_instance_with_state(self, batch: InstanceBatch, s: EnvState, row: int):
        """The instance of `row` with docs/PROBLEM.md section 3 `state` set to this row's current state: a UAV
        waiting for a recharge is at its landing point with its battery as landed; UGVs are where their
        last recharge was (or still at their start)."""
        from ..problem.instance import MissionState, UavState, UgvState

        inst = batch.instance(int(s.inst[row]))
        ids = [t.id for t in inst.tasks]
        N = batch.num_nodes
        uavs = {}
        for k, name in enumerate(inst.team.uavs):
            uavs[name] = UavState(ids[int(s.uav_pos[row, k])], float(s.uav_clock[row, k]),
                                  float(s.uav_battery[row, k]))
        ugvs = {}
        for v, name in enumerate(inst.team.ugvs):
            p = int(s.ugv_pos[row, v])
            node = inst.ugv_start(name).at_node if p >= N else inst.tasks[p].road_node
            ugvs[name] = UgvState(int(node), float(s.ugv_clock[row, v]))
        clocks = [u.ready_s for u in uavs.values()] + [g.ready_s for g in ugvs.values()]
        visited = frozenset(ids[i] for i in range(len(ids)) if bool(s.visited[row, i]))
        state = MissionState(min(clocks), visited, uavs, ugvs)
        return inst.with_state(state)


def _recharge_duration(s: EnvState, battery: torch.Tensor) -> torch.Tensor:
    """[S] s: the batched twin of `Rules.recharge_duration` for a UAV landing with `battery` J."""
    if not s.any_linear:
        return s.row_recharge
    missing = torch.minimum((s.row_battery - battery).clamp(min=0.0), s.row_battery)
    linear = torch.maximum(s.row_recharge_min, s.row_recharge * missing / s.row_battery)
    return torch.where(s.row_linear, linear, s.row_recharge)


def _argmin_tie_less_busy(start: torch.Tensor, busy: torch.Tensor) -> torch.Tensor:
    """argmin over dim 1 of `start`; among (near-)ties the smallest `busy`."""
    best = start.min(1, keepdim=True).values
    tie = start <= best + 1e-6
    return torch.where(tie, busy, INF).argmin(1)


# ---- simple policies (baselines, tests, benchmarks) -------------------------------------------
def random_policy(obs: dict, generator: torch.Generator | None = None) -> torch.Tensor:
    """A uniformly random allowed action per row."""
    mask = obs["mask"]
    u = torch.rand(mask.shape, generator=generator, device=mask.device)
    return torch.where(mask, u, -1.0).argmax(1)


def nearest_policy(batch: InstanceBatch, obs: dict) -> torch.Tensor:
    """Greedy baseline: a UAV visits the nearest allowed point, else lands at the nearest allowed
    ground point; a UGV serves the earliest landing first."""
    mask = obs["mask"]
    N = batch.num_nodes
    t = batch.fly_time[obs["instance_index"], obs["cur_node"]]  # [S, N]
    visit_key = torch.where(mask[:, :N], t, INF)
    land_key = torch.where(mask[:, N:], t, INF)
    has_visit = mask[:, :N].any(1)
    uav_action = torch.where(has_visit, visit_key.argmin(1), N + land_key.argmin(1))
    ugv_key = torch.where(mask[:, N:], obs["landing_time"], INF)
    ugv_action = N + ugv_key.argmin(1)
    action = torch.where(obs["phase"] == 0, uav_action, ugv_action)
    return torch.where(obs["done"], mask.float().argmax(1), action)


def run_policy(env: CorouteEnv, batch: InstanceBatch, samples: int, policy) -> EnvState:
    """Roll `policy(obs) -> action` until every row is done."""
    s = env.reset(batch, samples)
    for _ in range(env.max_steps(batch) + 1):
        if env.all_done(s):
            break
        s = env.step(s, policy(env.observe(s)))
    return s
