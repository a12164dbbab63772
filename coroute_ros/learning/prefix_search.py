"""Re-sampling from prefixes of the best rollout (after best-of-N sampling; inference only).

The best sample is often good in its first part and worse later. Each round replays the
incumbent's first 20 / 40 / 60 / 80 % of steps in `rows` rows per fraction and samples the rest,
all instances and fractions in one batched rollout (`rollout(prefix=...)`); a better completion
becomes the incumbent of the next round. This is a simple form of simulation-guided beam search
(Choo et al., 2022) for POMO-style policies. Measured at U45G15 2-2 (10 instances, one thread,
before the polish): the best raw sample of 1024 fresh ones 193.4 min on average, of 2048 fresh
ones 190.9, of 1024 fresh ones and 2 rounds x 4 prefixes x 128 rows 189.3 (`git show
5eb694b^:docs/RESULTS.md`).
"""
from __future__ import annotations

import torch

from .rollout import rollout

FRACTIONS = (0.2, 0.4, 0.6, 0.8)
IMPROVES_S = 1e-3  # a replayed prefix can time a hair apart in another batch: not a better plan


def incumbent_actions(state, row: int) -> torch.Tensor:
    """The actions row `row` of a finished rollout took, step by step (until it was done)."""
    if not state.log_action:
        return torch.zeros(0, dtype=torch.long)
    acts = torch.stack([a[row] for a in state.log_action])
    return acts[: int((acts >= 0).sum())]  # a row is live for a prefix of the steps, then -1


def resample_prefixes(policy, env, batch, cache, best: torch.Tensor, best_state: list, best_row: list,
                      rows: int, rounds: int, generator: torch.Generator | None = None,
                      deadline: float | None = None, fractions=FRACTIONS, earlier: list | None = None):
    """Improve each instance's incumbent (cost best[i], row best_row[i] of rollout state best_state[i])
    in place of the three lists; returns the number of rows rolled out. Instances without an
    incumbent are re-sampled from scratch (prefix 0). Stops unfinished (keeping what it has) once
    the clock passes `deadline`. `earlier`: receives (instance, state, row) of every replaced incumbent."""
    nb, per = len(best_state), len(fractions) * rows
    done = 0
    for _ in range(rounds):
        prefixes = [incumbent_actions(best_state[i], best_row[i]) if best_state[i] is not None
                    else torch.zeros(0, dtype=torch.long) for i in range(nb)]
        longest = max(1, max(len(p) for p in prefixes))
        actions = torch.zeros(nb, per, longest, dtype=torch.long)
        lengths = torch.zeros(nb, per, dtype=torch.long)
        for i, p in enumerate(prefixes):  # nb is 1 in the planner: a loop over instances, not rows
            actions[i, :, : len(p)] = p
            lengths[i] = torch.tensor([int(f * len(p)) for f in fractions]).repeat_interleave(rows)
        out = rollout(policy, env, batch, cache, per, "sample", generator, abort_at=deadline,
                      prefix=(actions.view(nb * per, longest), lengths.view(-1)))
        if out is None:
            break
        cost, _, state = out
        done += nb * per
        c, j = cost.detach().float().cpu().view(nb, per).min(1)
        for i in range(nb):
            if c[i] < best[i] - IMPROVES_S:
                if earlier is not None and best_state[i] is not None:
                    earlier.append((i, best_state[i], best_row[i]))
                best[i], best_state[i], best_row[i] = c[i], state, i * per + int(j[i])
    return done
