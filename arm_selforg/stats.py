"""Statistics: every error bar of the experiments and commands (no ROS).

Errors that respect the correlation within a run, and rates of rare events.

Batch means: a run of N steps is cut into B equal batches (``engine.run_many(batches=B)``);
when a batch is much longer than the correlation time of the following phase (a residence
plus an exploration, about 20 s for the presets), the batch values are nearly independent and

* P_close's standard error is sd(batch P_close) / sqrt(B);
* P_new = switches / episode pairs is a ratio: with batch counts s_b (switches) and e_b
  (episode pairs: episodes, less one in each run's first batch with episodes) and the pooled
  P = sum s / sum e, its standard error is sqrt(B / (B - 1) sum (s_b - P e_b)^2) / sum e
  (the delta method).

Batches of all runs (independent seeds) are pooled, so one figure combines the seeds. The
seed spread and its standard error sd / sqrt(runs) are an independent check of the same error.
:data:`MIN_BATCH_S` is the shortest batch we accept; shorter ones give NaN.

Flatness: :func:`range_quantile` -- how far k means of a parameter sweep spread when nothing
depends on the parameter. Rare events: :func:`poisson_rate` -- k events over an exposure T,
rate k / T with the exact (Garwood) 95 % interval, for the runaway hazard.
"""
from __future__ import annotations

import math

import numpy as np

from .core import following as fl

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
    runs = []
    for b in batch_stats_list:
        one = batch_increments(b)
        first = np.nonzero(one[:, fl.N_EPISODES] > 0)[0]
        if len(first):               # a run's first episode has no pair
            one[first[0], fl.N_EPISODES] -= 1
        runs.append(one)
    inc = np.vstack(runs)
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


def standard_error(values, axis=None):
    """Standard error sd / sqrt(n) of n independent values (sample sd; NaN values left out of
    the sd, not of n); along ``axis`` an array. NaN for n < 2."""
    v = np.asarray(values, float)
    n = v.size if axis is None else v.shape[axis]
    if n < 2:
        return math.nan if axis is None else np.full(np.delete(v.shape, axis), math.nan)
    sd = np.nanstd(v, axis=axis, ddof=1) if np.isnan(v).any() else v.std(axis=axis, ddof=1)
    se = sd / np.sqrt(n)
    return float(se) if axis is None else se


def chi2_cdf_even(x: float, k: int) -> float:
    """The chi-square CDF with an even number k of degrees of freedom, exactly:
    1 - exp(-x/2) sum_{i < k/2} (x/2)^i / i! (the Poisson tail)."""
    term = total = math.exp(-x / 2)
    for i in range(1, k // 2):
        term *= (x / 2) / i
        total += term
    return 1.0 - total


def _chi2_quantile(p: float, k: int) -> float:
    """The p-quantile of the chi-square distribution with even k degrees of freedom (Garwood's
    interval needs only 2k and 2k + 2), by bisection on the exact CDF (to 1e-12 relative)."""
    if k % 2 or k < 2:
        raise ValueError(f'degrees of freedom {k}: an even number >= 2 is needed')
    lo, hi = 0.0, max(10.0, 4.0 * k)
    while chi2_cdf_even(hi, k) < p:
        hi *= 2
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if chi2_cdf_even(mid, k) < p else (lo, mid)
    return 0.5 * (lo + hi)


def poisson_rate(k: int, exposure: float, level: float = 0.95) -> dict:
    """Rate k / exposure of k events seen over ``exposure`` (e.g. arm-seconds at risk) with
    Garwood's exact interval chi2((1-level)/2, 2k) / 2T .. chi2((1+level)/2, 2k + 2) / 2T."""
    a = 1.0 - level
    lo = _chi2_quantile(a / 2, 2 * k) / (2 * exposure) if k > 0 else 0.0
    hi = _chi2_quantile(1 - a / 2, 2 * k + 2) / (2 * exposure)
    return {'events': int(k), 'exposure': float(exposure), 'rate': k / exposure,
            'lo': float(lo), 'hi': float(hi), 'level': level}


def range_quantile(k: int, level: float = 0.95, draws: int = 200_000, seed: int = 0) -> float:
    """The ``level`` quantile of the range (max - min) of k independent standard normals, by
    seeded Monte Carlo (k = 8: 4.29 at 95 %, the studentized range with infinite degrees of
    freedom): k means that do not depend on a parameter spread this much, in standard errors."""
    z = np.random.default_rng(seed).standard_normal((draws, k))
    return float(np.quantile(z.max(axis=1) - z.min(axis=1), level))


def series_mean(values, batches: int = 20) -> dict:
    """Mean of a correlated series (e.g. the local growth rates of a Lyapunov run) with its
    batch-means standard error: the series cut into ``batches`` equal batches, sd(batch means)
    / sqrt(batches); NaN with fewer than 2 batches of at least 2 values."""
    v = np.asarray(values, float)
    out = {'mean': float(v.mean()) if len(v) else math.nan, 'se': math.nan,
           'batches': 0, 'n': len(v)}
    size = len(v) // batches if batches > 0 else 0
    if batches < 2 or size < 2:
        return out
    means = v[:size * batches].reshape(batches, size).mean(axis=1)
    return dict(out, se=float(means.std(ddof=1) / math.sqrt(batches)), batches=batches)
