"""A one-sided paired t-test: does the candidate policy cost less than the baseline on the same
instances (the rollout baseline's update rule, learning/train.py)?

Written out because scipy is not a dependency and torch's StudentT has no cdf: the Student-t CDF
from the regularised incomplete beta function by its continued fraction (Numerical Recipes 6.4),
checked against table values in test/learning/test_learning_train.py.
"""
from __future__ import annotations

import math

import torch


def _betacf(a, b, x):
    """Continued fraction of the regularised incomplete beta (Numerical Recipes)."""
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > 1e-30 else 1e-30)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > 1e-30 else 1e-30)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-30 else 1e-30
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > 1e-30 else 1e-30)
        c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-30 else 1e-30
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-10:
            break
    return h


def student_t_cdf(t: float, df: float) -> float:
    x = df / (df + t * t)
    lbeta = math.lgamma(df / 2) + math.lgamma(0.5) - math.lgamma(df / 2 + 0.5)
    front = math.exp(math.log(x) * df / 2 + math.log(1 - x) * 0.5 - lbeta) if 0 < x < 1 else 0.0
    if x <= 0:
        ib = 0.0
    elif x < (df / 2 + 1) / (df / 2 + 0.5 + 2):
        ib = front * _betacf(df / 2, 0.5, x) / (df / 2)
    else:
        ib = 1.0 - front * _betacf(0.5, df / 2, 1 - x) / 0.5
    tail = 0.5 * ib  # P(T > |t|)
    return 1.0 - tail if t > 0 else tail


def one_sided_paired_ttest(candidate: torch.Tensor, reference: torch.Tensor) -> float:
    """p-value of H1: candidate costs < reference costs (paired)."""
    diff = (candidate.double() - reference.double()).cpu()
    n = diff.numel()
    if n < 2:
        return 1.0
    sd = float(diff.std())
    if sd == 0.0:
        return 0.0 if float(diff.mean()) < 0 else 1.0
    t = float(diff.mean()) / (sd / math.sqrt(n))
    return student_t_cdf(t, n - 1)
