"""The fast ensemble kernel: blocks of arms advanced in lock-step, the arm index innermost.

This is a second implementation of the physics of :mod:`arm_selforg.core.model` (Eqs. (1)-(8),
Euler and RK4), laid out for SIMD: a block holds up to ``BLOCK`` arms as structure-of-arrays
(row = quantity, column = arm), and every stage of a step is a loop over the arms of the block,
which LLVM vectorises (AVX2/AVX-512). ``model.py`` stays the readable reference;
``test/test_fast_kernel.py`` keeps the two in agreement (trajectories to 1e-9 over 500 steps,
statistics over long runs).

What is shared, not copied: the following criterion :func:`model.is_following`, the Eq. (9)
bookkeeping :func:`following.track`, the DT biases :func:`model.step_bias` and the moving
objects :func:`objects.move_objects` (with its random-number consumption) are called per arm
exactly as the reference engine calls them. Only the right-hand side of Eq. (5) is rewritten,
with the transcendentals of :mod:`arm_selforg.core.vecmath`.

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


@njit(inline='always', **_OPT)
def rates_block(m, n, PB, var, X, OX, OY, BIAS, S, DX, DY, T2, G, PRE, K):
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
        a, b = X[0 * W + j], X[1 * W + j]
        l1, l2 = PB[L1 * W + j], PB[L2 * W + j]
        sa, ca = sincos(a)
        sba, cba = sincos(b - a)
        S[_RX * W + j] = l1 * ca - l2 * cba
        S[_RY * W + j] = l1 * sa + l2 * sba
        S[_J0 * W + j] = -l1 * sa - l2 * sba
        S[_J1 * W + j] = l1 * ca - l2 * cba
        S[_J2 * W + j] = l2 * sba
        S[_J3 * W + j] = l2 * cba
        S[_BEST * W + j] = 1e300
        S[_ACC * W + j] = 1.0
        K[_NEAR * W + j] = 0.0
    for i in range(n):
        o = i * W
        fi = float(i)
        for j in range(W):
            q = o + j
            dx, dy = S[_RX * W + j] - OX[q], S[_RY * W + j] - OY[q]
            d2 = dx * dx + dy * dy
            DX[q], DY[q] = dx, dy
            best = S[_BEST * W + j]
            closer = d2 < best
            S[_BEST * W + j] = d2 if closer else best
            K[_NEAR * W + j] = fi if closer else K[_NEAR * W + j]
            bb = BIAS[q]
            s_r, k_r = PB[S_R * W + j], PB[KAPPA_R * W + j]
            x = math.sqrt(d2 + bb * bb) / s_r
            th = tanh(x)
            t = k_r * th
            t2 = t * t
            T2[q] = t2
            # tanhc(x) = tanh(x)/x, x >= 0: both sides computed, then selected, so that the
            # loop has no branch around a division (LLVM would not vectorise it)
            small = x < 1e-4
            tc_small = 1.0 - x * x / 3.0
            tc_big = th / (1.0 if small else x)
            tc = tc_small if small else tc_big
            G[q] = 2.0 * k_r * k_r * (1.0 - th * th) * tc / (s_r * s_r)
            acc = S[_ACC * W + j]
            PRE[q] = acc
            S[_ACC * W + j] = acc * t2
    for j in range(W):
        S[_GX * W + j], S[_GY * W + j], S[_SUF * W + j] = 0.0, 0.0, 1.0
    for i in range(n - 1, -1, -1):
        o = i * W
        for j in range(W):
            q = o + j
            suf = S[_SUF * W + j]
            w = G[q] * PRE[q] * suf
            S[_GX * W + j] += w * DX[q]
            S[_GY * W + j] += w * DY[q]
            S[_SUF * W + j] = suf * T2[q]
    for j in range(W):
        um = PB[U_M * W + j]
        u = um * S[_ACC * W + j]
        gx, gy = S[_GX * W + j], S[_GY * W + j]
        j0, j1, j2, j3 = S[_J0 * W + j], S[_J1 * W + j], S[_J2 * W + j], S[_J3 * W + j]
        gu_a = um * (gx * j0 + gy * j1)
        gu_b = um * (gx * j2 + gy * j3)
        v = var[j]
        d0, d1 = X[4 * W + j], X[5 * W + j]
        e = exp(-PB[MU * W + j] * u)
        e_t = PB[E_T * W + j]
        # Eqs. (6)-(8) and DT for every lane, then selected by the lane's variant (no branches
        # around divisions, see above); same expressions as model.dissipation(_rates)
        f0 = PB[F_0 * W + j]
        r_ed = (e_t - u) / PB[TAU_F * W + j]
        r_tp0 = (e_t - d1) / PB[TAU_F * W + j]
        r_tp1 = (u - d1) / PB[TAU_T * W + j]
        r_at = (e_t - u) / PB[TAU_THETA * W + j]
        f_at = f0 * (d0 - u) * e
        is_ed, is_tp, is_at = v == ED, v == TP, v == AT
        f = d0 * e if is_ed else (d0 if is_tp else (f_at if is_at else f0))
        dd0 = r_ed if is_ed else (r_tp0 if is_tp else (r_at if is_at else 0.0))
        dd1 = r_tp1 if is_tp else 0.0
        kv, sv = PB[KAPPA_V * W + j], PB[S_V * W + j]
        ta = kv * tanh(X[2 * W + j] / sv)
        tb = kv * tanh(X[3 * W + j] / sv)
        K[_DA * W + j], K[_DB * W + j] = ta, tb
        K[_DVA * W + j], K[_DVB * W + j] = f * ta - gu_a, f * tb - gu_b
        K[_DD0 * W + j], K[_DD1 * W + j] = dd0, dd1
        K[_U * W + j], K[_F * W + j] = u, f
        K[_VX * W + j] = j0 * ta + j2 * tb
        K[_VY * W + j] = j1 * ta + j3 * tb


@njit(inline='always', **_OPT)
def _stage_state(m, XS, X, K, c, PB):
    """XS = X + c dt K for the six state rows (RK4 stages)."""
    W = BLOCK
    for r in range(6):
        for j in range(W):
            XS[r * W + j] = X[r * W + j] + c * PB[DT * W + j] * K[r * W + j]


@njit(inline='always', **_OPT)
def _stage_objects(m, n, SX, SY, TX, TY, VX, VY, c, PB):
    """Objects where their velocity puts them after c dt (RK4 stages)."""
    W = BLOCK
    for i in range(n):
        for j in range(W):
            q = i * W + j
            SX[q] = TX[q] + c * PB[DT * W + j] * VX[q]
            SY[q] = TY[q] + c * PB[DT * W + j] * VY[q]


@njit(inline='always', **_OPT)
def step_block(m, n, method, PB, var, X, TX, TY, VX, VY, BIAS, S, DX, DY, T2, G, PRE,
               K1, K2, K3, K4, XS, SX, SY, OBS):
    """One step dt of Eq. (5) for the block, in place in ``X``; the observables at the start
    of the step go to OBS rows (U, f, |v_arm|, nearest). Same scheme as :func:`model.step_arm`.
    """
    W = BLOCK
    rates_block(m, n, PB, var, X, TX, TY, BIAS, S, DX, DY, T2, G, PRE, K1)
    for j in range(W):
        vx, vy = K1[_VX * W + j], K1[_VY * W + j]
        OBS[0 * W + j], OBS[1 * W + j] = K1[_U * W + j], K1[_F * W + j]
        OBS[2 * W + j] = math.sqrt(vx * vx + vy * vy)
        OBS[3 * W + j] = K1[_NEAR * W + j]
    if method == EULER:
        for r in range(6):
            for j in range(W):
                X[r * W + j] = X[r * W + j] + PB[DT * W + j] * K1[r * W + j]
        return
    _stage_objects(m, n, SX, SY, TX, TY, VX, VY, 0.5, PB)
    _stage_state(m, XS, X, K1, 0.5, PB)
    rates_block(m, n, PB, var, XS, SX, SY, BIAS, S, DX, DY, T2, G, PRE, K2)
    _stage_state(m, XS, X, K2, 0.5, PB)
    rates_block(m, n, PB, var, XS, SX, SY, BIAS, S, DX, DY, T2, G, PRE, K3)
    _stage_objects(m, n, SX, SY, TX, TY, VX, VY, 1.0, PB)
    _stage_state(m, XS, X, K3, 1.0, PB)
    rates_block(m, n, PB, var, XS, SX, SY, BIAS, S, DX, DY, T2, G, PRE, K4)
    for r in range(6):
        for j in range(W):
            q = r * W + j
            w = PB[DT * W + j] / 6.0
            X[q] = X[q] + w * (K1[q] + 2.0 * K2[q] + 2.0 * K3[q] + K4[q])


@njit(inline='always', **_OPT)
def _track(stats, counts, episodes, k, following, nearest):
    """:func:`following.track` for arm ``k`` of the ensemble arrays, without taking row views
    (each view costs two atomic reference-count updates, more than the bookkeeping itself).
    The rare episode end calls :func:`following.close_episode` itself."""
    step = stats[k, fl.N_STEPS]
    stats[k, fl.N_STEPS] = step + 1
    if following:
        stats[k, fl.N_CLOSE] += 1
        if stats[k, fl.IN_EPISODE] == 0:
            stats[k, fl.IN_EPISODE] = 1
            stats[k, fl.EPISODE_START] = step
            for i in range(counts.shape[1]):
                counts[k, i] = 0
        counts[k, nearest] += 1
    elif stats[k, fl.IN_EPISODE] == 1:
        fl.close_episode(stats[k], counts[k], episodes[k], step)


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
    PB = np.zeros(N_P * W)
    var = np.zeros(W, np.int64)
    mov = np.zeros(W, np.int64)
    X = np.zeros(6 * W)
    TX, TY, VX, VY, BIAS, LEFT = (np.zeros(n * W), np.zeros(n * W), np.zeros(n * W),
                                  np.zeros(n * W), np.zeros(n * W), np.zeros(n * W))
    for j in range(m):
        k = k0 + j
        for r in range(N_P):
            PB[r * W + j] = P[k, r]
        var[j] = variant[k]
        mov[j] = 1 if motion[k] == M_PV or motion[k] == M_CV else 0
        for r in range(4):
            X[r * W + j] = arm[k, r]
        X[4 * W + j], X[5 * W + j] = diss[k, 0], diss[k, 1]
        for i in range(n):
            q = i * W + j
            TX[q], TY[q], VX[q], VY[q] = tx[k, i], ty[k, i], vx[k, i], vy[k, i]
            BIAS[q], LEFT[q] = bias[k, i], left[k, i]
    for j in range(m, W):   # padding lanes: copies of lane 0 whose objects stay put; computed
        for r in range(N_P):  # with the others (every loop over lanes runs BLOCK wide, so LLVM
            PB[r * W + j] = PB[r * W]   # emits one SIMD body and no scalar remainder), never
        var[j] = var[0]                 # read back
        for r in range(6):
            X[r * W + j] = X[r * W]
        for i in range(n):
            q = i * W
            TX[q + j], TY[q + j], BIAS[q + j], LEFT[q + j] = TX[q], TY[q], BIAS[q], LEFT[q]
    S = np.zeros(11 * W)
    DX, DY, T2, G, PRE = (np.zeros(n * W), np.zeros(n * W), np.zeros(n * W),
                          np.zeros(n * W), np.zeros(n * W))
    K1, K2, K3, K4 = np.zeros(N_K * W), np.zeros(N_K * W), np.zeros(N_K * W), np.zeros(N_K * W)
    XS = np.zeros(6 * W)
    SX, SY, RR = np.zeros(n * W), np.zeros(n * W), np.zeros(n * W)
    OBS = np.zeros(4 * W)
    FOL = np.zeros(W, np.int64)
    HX, HY = np.zeros(W), np.zeros(W)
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
                    row[1 + r] = X[r * W + j]
        step_block(m, n, method, PB, var, X, TX, TY, VX, VY, BIAS, S, DX, DY, T2, G, PRE,
                   K1, K2, K3, K4, XS, SX, SY, OBS)
        for j in range(W):   # Eq. (9), as model.is_following
            FOL[j] = 1 if (OBS[0 * W + j] < PB[E_T * W + j] and OBS[1 * W + j] < 0.0 and
                           OBS[2 * W + j] < PB[V_TAR_MAX * W + j]) else 0
        for j in range(m):
            k = k0 + j
            follow = FOL[j] == 1
            nearest = int(OBS[3 * W + j])
            _track(stats, counts, episodes, k, follow, nearest)
            if var[j] == DT_VARIANT:
                for i in range(n):
                    b1[i] = BIAS[i * W + j]
                step_bias(b1, weights[k], follow, nearest, P[k])
                for i in range(n):
                    BIAS[i * W + j] = b1[i]
            if tr:
                p = P[k]
                row = trace[k, step // every]
                rx, ry = hand_position(row[1], row[2], p[L1], p[L2])
                row[7], row[8], row[9] = OBS[0 * W + j], OBS[1 * W + j], OBS[2 * W + j]
                row[10], row[11] = follow, nearest
                for i in range(n):
                    q = i * W + j
                    row[12 + 3 * i] = TX[q]
                    row[13 + 3 * i] = TY[q]
                    row[14 + 3 * i] = math.hypot(rx - TX[q], ry - TY[q])
                    row[12 + 3 * n + i] = BIAS[q]
        # the objects, as objects.move_objects: a step, reflection at the disc, new segments
        events = 0
        for i in range(n):
            for j in range(W):
                q = i * W + j
                h = PB[DT * W + j]
                x, y = TX[q] + h * VX[q], TY[q] + h * VY[q]
                r = math.sqrt(x * x + y * y)
                lf = LEFT[q] - h
                moving = mov[j] == 1
                RR[q] = r
                TX[q] = x if moving else TX[q]
                TY[q] = y if moving else TY[q]
                LEFT[q] = lf if moving else LEFT[q]
                events += 1 if moving and (r > PB[R_AREA * W + j] or lf <= 0.0) else 0
        if events > 0:       # rare: in object order per arm, as the reference
            for j in range(m):
                if mov[j] == 0:
                    continue
                k = k0 + j
                r_area = PB[R_AREA * W + j]
                for i in range(n):
                    q = i * W + j
                    r = RR[q]
                    if r > r_area:
                        x, y = TX[q], TY[q]
                        nx, ny = x / r, y / r
                        vn = VX[q] * nx + VY[q] * ny
                        VX[q] -= 2.0 * vn * nx
                        VY[q] -= 2.0 * vn * ny
                        back = 2.0 * r_area - r
                        TX[q], TY[q] = nx * back, ny * back
                    if LEFT[q] <= 0.0:
                        c = cursor[k]
                        draw_segment(0, d_vx, d_vy, d_left, motion[k], P[k], rand[k, c],
                                     rand[k, c + 1], rand[k, c + 2])
                        VX[q], VY[q], LEFT[q] = d_vx[0], d_vy[0], d_left[0]
                        cursor[k] = c + DRAWS_PER_SEGMENT
        if nbins > 0:  # rho(R_i) of the state after the step (arm and objects at t + dt)
            for j in range(W):
                l1, l2 = PB[L1 * W + j], PB[L2 * W + j]
                sa, ca = sincos(X[0 * W + j])
                sba, cba = sincos(X[1 * W + j] - X[0 * W + j])
                HX[j] = l1 * ca - l2 * cba
                HY[j] = l1 * sa + l2 * sba
            for i in range(n):
                for j in range(W):
                    q = i * W + j
                    dx, dy = HX[j] - TX[q], HY[j] - TY[q]
                    RR[q] = math.sqrt(dx * dx + dy * dy)
            for j in range(m):
                k = k0 + j
                hmax = PB[R_AREA * W + j] + PB[L1 * W + j] + PB[L2 * W + j]
                for i in range(n):
                    hb = int(RR[i * W + j] / hmax * nbins)
                    if hb >= nbins:
                        hb = nbins - 1
                    hist[k, hb] += 1
        step += 1
    for j in range(m):
        k = k0 + j
        done[k] = step
        for r in range(4):
            arm[k, r] = X[r * W + j]
        diss[k, 0], diss[k, 1] = X[4 * W + j], X[5 * W + j]
        for i in range(n):
            q = i * W + j
            tx[k, i], ty[k, i], vx[k, i], vy[k, i] = TX[q], TY[q], VX[q], VY[q]
            bias[k, i], left[k, i] = BIAS[q], LEFT[q]
    restore(csr)
