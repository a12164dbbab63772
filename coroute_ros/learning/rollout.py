"""One rollout of the policy in the batched environment: the loop every decoder and the trainer share.

`rollout` steps `env` (learning/env.py) with actions drawn from `policy.logits` (or the sparse
candidate scores), from one shared encoder cache; `PolicyRollout` is the same as a module, the
form DistributedDataParallel wraps in training. Below decoding.py and prefix_search.py, above
policy.py and sparse_decoder.py.
"""
from __future__ import annotations

import time

import torch
from torch import nn

from .bool_ops import count_rows
from .policy import PolicyCache
from .sparse_decoder import candidate_scores


def sample_categorical(scores: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
    """One action per row of `scores` [S, A] (-inf: not allowed), drawn from softmax(scores).

    By the inverse CDF: the first action whose cumulative probability reaches a uniform draw. One
    random number per row instead of Gumbel-max's one per action (measured 3x faster at 1024 x 400
    on this machine). A chosen action always has probability > 0: the draw is > 0, and the
    cumulative sum only rises at actions with positive probability. The first such action is found
    by binary search (the count of cumulative sums below the draw, as the sum is non-decreasing)."""
    cum = torch.softmax(scores, 1).cumsum(1)
    total = cum[:, -1:]
    u = torch.rand(total.shape, generator=generator, device=scores.device, dtype=cum.dtype)
    draw = u.clamp(min=1e-7) * total
    return torch.searchsorted(cum, draw).squeeze(1).clamp(max=scores.shape[1] - 1)


def rollout(policy, env, batch, cache: PolicyCache, samples: int = 1, decode: str = "sample",
            generator: torch.Generator | None = None, state=None, temperature: float = 1.0,
            greedy_first: bool = False, abort_at: float | None = None, candidates: tuple | None = None,
            prefix: tuple | None = None):
    """Decode `samples` rollouts per instance of `batch` with one shared cache.

    Sampling divides the scores by `temperature`; with `greedy_first` the first sample of each
    instance is the greedy rollout (no noise), so best-of-N is never worse than greedy.
    Returns (cost [S], sum of log-probabilities [S], final state). Gradients flow through the
    log-probabilities unless called under no_grad/inference_mode. With `abort_at` (a
    time.perf_counter() value) the rollout stops unfinished once the clock passes it and returns None.

    `candidates` = (visits, landings): score only that many nearest allowed actions of each kind
    per step (sparse_decoder.py; inference only, log-probabilities are then 0).

    `prefix` = (actions [S, T], lengths [S]): row r first takes actions[r, :lengths[r]] (the steps of
    an earlier rollout of its instance), then decodes as above (prefix_search.py; inference only).
    """
    if (candidates is not None or prefix is not None) and torch.is_grad_enabled():
        raise ValueError("candidate-restricted and prefix decoding are for inference only")
    if state is None:
        state = env.reset(batch, samples)
    logp = None
    steps = env.max_steps(batch)
    for t in range(steps):
        if env.all_done(state):
            break
        if abort_at is not None and time.perf_counter() > abort_at:
            return None
        replay = None  # rows still taking their prefix
        if prefix is not None and t < prefix[0].shape[1]:
            replay = t < prefix[1]
            if bool(replay.all()):
                state = env.step(state, prefix[0][:, t])
                continue
        obs = env.observe(state)
        mask = obs["mask"]
        if bool((count_rows(mask) <= 1).all()):
            # every row has one allowed action (or is done): forced, log-probability 0, skip the policy
            state = env.step(state, mask.to(torch.uint8).argmax(1))
            continue
        if candidates is not None:
            scores, choices = candidate_scores(policy, cache, obs, *candidates)
        else:
            scores, choices = policy.logits(cache, obs, samples), None
        if decode == "greedy":
            action = scores.argmax(1)
        else:
            sc = scores.detach() if temperature == 1.0 else scores.detach() / temperature
            action = sample_categorical(sc, generator)
            if greedy_first and samples > 1:
                # rows 0, samples, 2*samples, ... are each instance's greedy rollout
                action[::samples] = sc[::samples].argmax(1)
        if choices is not None:
            action = choices.gather(1, action[:, None]).squeeze(1)
        if replay is not None:
            action = torch.where(replay, prefix[0][:, t], action)
        if torch.is_grad_enabled():
            # the environment updates its state in place: copy what autograd keeps
            finished = state.done.clone()
            lp = torch.log_softmax(scores, 1).gather(1, action[:, None]).squeeze(1)
            lp = lp.masked_fill(finished, 0.0)
            logp = lp if logp is None else logp + lp
        state = env.step(state, action)
    cost = env.cost(state)
    if logp is None:
        logp = torch.zeros_like(cost)
    return cost, logp, state


class PolicyRollout(nn.Module):
    """`policy` as a module whose forward is a whole rollout (what DistributedDataParallel wraps)."""

    def __init__(self, policy):
        super().__init__()
        self.policy = policy
        self.last_state = None

    def forward(self, batch, env, samples: int = 1, decode: str = "sample", generator=None):
        """Encode once, decode `samples` rollouts per instance; returns (cost [S], log-prob sum [S]).

        The final environment state is left in `self.last_state` (it is not returned, so that
        DistributedDataParallel never sees the environment's tensors among the outputs)."""
        cache = self.policy.encode(batch)
        cost, logp, state = rollout(self.policy, env, batch, cache, samples, decode, generator)
        self.last_state = state
        return cost, logp
