"""Decoding a trained policy: greedy, best-of-N sampling, x8 symmetry augmentation, anytime.

Node embeddings and attention keys are computed once per instance (`policy.encode`) and shared
by every sample of that instance: samples are decoder queries indexed by the observation's
`instance_index` (rows r -> instance r // samples), as in POMO / rl4co decoders. Samples are
decoded in chunks (`chunk` rows per instance at a time) so memory stays bounded for N = 10240;
each chunk reuses the same cache. Everything runs under torch.inference_mode.
"""
from __future__ import annotations

import time
from collections import defaultdict, deque
from dataclasses import dataclass

import torch

from ..planners.defaults import SAMPLES
from .prefix_search import resample_prefixes
from .rollout import rollout

# The 8 isometries of the plane about the centre of the area (coords are m/20000, area ~1 x 1).
_CENTRE = 0.5


FIRST_CHUNK = 64  # rows per instance that an anytime decode always finishes (a few % of the usual time)
MIN_CUT_ROWS = 16  # a chunk cut to the time left runs only if at least this many rows fit


def symmetry_coords(coords: torch.Tensor) -> torch.Tensor:
    """[B, N, 2] -> [8B, N, 2]: the dihedral group's 8 transforms, view v of instance b at row b*8+v."""
    c = coords - _CENTRE
    x, y = c[..., 0], c[..., 1]
    views = [(x, y), (y, x), (-x, y), (y, -x), (x, -y), (-y, x), (-x, -y), (-y, -x)]
    out = torch.stack([torch.stack(v, -1) for v in views], dim=1)  # [B, 8, N, 2]
    return (out + _CENTRE).reshape(-1, *coords.shape[1:])


@dataclass
class DecodeResult:
    plan_rows: list  # per instance: (cost, state, row) of its best sample
    costs: torch.Tensor  # [B] best cost per instance
    samples_done: int  # per instance
    seconds: float
    timed_out: bool = False


def _view_batch(batch, coords):
    """A shallow copy of `batch` whose encoder coordinates are `coords` (the env keeps the original)."""
    import copy

    b = copy.copy(batch)
    b.coords = coords
    return b


def _repeat_batch(batch, times: int):
    """Each instance repeated `times` times (rows b*times .. b*times+times-1)."""
    import copy

    out = copy.copy(batch)
    for name, value in vars(batch).items():
        if isinstance(value, torch.Tensor) and value.dim() >= 1 and value.shape[0] == batch.coords.shape[0]:
            setattr(out, name, value.repeat_interleave(times, 0))
    return out


class RolloutTimes:
    """Seconds a rollout of k rows takes, per instance size, as a + b k fitted to the latest ones this
    process ran: a step's fixed cost dominates (measured, U45G15 2-2 on 2 cores: 64 rows 0.29 s, 1024
    rows 0.78 s), so an anytime decode sizes its next chunk by the fit, not by the rate of a small one."""

    FIXED_SHARE = 0.8  # with rollouts of one size only: the share of their time taken to be the fixed cost

    def __init__(self, keep: int = 16):
        self.seen = defaultdict(lambda: deque(maxlen=keep))

    def add(self, key, rows: int, seconds: float) -> None:
        self.seen[key].append((int(rows), float(seconds)))

    def rows_within(self, key, seconds: float) -> int:
        """How many rows a rollout of `key` can take in `seconds` (0 if even the fixed cost does not fit)."""
        pts = self.seen.get(key)
        if not pts:
            return 0
        ks = [k for k, _ in pts]
        if len(set(ks)) > 1:
            mk, mt = sum(ks) / len(ks), sum(t for _, t in pts) / len(pts)
            var = sum((k - mk) ** 2 for k in ks)
            b = max(1e-7, sum((k - mk) * (t - mt) for k, t in pts) / var)
            a = max(0.0, mt - b * mk)
        else:
            k, t = ks[-1], pts[-1][1]
            a, b = self.FIXED_SHARE * t, (1.0 - self.FIXED_SHARE) * t / k
        return max(0, int((seconds - a) / b))


ROLLOUT_TIMES = RolloutTimes()


