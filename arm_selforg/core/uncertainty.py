"""Error bars that respect the correlation within a run, and rates of rare events (no ROS).

Batch means: a run of N steps is cut into B equal batches (``engine.run_many(batches=B)``);
when a batch is much longer than the correlation time of the following phase (a residence
plus an exploration, about 20 s for the presets), the batch values are nearly independent and

* P_close's standard error is sd(batch P_close) / sqrt(B);
* P_new = switches / episode pairs is a ratio: with batch counts s_b, e_b and the pooled
  P = sum s / sum e, its standard error is sqrt(B / (B - 1) sum (s_b - P e_b)^2) / sum e
  (the delta method).

Batches of all runs (independent seeds) are pooled, so one figure combines the seeds. The
seed spread and its standard error sd / sqrt(runs) are an independent check of the same error.
:data:`MIN_BATCH_S` is the shortest batch we accept; shorter ones give NaN.

Rare events: :func:`poisson_rate` -- k events over an exposure T, rate k / T with the exact
(Garwood) 95 % interval, for the runaway hazard.
"""
from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from . import following as fl

MIN_BATCH_S = 200.0
"""Shortest batch (s) for a batch-means error: ten times the ~20 s residence-plus-exploration
cycle of the presets (docs/CHOICES.md)."""


def batch_increments(batch_stats: np.ndarray) -> np.ndarray:
    """Per-batch increments of cumulative stats rows (B, N_STATS) -> (B, N_STATS)."""
    b = np.asarray(batch_stats, dtype=np.int64)
    return np.diff(np.vstack([np.zeros((1, b.shape[1]), np.int64), b]), axis=0)


def batch_means(batch_stats_list, dt: float) -> dict:
    """Pooled P_close and P_new with batch-means standard errors over the batches of every run
    (each item: a run's ``batch_stats``); NaN errors when a batch is shorter than
    :data:`MIN_BATCH_S` or fewer than 2 batches have steps."""
    inc = np.vstack([batch_increments(b) for b in batch_stats_list])
    inc = inc[inc[:, fl.N_STEPS] > 0]
    steps, close = inc[:, fl.N_STEPS].astype(float), inc[:, fl.N_CLOSE].astype(float)
    sw, ep = inc[:, fl.N_SWITCH].astype(float), inc[:, fl.N_EPISODES].astype(float)
    B = len(inc)
    out = {'batches': B, 'batch_s': float(steps.min() * dt) if B else 0.0,
           'p_close': float(close.sum() / steps.sum()) if B else math.nan,
           'p_new': float(sw.sum() / ep.sum()) if B and ep.sum() > 0 else math.nan,
           'p_close_se': math.nan, 'p_new_se': math.nan}
    if B < 2 or out['batch_s'] < MIN_BATCH_S:
        return out
    pc = close / steps
    out['p_close_se'] = float(pc.std(ddof=1) / math.sqrt(B))
    if ep.sum() > 0:
        resid = sw - out['p_new'] * ep
        out['p_new_se'] = float(math.sqrt(B / (B - 1) * (resid ** 2).sum()) / ep.sum())
    return out


def seed_spread(values) -> dict:
    """Mean, sample standard deviation and its standard error sd / sqrt(n) of the finite
    values of independent runs."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], float)
    n = len(v)
    if n == 0:
        return {'mean': math.nan, 'sd': math.nan, 'se': math.nan, 'n': 0}
    sd = float(v.std(ddof=1)) if n > 1 else math.nan
    return {'mean': float(v.mean()), 'sd': sd, 'se': sd / math.sqrt(n) if n > 1 else math.nan,
            'n': n}


def _chi2_quantile(p: float, k: float) -> float:
    """The p-quantile of the chi-square distribution with k degrees of freedom: exact for
    k = 2, else Wilson-Hilferty (relative error below 1e-3 for k >= 2)."""
    if k == 2:
        return -2.0 * math.log1p(-p)
    z = NormalDist().inv_cdf(p)
    h = 2.0 / (9.0 * k)
    return k * (1.0 - h + z * math.sqrt(h)) ** 3


def poisson_rate(k: int, exposure: float, level: float = 0.95) -> dict:
    """Rate k / exposure of k events seen over ``exposure`` (e.g. arm-seconds at risk) with
    Garwood's exact interval chi2((1-level)/2, 2k) / 2T .. chi2((1+level)/2, 2k + 2) / 2T."""
    a = 1.0 - level
    lo = _chi2_quantile(a / 2, 2 * k) / (2 * exposure) if k > 0 else 0.0
    hi = _chi2_quantile(1 - a / 2, 2 * k + 2) / (2 * exposure)
    return {'events': int(k), 'exposure': float(exposure), 'rate': k / exposure,
            'lo': float(lo), 'hi': float(hi), 'level': level}
