"""The fast ensemble kernel: blocks of arms advanced in lock-step, the arm index innermost.

This is a second implementation of the physics of :mod:`arm_selforg.core.model` (Eqs. (1)-(8),
Euler and RK4), laid out for SIMD: a block holds up to ``BLOCK`` arms as structure-of-arrays
(row = quantity, column = arm), and every stage of a step is a loop over the arms of the block,
which LLVM vectorises (AVX2/AVX-512). ``model.py`` stays the readable reference;
``test/test_fast_kernel.py`` keeps the two in agreement (trajectories to 1e-9 over 500 steps,
statistics over long runs).

What is shared, what is written out: the DT biases (:func:`model.step_bias`), the start of a
segment (:func:`objects.draw_segment`) and the close of an episode
(:func:`following.close_episode`) are called as they are. The per-step parts of
:func:`objects.move_objects` (step, reflection at the disc), :func:`following.track` and
:func:`model.is_following` are written out here on the block's arrays, same operations in the
same order: calling them would take an array view per arm and step, and each view costs atomic
reference counting that was measured to cost more than the physics. ``test_fast_kernel.py``
checks the objects and the random-number consumption bit for bit against the reference kernel.

Numba's cache keys on each function's own file only: after editing this file, delete
``arm_selforg/core/__pycache__/engine.*`` (or the whole folder) so that the engine's cached
kernels are rebuilt.

Bit-identity: every floating-point operation here is exactly rounded (no fast-math flags,
explicit FMA), so the SIMD body of a loop and its scalar remainder compute the same bits, and an
arm's numbers do not depend on the block it sits in nor on the arms beside it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import following as fl
from .model import (AT, DT, DT_VARIANT, E_T, ED, EULER, F_0, KAPPA_R, KAPPA_V, L1, L2, M_CV,
                    M_PV, MU, N_P, R_AREA, S_R, S_V, TAU_F, TAU_T, TAU_THETA, TP, U_M,
                    V_TAR_MAX, hand_position, step_bias)
from .objects import DRAWS_PER_SEGMENT, draw_segment
from .vecmath import exp, flush_subnormals_on, restore, sincos, tanh

BLOCK = 8
"""Arms per block: two AVX2 vectors of float64 (one AVX-512 vector)."""

_OPT = dict(cache=True, error_model='numpy')

# rows of the per-block scratch array S
_RX, _RY, _J0, _J1, _J2, _J3, _BEST, _ACC, _GX, _GY, _SUF = range(11)
# rows of a stage result K (right-hand side and observables)
_DA, _DB, _DVA, _DVB, _DD0, _DD1, _U, _F, _VX, _VY, _NEAR = range(11)
N_K = 11

# --- one flat buffer per block --------------------------------------------------------------
# Everything a block works on lives in one float64 buffer ``B`` at these compile-time offsets
# (quantity r of lane j at OFFSET + r * BLOCK + j; object i of lane j at OFFSET + i * BLOCK + j,
# room for N_MAX objects). One array instead of thirty: no reference counting per call (an
# atomic operation for every array argument of every inlined call, which cost more than the
# physics), and constant distances between all accesses, so LLVM vectorises the loops over the
# lanes without run-time overlap checks.
N_MAX = 64                                  # params.py: n_targets <= 64
_W = BLOCK
PB = 0                                      # parameter vector p, N_P rows
var = PB + N_P * _W                         # variant code
mov = var + _W                              # 1.0: objects move (M-PV, M-CV)
FOL = mov + _W                              # Eq. (9) holds
HX = FOL + _W                               # hand position after the step (histogram)
HY = HX + _W
X = HY + _W                                 # state alpha, beta, v_alpha, v_beta, d0, d1
XS = X + 6 * _W                             # RK4 stage state
S = XS + 6 * _W                             # scratch rows _RX..
K1 = S + 11 * _W                            # stage results, N_K rows each
K2 = K1 + N_K * _W
K3 = K2 + N_K * _W
K4 = K3 + N_K * _W
OBS = K4 + N_K * _W                         # U, f, |v_arm|, nearest at the start of the step
TX = OBS + 4 * _W                           # objects: N_MAX rows each from here on
TY = TX + N_MAX * _W
VX = TY + N_MAX * _W
VY = VX + N_MAX * _W
BIAS = VY + N_MAX * _W
LEFT = BIAS + N_MAX * _W
SX = LEFT + N_MAX * _W
SY = SX + N_MAX * _W
DX = SY + N_MAX * _W
DY = DX + N_MAX * _W
T2 = DY + N_MAX * _W
G = T2 + N_MAX * _W
PRE = G + N_MAX * _W
RR = PRE + N_MAX * _W
B_SIZE = RR + N_MAX * _W


@njit(inline='always', **_OPT)
def rates_block(B, n, X, OX, OY, K):
    """Right-hand side of Eq. (5) for the ``m`` arms of a block (lanes 0..m-1).

    All arrays are flat: quantity ``r`` of lane ``j`` at ``r * BLOCK + j`` (``X`` rows alpha,
    beta, v_alpha, v_beta, d0, d1; ``PB`` rows as ``model.py``'s parameter indices; ``S`` and
    ``K`` rows as ``_RX..`` and ``_DA..``), object ``i`` of lane ``j`` at ``i * BLOCK + j``.
    Writes K: da, db, dva, dvb, dd0, dd1, U, f, hand velocity (vx, vy), nearest object.
    Same formulas and operation order as :func:`model.rates`.

    Why flat 1-D arrays and many small loops: LLVM vectorises a loop over the lanes only when
    it can rule out overlapping reads and writes; constant row offsets in one array, and a few
    distinct arrays per loop (checked at run time), are what it manages. Row views (``A[i]``)
    would cost an atomic reference count each.
    """
    W = BLOCK
    for j in range(W):
        a, b = B[X + 0 * W + j], B[X + 1 * W + j]
        l1, l2 = B[PB + L1 * W + j], B[PB + L2 * W + j]
        sa, ca = sincos(a)
        sba, cba = sincos(b - a)
        B[S + _RX * W + j] = l1 * ca - l2 * cba
        B[S + _RY * W + j] = l1 * sa + l2 * sba
        B[S + _J0 * W + j] = -l1 * sa - l2 * sba
        B[S + _J1 * W + j] = l1 * ca - l2 * cba
        B[S + _J2 * W + j] = l2 * sba
        B[S + _J3 * W + j] = l2 * cba
        B[S + _BEST * W + j] = 1e300
        B[S + _ACC * W + j] = 1.0
        B[K + _NEAR * W + j] = 0.0
    for i in range(n):
        o = i * W
        fi = float(i)
        for j in range(W):
            q = o + j
            dx, dy = B[S + _RX * W + j] - B[OX + q], B[S + _RY * W + j] - B[OY + q]
            d2 = dx * dx + dy * dy
            B[DX + q], B[DY + q] = dx, dy
            best = B[S + _BEST * W + j]
            closer = d2 < best
            B[S + _BEST * W + j] = d2 if closer else best
            B[K + _NEAR * W + j] = fi if closer else B[K + _NEAR * W + j]
            bb = B[BIAS + q]
            s_r, k_r = B[PB + S_R * W + j], B[PB + KAPPA_R * W + j]
            x = math.sqrt(d2 + bb * bb) / s_r
            th = tanh(x)
            t = k_r * th
            t2 = t * t
            B[T2 + q] = t2
            # tanhc(x) = tanh(x)/x, x >= 0: both sides computed, then selected, so that the
            # loop has no branch around a division (LLVM would not vectorise it)
            small = x < 1e-4
            tc_small = 1.0 - x * x / 3.0
            tc_big = th / (1.0 if small else x)
            tc = tc_small if small else tc_big
            B[G + q] = 2.0 * k_r * k_r * (1.0 - th * th) * tc / (s_r * s_r)
            acc = B[S + _ACC * W + j]
            B[PRE + q] = acc
            B[S + _ACC * W + j] = acc * t2
    for j in range(W):
        B[S + _GX * W + j], B[S + _GY * W + j], B[S + _SUF * W + j] = 0.0, 0.0, 1.0
    for i in range(n - 1, -1, -1):
        o = i * W
        for j in range(W):
            q = o + j
            suf = B[S + _SUF * W + j]
            w = B[G + q] * B[PRE + q] * suf
            B[S + _GX * W + j] += w * B[DX + q]
            B[S + _GY * W + j] += w * B[DY + q]
            B[S + _SUF * W + j] = suf * B[T2 + q]
    for j in range(W):
        um = B[PB + U_M * W + j]
        u = um * B[S + _ACC * W + j]
        gx, gy = B[S + _GX * W + j], B[S + _GY * W + j]
        j0, j1 = B[S + _J0 * W + j], B[S + _J1 * W + j]
        j2, j3 = B[S + _J2 * W + j], B[S + _J3 * W + j]
        gu_a = um * (gx * j0 + gy * j1)
        gu_b = um * (gx * j2 + gy * j3)
        v = B[var + j]
        d0, d1 = B[X + 4 * W + j], B[X + 5 * W + j]
        e = exp(-B[PB + MU * W + j] * u)
        e_t = B[PB + E_T * W + j]
        # Eqs. (6)-(8) and DT for every lane, then selected by the lane's variant (no branches
        # around divisions, see above); same expressions as model.dissipation(_rates)
        f0 = B[PB + F_0 * W + j]
        r_ed = (e_t - u) / B[PB + TAU_F * W + j]
        r_tp0 = (e_t - d1) / B[PB + TAU_F * W + j]
        r_tp1 = (u - d1) / B[PB + TAU_T * W + j]
        r_at = (e_t - u) / B[PB + TAU_THETA * W + j]
        f_at = f0 * (d0 - u) * e
        is_ed, is_tp, is_at = v == ED, v == TP, v == AT
        f = d0 * e if is_ed else (d0 if is_tp else (f_at if is_at else f0))
        dd0 = r_ed if is_ed else (r_tp0 if is_tp else (r_at if is_at else 0.0))
        dd1 = r_tp1 if is_tp else 0.0
        kv, sv = B[PB + KAPPA_V * W + j], B[PB + S_V * W + j]
        ta = kv * tanh(B[X + 2 * W + j] / sv)
        tb = kv * tanh(B[X + 3 * W + j] / sv)
        B[K + _DA * W + j], B[K + _DB * W + j] = ta, tb
        B[K + _DVA * W + j], B[K + _DVB * W + j] = f * ta - gu_a, f * tb - gu_b
        B[K + _DD0 * W + j], B[K + _DD1 * W + j] = dd0, dd1
        B[K + _U * W + j], B[K + _F * W + j] = u, f
        B[K + _VX * W + j] = j0 * ta + j2 * tb
        B[K + _VY * W + j] = j1 * ta + j3 * tb


@njit(inline='always', **_OPT)
def _stage_state(B, XS, X, K, c):
    """XS = X + c dt K for the six state rows (RK4 stages)."""
    W = BLOCK
    for r in range(6):
        for j in range(W):
            B[XS + r * W + j] = B[X + r * W + j] + c * B[PB + DT * W + j] * B[K + r * W + j]


@njit(inline='always', **_OPT)
def _stage_objects(B, n, c):
    """Objects where their velocity puts them after c dt (RK4 stages)."""
    W = BLOCK
    for i in range(n):
        for j in range(W):
            q = i * W + j
            B[SX + q] = B[TX + q] + c * B[PB + DT * W + j] * B[VX + q]
            B[SY + q] = B[TY + q] + c * B[PB + DT * W + j] * B[VY + q]


@njit(inline='always', **_OPT)
def step_block(B, n, method):
    """One step dt of Eq. (5) for the block, in place in ``X``; the observables at the start
    of the step go to OBS rows (U, f, |v_arm|, nearest). Same scheme as :func:`model.step_arm`.
    """
    W = BLOCK
    rates_block(B, n, X, TX, TY, K1)
    for j in range(W):
        vx, vy = B[K1 + _VX * W + j], B[K1 + _VY * W + j]
        B[OBS + 0 * W + j], B[OBS + 1 * W + j] = B[K1 + _U * W + j], B[K1 + _F * W + j]
        B[OBS + 2 * W + j] = math.sqrt(vx * vx + vy * vy)
        B[OBS + 3 * W + j] = B[K1 + _NEAR * W + j]
    if method == EULER:
        for r in range(6):
            for j in range(W):
                B[X + r * W + j] = B[X + r * W + j] + B[PB + DT * W + j] * B[K1 + r * W + j]
        return
    _stage_objects(B, n, 0.5)
    _stage_state(B, XS, X, K1, 0.5)
    rates_block(B, n, XS, SX, SY, K2)
    _stage_state(B, XS, X, K2, 0.5)
    rates_block(B, n, XS, SX, SY, K3)
    _stage_objects(B, n, 1.0)
    _stage_state(B, XS, X, K3, 1.0)
    rates_block(B, n, XS, SX, SY, K4)
    for r in range(6):
        for j in range(W):
            q = r * W + j
            w = B[PB + DT * W + j] / 6.0
            B[X + q] = B[X + q] + w * (B[K1 + q] + 2.0 * B[K2 + q] + 2.0 * B[K3 + q] + B[K4 + q])


@njit(**_OPT)
def advance_block(k0, m, target, done, variant, motion, method, P, arm, diss, tx, ty, vx, vy,
                  left, bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                  every):
    """Advance arms k0..k0+m-1 together until they reach ``target`` steps or one of them runs
    low on random numbers (the engine refills and calls again). The arms of a block always
    share ``done`` (they start together and stop together)."""
    csr = flush_subnormals_on()
    n = tx.shape[1]
    W = BLOCK
    if n > N_MAX:
        raise ValueError('fast kernel: more than N_MAX objects per arm')
    B = np.zeros(B_SIZE)
    for j in range(m):
        k = k0 + j
        for r in range(N_P):
            B[PB + r * W + j] = P[k, r]
        B[var + j] = variant[k]
        B[mov + j] = 1 if motion[k] == M_PV or motion[k] == M_CV else 0
        for r in range(4):
            B[X + r * W + j] = arm[k, r]
        B[X + 4 * W + j], B[X + 5 * W + j] = diss[k, 0], diss[k, 1]
        for i in range(n):
            q = i * W + j
            B[TX + q], B[TY + q], B[VX + q], B[VY + q] = tx[k, i], ty[k, i], vx[k, i], vy[k, i]
            B[BIAS + q], B[LEFT + q] = bias[k, i], left[k, i]
    # padding lanes: copies of lane 0 whose objects stay put; computed with the others (every
    # loop over lanes runs BLOCK wide, so LLVM emits one SIMD body and no scalar remainder),
    # never read back
    for j in range(m, W):
        for r in range(N_P):
            B[PB + r * W + j] = B[PB + r * W]
        B[var + j] = B[var + 0]
        for r in range(6):
            B[X + r * W + j] = B[X + r * W]
        for i in range(n):
            q = i * W
            B[TX + q + j], B[TY + q + j] = B[TX + q], B[TY + q]
            B[BIAS + q + j], B[LEFT + q + j] = B[BIAS + q], B[LEFT + q]
    b1 = np.empty(n)
    d_vx, d_vy, d_left = np.empty(1), np.empty(1), np.empty(1)
    nbins = hist.shape[1]
    nrow = trace.shape[1]
    need = DRAWS_PER_SEGMENT * n
    nrand = rand.shape[1]
    step = done[k0]
    while step < target:
        low = False
        for j in range(m):
            if cursor[k0 + j] + need > nrand:
                low = True
        if low:
            break
        tr = nrow > 0 and step % every == 0 and step // every < nrow
        if tr:
            for j in range(m):
                row = trace[k0 + j, step // every]
                row[0] = step * P[k0 + j, DT]
                for r in range(6):
                    row[1 + r] = B[X + r * W + j]
        step_block(B, n, method)
        for j in range(W):   # Eq. (9), as model.is_following
            B[FOL + j] = 1 if (B[OBS + 0 * W + j] < B[PB + E_T * W + j]
                               and B[OBS + 1 * W + j] < 0.0
                               and B[OBS + 2 * W + j] < B[PB + V_TAR_MAX * W + j]) else 0
        for j in range(m):
            k = k0 + j
            follow = B[FOL + j] == 1
            nearest = int(B[OBS + 3 * W + j])
            # following.track for arm k, written out on the ensemble arrays: a call or row
            # views would cost atomic reference counts per arm and step (more than all this)
            t_step = stats[k, fl.N_STEPS]
            stats[k, fl.N_STEPS] = t_step + 1
            if follow:
                stats[k, fl.N_CLOSE] += 1
                if stats[k, fl.IN_EPISODE] == 0:
                    stats[k, fl.IN_EPISODE] = 1
                    stats[k, fl.EPISODE_START] = t_step
                    for i in range(n):
                        counts[k, i] = 0
                counts[k, nearest] += 1
            elif stats[k, fl.IN_EPISODE] == 1:      # rare: the episode ends
                fl.close_episode(stats[k], counts[k], episodes[k], t_step)
            if B[var + j] == DT_VARIANT:
                for i in range(n):
                    b1[i] = B[BIAS + i * W + j]
                step_bias(b1, weights[k], follow, nearest, P[k])
                for i in range(n):
                    B[BIAS + i * W + j] = b1[i]
            if tr:
                p = P[k]
                row = trace[k, step // every]
                rx, ry = hand_position(row[1], row[2], p[L1], p[L2])
                row[7], row[8], row[9] = B[OBS + 0 * W + j], B[OBS + 1 * W + j], B[OBS + 2 * W + j]
                row[10], row[11] = follow, nearest
                for i in range(n):
                    q = i * W + j
                    row[12 + 3 * i] = B[TX + q]
                    row[13 + 3 * i] = B[TY + q]
                    row[14 + 3 * i] = math.hypot(rx - B[TX + q], ry - B[TY + q])
                    row[12 + 3 * n + i] = B[BIAS + q]
        # the objects, as objects.move_objects: a step, reflection at the disc, new segments
        events = 0
        for i in range(n):
            for j in range(W):
                q = i * W + j
                h = B[PB + DT * W + j]
                x, y = B[TX + q] + h * B[VX + q], B[TY + q] + h * B[VY + q]
                r = math.sqrt(x * x + y * y)
                lf = B[LEFT + q] - h
                moving = B[mov + j] == 1
                B[RR + q] = r
                B[TX + q] = x if moving else B[TX + q]
                B[TY + q] = y if moving else B[TY + q]
                B[LEFT + q] = lf if moving else B[LEFT + q]
                events += 1 if moving and (r > B[PB + R_AREA * W + j] or lf <= 0.0) else 0
        if events > 0:       # rare: in object order per arm, as the reference
            for j in range(m):
                if B[mov + j] == 0:
                    continue
                k = k0 + j
                r_area = B[PB + R_AREA * W + j]
                for i in range(n):
                    q = i * W + j
                    r = B[RR + q]
                    if r > r_area:
                        x, y = B[TX + q], B[TY + q]
                        nx, ny = x / r, y / r
                        vn = B[VX + q] * nx + B[VY + q] * ny
                        B[VX + q] -= 2.0 * vn * nx
                        B[VY + q] -= 2.0 * vn * ny
                        back = 2.0 * r_area - r
                        B[TX + q], B[TY + q] = nx * back, ny * back
                    if B[LEFT + q] <= 0.0:
                        c = cursor[k]
                        draw_segment(0, d_vx, d_vy, d_left, motion[k], P[k], rand[k, c],
                                     rand[k, c + 1], rand[k, c + 2])
                        B[VX + q], B[VY + q], B[LEFT + q] = d_vx[0], d_vy[0], d_left[0]
                        cursor[k] = c + DRAWS_PER_SEGMENT
        if nbins > 0:  # rho(R_i) of the state after the step (arm and objects at t + dt)
            for j in range(W):
                l1, l2 = B[PB + L1 * W + j], B[PB + L2 * W + j]
                sa, ca = sincos(B[X + 0 * W + j])
                sba, cba = sincos(B[X + 1 * W + j] - B[X + 0 * W + j])
                B[HX + j] = l1 * ca - l2 * cba
                B[HY + j] = l1 * sa + l2 * sba
            for i in range(n):
                for j in range(W):
                    q = i * W + j
                    dx, dy = B[HX + j] - B[TX + q], B[HY + j] - B[TY + q]
                    B[RR + q] = math.sqrt(dx * dx + dy * dy)
            for j in range(m):
                k = k0 + j
                hmax = B[PB + R_AREA * W + j] + B[PB + L1 * W + j] + B[PB + L2 * W + j]
                for i in range(n):
                    hb = int(B[RR + i * W + j] / hmax * nbins)
                    if hb >= nbins:
                        hb = nbins - 1
                    hist[k, hb] += 1
        step += 1
    for j in range(m):
        k = k0 + j
        done[k] = step
        for r in range(4):
            arm[k, r] = B[X + r * W + j]
        diss[k, 0], diss[k, 1] = B[X + 4 * W + j], B[X + 5 * W + j]
        for i in range(n):
            q = i * W + j
            tx[k, i], ty[k, i], vx[k, i], vy[k, i] = B[TX + q], B[TY + q], B[VX + q], B[VY + q]
            bias[k, i], left[k, i] = B[BIAS + q], B[LEFT + q]
    restore(csr)