def decode(policy, env, batch, mode: str = "sample", samples: int = SAMPLES, augment: bool = False,
           chunk: int = 512, generator: torch.Generator | None = None, deadline: float | None = None,
           want_plans: bool = True, temperature: float = 1.0, greedy_first: bool = True,
           candidates: tuple | None = None, resample: tuple | None = None):
    """Best-of-`samples` (or greedy) decoding for every instance of `batch`.

    `env` may be a list of environments (e.g. the two UAV-to-UGV assignment rules): the samples
    are split between them, chunks taken in turn, all decoded with the one shared cache, and the
    best over all kept. Returns (best_cost [B], list of Plan or None per instance, info dict).
    With `deadline` (a time.perf_counter() value) sampling is anytime: a small first chunk always
    runs to the end (larger where ROLLOUT_TIMES says more rows fit); a later chunk is cut to the rows
    that ROLLOUT_TIMES says fit in the time left (none under MIN_CUT_ROWS), stops unfinished (and is
    dropped) if the clock passes the deadline all the same, and the best found so far is returned.

    `resample` = (rows, rounds) or (rows, rounds, until): then re-sample from prefixes of each
    instance's best sample (prefix_search.py), `rows` rows per prefix; with one environment, without
    augmentation; `until()`, called as the re-sampling starts, gives its deadline (else `deadline`).
    """
    t0 = time.perf_counter()
    envs = list(env) if isinstance(env, (list, tuple)) else [env]
    was_training = policy.training
    policy.eval()
    try:
        with torch.inference_mode():
            views = 8 if augment else 1
            if augment:
                env_batch = _repeat_batch(batch, 8)
                enc_batch = _view_batch(env_batch, symmetry_coords(batch.coords))
            else:
                env_batch = enc_batch = batch
            cache = policy.encode(enc_batch)  # once per instance (view), shared by all chunks
            nb = batch.coords.shape[0]
            best = torch.full((nb,), float("inf"))
            best_state = [None] * nb
            best_row = [0] * nb
            best_env = [envs[0]] * nb
            # the chunks to decode, (env, rows per instance view, first of its env), envs in turn
            size_key = (batch.num_nodes, nb * views, candidates is not None)
            # a deadline's first chunk: FIRST_CHUNK, or as many rows as this process's rollouts say fit
            fits_now = 0 if deadline is None else \
                ROLLOUT_TIMES.rows_within(size_key, 0.9 * (deadline - time.perf_counter()) / len(envs))
            queues = []
            for e in envs:
                if mode == "greedy":
                    sizes = [1]
                else:
                    per_env = max(1, -(-max(1, -(-samples // views)) // len(envs)))
                    first = min(per_env, chunk, max(FIRST_CHUNK, fits_now)) if deadline is not None else 0
                    sizes = ([first] if first else []) + [min(chunk, per_env - i)
                                                         for i in range(first, per_env, max(1, chunk))]
                queues.append([(e, k, i == 0) for i, k in enumerate(sizes)])
            jobs = [q[i] for i in range(max(len(q) for q in queues)) for q in queues if i < len(q)]
            done = 0
            timed_out = False
            for n_job, (e, k, first) in enumerate(jobs):
                if deadline is not None and n_job > 0:
                    fits = ROLLOUT_TIMES.rows_within(size_key, 0.9 * (deadline - time.perf_counter()))
                    if fits < min(k, MIN_CUT_ROWS):
                        timed_out = True
                        break
                    if fits < k:
                        k, timed_out = fits, True  # the rows that do not fit are left out, the rest kept
                started = time.perf_counter()
                out = rollout(policy, e, env_batch, cache, k, mode, generator, temperature=temperature,
                              greedy_first=greedy_first and first, abort_at=deadline if n_job > 0 else None,
                              candidates=candidates)
                if out is None:
                    timed_out = True
                    break
                ROLLOUT_TIMES.add(size_key, k, time.perf_counter() - started)
                cost, _, state = out
                cost = cost.detach().float().cpu().view(nb, views * k)
                c, j = cost.min(1)
                for i in range(nb):
                    if c[i] < best[i]:
                        best[i] = c[i]
                        best_state[i] = state
                        best_row[i] = i * views * k + int(j[i])
                        best_env[i] = e
                done += views * k
                if timed_out or deadline is not None and time.perf_counter() >= deadline and n_job + 1 < len(jobs):
                    timed_out = True
                    break
            resampled = 0
            earlier = []  # (instance, state, row) of the incumbents the re-sampling replaced, oldest first
            # re-sampling with its own deadline runs whether or not the sampling filled its time
            if resample and mode == "sample" and len(envs) == 1 and views == 1 and (len(resample) > 2 or not timed_out):
                until = resample[2]() if len(resample) > 2 else deadline
                resampled = resample_prefixes(policy, envs[0], env_batch, cache, best, best_state, best_row,
                                              int(resample[0]), int(resample[1]), generator, until,
                                              earlier=earlier)
            plans = [None] * nb
            replaced = [[] for _ in range(nb)]  # their plans, oldest (the best fresh sample) first
            if want_plans:
                for i in range(nb):
                    if best_state[i] is not None and torch.isfinite(best[i]):
                        plans[i] = best_env[i].to_plans(env_batch, best_state[i], [best_row[i]])[0]
                for i, state, row in earlier:
                    replaced[i].append(best_env[i].to_plans(env_batch, state, [row])[0])
    finally:
        policy.train(was_training)
    info = {"samples": done, "resampled": resampled, "replaced": replaced, "seconds": time.perf_counter() - t0,
            "timed_out": timed_out}
    return best, plans, info
