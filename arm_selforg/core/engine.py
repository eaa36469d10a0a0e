"""The ensemble engine: many independent arms advanced together by one compiled kernel.

A single run is an ensemble of one; the numbers of an arm do not depend on which other arms
run beside it (``test/test_core_model.py`` and ``test/test_fast_kernel.py`` show it). Arms are
split over the machine's cores with numba's ``prange``; each arm's random numbers come, in
order, from its own ``numpy.random.Generator(PCG64(seed))``, buffered in blocks so that the
kernel never calls Python.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from . import following as fl
from .model import (DT, DT_VARIANT, INTEGRATOR_CODE, MOTION_CODE, N_P, R_AREA,
                    VARIANT_CODE, L1, L2, hand_position, is_following, parameter_vector,
                    step_arm, step_bias)
from .fast import BLOCK, advance_block
from .objects import DRAWS_PER_SEGMENT, initial_objects, move_objects
from .params import Params

RAND_BLOCK = 4096
"""Random numbers buffered per arm between returns to Python."""

TRACE_COLUMNS = ('t', 'alpha', 'beta', 'v_alpha', 'v_beta', 'd0', 'd1', 'U', 'f', 'v_arm',
                 'following', 'nearest')
"""Trace columns; after them x_i, y_i, R_i for each object i, then b_i."""


@njit(cache=True)
def _advance_arm(k, target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy, left,
                 bias, weights, rand, cursor, stats, counts, episodes, hist, trace, every):
    """Advance arm k until ``done[k] == target`` or its random buffer runs low."""
    p = P[k]
    n = tx.shape[1]
    t2, pre, sx, sy = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    nbins = hist.shape[1]
    hmax = p[R_AREA] + p[L1] + p[L2]
    nrow = trace.shape[1]
    need = DRAWS_PER_SEGMENT * n
    a, d = arm[k], diss[k]
    x, y, u_x, u_y, lft, b = tx[k], ty[k], vx[k], vy[k], left[k], bias[k]
    while done[k] < target:
        if cursor[k] + need > rand.shape[1]:
            return
        step = done[k]
        if nrow > 0 and step % every == 0 and step // every < nrow:
            row = trace[k, step // every]
            row[0] = step * p[DT]
            row[1], row[2], row[3], row[4], row[5], row[6] = a[0], a[1], a[2], a[3], d[0], d[1]
        u, f, speed, nearest = step_arm(variant[k], method, a, d, x, y, u_x, u_y, b, p,
                                        t2, pre, sx, sy)
        follow = is_following(u, f, speed, p)
        fl.track(stats[k], counts[k], episodes[k], follow, nearest)
        if variant[k] == DT_VARIANT:
            step_bias(b, weights[k], follow, nearest, p)
        if nrow > 0 and step % every == 0 and step // every < nrow:
            # the arm state was stored before the step; these observables belong to it too
            row = trace[k, step // every]
            rx, ry = hand_position(row[1], row[2], p[L1], p[L2])
            row[7], row[8], row[9], row[10], row[11] = u, f, speed, follow, nearest
            for i in range(n):
                row[12 + 3 * i] = x[i]
                row[13 + 3 * i] = y[i]
                row[14 + 3 * i] = math.hypot(rx - x[i], ry - y[i])
                row[12 + 3 * n + i] = b[i]
        cursor[k] = move_objects(x, y, u_x, u_y, lft, motion[k], p, rand[k], cursor[k])
        done[k] = step + 1
        if nbins > 0:  # rho(R_i) of the state after the step (arm and objects at t + dt)
            rx, ry = hand_position(a[0], a[1], p[L1], p[L2])
            for i in range(n):
                j = int(math.hypot(rx - x[i], ry - y[i]) / hmax * nbins)
                if j >= nbins:
                    j = nbins - 1
                hist[k, j] += 1


@njit(parallel=True, cache=True)
def _advance(target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy, left, bias,
             weights, rand, cursor, stats, counts, episodes, hist, trace, every):
    for k in prange(arm.shape[0]):
        _advance_arm(k, target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy,
                     left, bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                     every)


@njit(parallel=True, cache=True)
def _advance_fast(target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy, left,
                  bias, weights, rand, cursor, stats, counts, episodes, hist, trace, every):
    """The fast kernel (:mod:`arm_selforg.core.fast`): blocks of BLOCK arms over the cores."""
    R = arm.shape[0]
    for blk in prange((R + BLOCK - 1) // BLOCK):
        k0 = blk * BLOCK
        advance_block(k0, min(BLOCK, R - k0), target, done, variant, motion, method, P, arm,
                      diss, tx, ty, vx, vy, left, bias, weights, rand, cursor, stats, counts,
                      episodes, hist, trace, every)


@njit(cache=True)
def _advance_fast_serial(target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy,
                         left, bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                         every):
    """:func:`_advance_fast` on the calling thread: for a single block (one to BLOCK arms),
    where a parallel region only adds the cost of waking and parking the other threads."""
    R = arm.shape[0]
    for blk in range((R + BLOCK - 1) // BLOCK):
        k0 = blk * BLOCK
        advance_block(k0, min(BLOCK, R - k0), target, done, variant, motion, method, P, arm,
                      diss, tx, ty, vx, vy, left, bias, weights, rand, cursor, stats, counts,
                      episodes, hist, trace, every)


KERNELS = {'fast': _advance_fast, 'reference': _advance}
"""``fast``: the SIMD block kernel (default); ``reference``: one arm at a time through
:func:`model.step_arm` (readable, slower; the fast kernel is tested against it)."""


def initial_dissipation_state(params: Params) -> tuple[float, float]:
    """Initial (d0, d1); the paper gives none (docs/CHOICES.md): ED f0 = 0; TP f = 0 and
    U_T = U_m (as far from every object); AT U_theta = E_t."""
    return {
        'ED': (0.0, 0.0),
        'TP': (0.0, params.U_m),
        'AT': (params.E_t, 0.0),
        'DT': (0.0, 0.0),
    }[params.variant]


@dataclass
class RunResult:
    """What one run gives: the Eq. (9) statistics, its episodes and optional histogram/trace."""

    params: Params
    steps: int
    stats: np.ndarray
    episodes: np.ndarray          # rows (start step, end step exclusive, target)
    hist: np.ndarray | None = None        # counts of R_i over bins of [0, r_area + L]
    hist_edges: np.ndarray | None = None  # bin edges (m)
    trace: np.ndarray | None = None       # rows per TRACE_COLUMNS (+ x_i, y_i, R_i, b_i)
    final_arm: np.ndarray = field(default_factory=lambda: np.zeros(4))
    final_diss: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def p_close(self) -> float:
        return fl.p_close(self.stats)

    @property
    def p_new(self) -> float:
        return fl.p_new(self.stats)

    @property
    def n_episodes(self) -> int:
        return int(self.stats[fl.N_EPISODES])

    @property
    def episodes_truncated(self) -> bool:
        return bool(self.stats[fl.OVERFLOW])

    def summary(self) -> dict:
        return {'p_close': self.p_close, 'p_new': self.p_new, 'episodes': self.n_episodes,
                'steps': self.steps, 'seed': self.params.seed, 'variant': self.params.variant}


class Ensemble:
    """Independent arms sharing n_targets and integrator, advanced together.

    ``params_list``: one validated :class:`Params` per arm (seeds, variants and parameter
    values may all differ). ``hist_bins`` > 0 accumulates rho(R_i); ``trace_every`` > 0 keeps
    every k-th step of each arm (``trace_rows`` rows at most); ``episode_capacity`` episodes
    are kept per arm (counts stay exact beyond it). ``kernel``: 'fast' (default) or
    'reference' (see :data:`KERNELS`).
    """

    def __init__(self, params_list: list[Params], *, hist_bins: int = 0, trace_every: int = 0,
                 trace_rows: int = 0, episode_capacity: int = 10_000, kernel: str = 'fast'):
        if not params_list:
            raise ValueError('an ensemble needs at least one parameter set')
        n = params_list[0].n_targets
        method = params_list[0].integrator
        for prm in params_list:
            if prm.n_targets != n or prm.integrator != method:
                raise ValueError('all arms of an ensemble need the same n_targets and '
                                 'integrator (run_many groups them)')
        if kernel not in KERNELS:
            raise ValueError(f'kernel {kernel!r}: allowed one of {", ".join(KERNELS)}')
        self.kernel = kernel
        R = len(params_list)
        self.params_list = list(params_list)
        self.n = n
        self.method = INTEGRATOR_CODE[method]
        self.P = np.stack([parameter_vector(prm) for prm in params_list])
        assert self.P.shape[1] == N_P
        self.variant = np.array([VARIANT_CODE[prm.variant] for prm in params_list], np.int64)
        self.motion = np.array([MOTION_CODE[prm.target_motion] for prm in params_list],
                               np.int64)
        self.arm = np.array([[prm.alpha0, prm.beta0, prm.v_alpha0, prm.v_beta0]
                             for prm in params_list], dtype=float)
        self.diss = np.array([initial_dissipation_state(prm) for prm in params_list],
                             dtype=float)
        self.generators = [np.random.Generator(np.random.PCG64(prm.seed))
                           for prm in params_list]
        objs = [initial_objects(prm, g) for prm, g in zip(params_list, self.generators)]
        self.tx, self.ty, self.vx, self.vy, self.left = (
            np.stack([o[j] for o in objs]) for j in range(5))
        self.bias = np.zeros((R, n))
        self.weights = np.array([prm.b_weights or [1.0] * n for prm in params_list],
                                dtype=float)
        self.rand = np.stack([g.random(RAND_BLOCK) for g in self.generators])
        self.cursor = np.zeros(R, np.int64)
        self.done = np.zeros(R, np.int64)
        self.stats = np.zeros((R, fl.N_STATS), np.int64)
        self.counts = np.zeros((R, n), np.int64)
        self.episodes = np.zeros((R, episode_capacity, 3), np.int64)
        self.hist = np.zeros((R, hist_bins), np.int64)
        self.hist_range = np.array([prm.r_area + prm.L for prm in params_list])
        self.trace_every = max(int(trace_every), 1)
        rows = int(trace_rows) if trace_every > 0 else 0
        self.trace = np.zeros((R, rows, len(TRACE_COLUMNS) + 4 * n)) if rows else \
            np.zeros((R, 0, 0))

    @property
    def steps_done(self) -> int:
        return int(self.done.min())

    def advance(self, steps: int) -> None:
        """Advance every arm by ``steps`` steps."""
        target = self.steps_done + int(steps)
        while True:
            kernel = KERNELS[self.kernel]
            if kernel is _advance_fast and self.arm.shape[0] <= BLOCK:
                kernel = _advance_fast_serial
            kernel(target, self.done, self.variant, self.motion, self.method, self.P,
                   self.arm, self.diss, self.tx, self.ty, self.vx, self.vy, self.left,
                   self.bias, self.weights, self.rand, self.cursor, self.stats, self.counts,
                   self.episodes, self.hist, self.trace, self.trace_every)
            short = np.nonzero(self.done < target)[0]
            if short.size == 0:
                return
            for k in short:          # refill: keep the unread numbers, append fresh ones
                c = self.cursor[k]
                rest = RAND_BLOCK - c
                self.rand[k, :rest] = self.rand[k, c:]
                self.rand[k, rest:] = self.generators[k].random(c)
                self.cursor[k] = 0

    def results(self) -> list[RunResult]:
        """Per-arm results; an episode still open is closed at the last step."""
        out = []
        for k, prm in enumerate(self.params_list):
            stats, counts, eps = self.stats[k].copy(), self.counts[k].copy(), \
                self.episodes[k].copy()
            fl.finish(stats, counts, eps)
            kept = min(int(stats[fl.N_EPISODES]), eps.shape[0])
            hist = edges = None
            if self.hist.shape[1]:
                hist = self.hist[k].copy()
                edges = np.linspace(0.0, self.hist_range[k], self.hist.shape[1] + 1)
            trace = None
            if self.trace.shape[1]:
                rows = min(self.trace.shape[1], -(-int(self.done[k]) // self.trace_every))
                trace = self.trace[k, :rows].copy()
            out.append(RunResult(prm, int(self.done[k]), stats, eps[:kept].copy(), hist, edges,
                                 trace, self.arm[k].copy(), self.diss[k].copy()))
        return out


def run(params: Params, steps: int, **options) -> RunResult:
    """One arm for ``steps`` steps (an ensemble of one); options as for :class:`Ensemble`."""
    ens = Ensemble([params], **options)
    ens.advance(steps)
    return ens.results()[0]


def run_many(params_list: list[Params], steps: int, *, chunk: int = 100_000, progress=None,
             **options) -> list[RunResult]:
    """Many arms, grouped into ensembles by (n_targets, integrator); results in input order.

    ``progress``: an object with ``update(arm_steps)`` (e.g. tqdm), called after each chunk.
    """
    groups: dict[tuple, list[int]] = {}
    for i, prm in enumerate(params_list):
        groups.setdefault((prm.n_targets, prm.integrator), []).append(i)
    results: list[RunResult | None] = [None] * len(params_list)
    for idx in groups.values():
        ens = Ensemble([params_list[i] for i in idx], **options)
        left = steps
        while left > 0:
            k = min(chunk, left)
            ens.advance(k)
            left -= k
            if progress is not None:
                progress.update(k * len(idx))
        for i, res in zip(idx, ens.results()):
            results[i] = res
    return results  # type: ignore[return-value]
