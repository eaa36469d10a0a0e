"""The largest Lyapunov exponent by two-trajectory renormalisation (Benettin's method; no ROS).

Each run is a pair of arms in one :class:`.engine.Ensemble`: the same parameters and seed, so
the same object paths (an arm's objects depend only on its seed), the second put at a distance
d0 from the first after a transient, in the space of the state the engine integrates
(alpha, beta in rad, v_alpha, v_beta in rad/s, the variant's state, the biases b_i in m;
Euclidean norm, mixed units: the exponent does not depend on the norm). Every
``renorm_steps`` steps the distance d is measured, ln(d / d0) kept, and the second arm moved
back to distance d0 along the same direction. The exponent is the mean of ln(d / d0) over the
elapsed time (1/s). Both arms are advanced by the engine's own loops: the equations are not
written a second time. A third arm, an unperturbed copy of the first, checks the engine: it
must stay equal to the first bit for bit (an arm's numbers do not depend on its neighbours);
a run where it does not is flagged ``engine_fault`` and gets no exponent. With moving
objects the system is driven (non-autonomous) and the exponent is that of the arm given the
objects' paths.
"""
from __future__ import annotations

import math

import numpy as np

from . import following as fl
from .engine import Ensemble
from .params import Params


def _state(ens: Ensemble, rows) -> np.ndarray:
    return np.hstack([ens.arm[rows], ens.state[rows], ens.bias[rows]])


def _put(ens: Ensemble, rows, x: np.ndarray) -> None:
    na, ns = ens.arm.shape[1], ens.state.shape[1]
    ens.arm[rows] = x[:, :na]
    ens.state[rows] = x[:, na:na + ns]
    ens.bias[rows] = x[:, na + ns:]


def largest_exponent(params_list: list[Params], steps: int, *, d0: float = 1e-8,
                     renorm_steps: int = 100, transient_steps: int = 0,
                     kernel: str = 'auto') -> list[dict]:
    """The largest Lyapunov exponent of each parameter set (its seed also draws the direction
    of the first perturbation). ``steps`` after ``transient_steps``, renormalised every
    ``renorm_steps`` steps. Returns per run: ``exponent`` (1/s), ``growth`` (ln(d / d0) of each
    interval), ``interval_s`` (the renormalisation interval, s), ``finite`` (False when a
    distance was not finite or zero: the exponent is then NaN), ``runaway`` (the first arm's
    f passed the scheme's stability limit, :mod:`.stability`) and ``engine_fault`` (the
    unperturbed copy left the first arm: no exponent)."""
    arms = [p for p in params_list for _ in range(3)]
    ens = Ensemble(arms, episode_capacity=16, kernel=kernel)
    if transient_steps > 0:
        ens.advance(transient_steps)        # the three arms of a run stay equal, bit for bit
    a, c, b = (np.arange(j, len(arms), 3) for j in range(3))
    fault = np.zeros(len(params_list), bool)
    x = _state(ens, a)
    direction = np.stack([np.random.Generator(np.random.PCG64([int(p.seed), 1])).standard_normal(
        x.shape[1]) for p in params_list])
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    _put(ens, b, x + d0 * direction)
    m = max(1, int(steps) // int(renorm_steps))
    growth = np.zeros((m, len(params_list)))
    finite = np.ones(len(params_list), bool)
    for k in range(m):
        ens.advance(renorm_steps)
        xa, xb = _state(ens, a), _state(ens, b)
        fault |= ~np.all(xa == _state(ens, c), axis=1)
        diff = xb - xa
        d = np.linalg.norm(diff, axis=1)
        ok = np.isfinite(d) & (d > 0)
        finite &= ok
        growth[k] = np.where(ok, np.log(np.where(ok, d, 1.0) / d0), np.nan)
        scale = np.where(ok, d0 / np.where(ok, d, 1.0), 0.0)[:, None]
        fresh = np.where(ok[:, None], diff * scale, d0 * direction)
        _put(ens, b, xa + fresh)
    out = []
    runaway = ens.stats[a, fl.RUNAWAY_AT] > 0
    for j, p in enumerate(params_list):
        T = renorm_steps * p.dt
        g = growth[:, j]
        ok = finite[j] and not fault[j]
        out.append({'seed': int(p.seed), 'exponent': float(g.mean() / T) if ok else math.nan,
                    'growth': g.astype(np.float32), 'interval_s': T,
                    'finite': bool(finite[j]), 'runaway': bool(runaway[j]),
                    'engine_fault': bool(fault[j])})
    return out
