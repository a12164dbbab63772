"""Row reductions and masking of bool tensors, done on their bytes.

On CPU this torch build runs bool kernels as scalar loops: at [1024, 400] (the decoder's action
mask at 150 tasks) `any(1)` took 1.0 ms, `masked_fill` 1.2 ms and a bool `sum(1)` 0.27 ms, against
0.02, 0.25 and 0.1 ms for the same work on the mask viewed as uint8 (one thread, this machine).
The decoder does each of them at every step. The results are exactly those of the bool ops."""
from __future__ import annotations

import torch


def any_rows(mask: torch.Tensor, keepdim: bool = False) -> torch.Tensor:
    """mask.any(1) for a 2-d bool mask."""
    if mask.shape[1] == 0:
        shape = (mask.shape[0], 1) if keepdim else (mask.shape[0],)
        return torch.zeros(shape, dtype=torch.bool, device=mask.device)
    return mask.view(torch.uint8).amax(1, keepdim=keepdim).view(torch.bool)


def count_rows(mask: torch.Tensor) -> torch.Tensor:
    """mask.sum(1) for a 2-d bool mask (int32)."""
    return mask.view(torch.uint8).sum(1, dtype=torch.int32)


def additive_mask(mask: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """0 where `mask` is True, -inf where it is False: `x + additive_mask(mask)` is
    `x.masked_fill(~mask, -inf)` for finite x. As 1 - 1/m (1/0 = inf): log(m) would give the same
    values, but log(0) takes a slow path (5 ms at [1024, 400])."""
    return mask.view(torch.uint8).to(dtype).reciprocal_().neg_().add_(1.0)
