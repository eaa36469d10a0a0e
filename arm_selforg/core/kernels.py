"""The compiled loops of one variant: layout and loops only, the physics is in the equations.

:func:`build` returns, for a :class:`~arm_selforg.core.variants.Variant`, three entry points
that all call the same inlined equations (:mod:`.equations` and the variant's module):

* ``reference`` -- the readable loop: one arm at a time (numba ``prange`` over the arms);
* ``fast`` / ``fast_serial`` -- the SIMD loop: blocks of ``BLOCK`` arms advanced in lock-step,
  every quantity a row of one flat buffer with the arm index innermost, so that each stage is a
  loop over the lanes that LLVM vectorises (``fast`` spreads the blocks over the cores);
* ``step`` -- one step of one arm, for the nodes (:class:`.stepper.Stepper`).

Every operation is exactly rounded (no fast-math, explicit FMA in :mod:`.mathfn`) and both
loops run with FTZ/DAZ set on the thread that advances an arm (a thread's floating-point mode
is its own), so the two loops give the same bits (``test/test_core_kernels.py``)
and an arm's numbers do not depend on the arms beside it.

Order within a step (docs/CHOICES.md): the objects as the arm senses them (:mod:`.noise`,
exactly the objects without sensing noise); the observables of Eq. (9) (U, f, |v_arm|, the
object nearest to the hand) at the start of the step; the arm and the dissipation state
advanced with the sensed objects (RK4's stages see them moved along their current velocity),
then the velocity noise's Euler-Maruyama increment; the tracker (the metrics' criterion,
:mod:`.following`; Eq. (10)'s biases see Eq. (9) itself); the biases of Eq. (10) (a variant's
``bias_rate``, Euler); then the objects move and new segments are drawn, three uniform numbers
each, in object order.
"""
from __future__ import annotations

from collections import namedtuple
from functools import lru_cache

import numpy as np
from numba import prange

from . import following as fl
from .equations import (arm_rates, closer, criterion_holds, draw_segment, elbow,
                        gradient_term, hand, hand_velocity, is_following, M_CV, M_PV,
                        move_object, norm, potential, reflect, well)
from .jit import Family, entry, equation
from .layout import loader, storer
from .mathfn import flush_subnormals_on, restore
from .names import INTEGRATORS
from .noise import langevin_increment, normal_pair
from .objects import DRAWS_PER_SEGMENT, advance_objects
from .params import kernel_fields, kernel_vector
from .stability import STABILITY_INTERVAL, f_limit, runaway_step

BLOCK = 8
"""Arms per block: two AVX2 vectors of float64 (one AVX-512 vector)."""
N_MAX = 64
"""Most objects per arm (params: n_targets <= 64)."""
INTEGRATOR_CODE = {name: code for code, name in enumerate(INTEGRATORS)}
EULER, RK4 = INTEGRATOR_CODE['euler'], INTEGRATOR_CODE['rk4']
INTERVAL = tuple(STABILITY_INTERVAL[name] for name in INTEGRATORS)
"""The stability interval of each integrator, by its code (.stability)."""
SCRATCH_ROWS = 9
"""Per-object scratch rows of :func:`build`'s reference step: T^2, g, prefix, dx, dy, the
objects' RK4 stage positions x, y, and their sensed positions x, y (:mod:`.noise`)."""


def trace_columns(variant, n: int) -> tuple[str, ...]:
    """Columns of a trace row: time, arm state, the variant's state, Eq. (9)'s observables,
    then x_i, y_i, R_i of each object, then the biases b_i."""
    objects = tuple(f'{c}_{i}' for i in range(n) for c in ('x', 'y', 'R'))
    return ('t', 'alpha', 'beta', 'v_alpha', 'v_beta') + variant.state_names + \
        ('U', 'f', 'v_arm', 'following', 'nearest') + objects + \
        tuple(f'b_{i}' for i in range(n))


@equation
def _no_bias(b, w, nearest, following, next_up, p):
    return 0.0


@entry
def _arm_points(alpha, beta, l1, l2, out):
    for k in range(alpha.shape[0]):
        out[0, k], out[1, k] = elbow(alpha[k], l1)
        r = hand(alpha[k], beta[k], l1, l2)
        out[2, k], out[3, k] = r[0], r[1]


def arm_points(alpha, beta, l1: float, l2: float):
    """Elbow and hand positions (m) of arrays of joint angles, Eqs. (1)-(2): (ex, ey, hx, hy),
    for the figures and the animation."""
    alpha, beta = np.ascontiguousarray(alpha, float), np.ascontiguousarray(beta, float)
    out = np.empty((4, alpha.shape[0]))
    _arm_points(alpha, beta, float(l1), float(l2), out)
    return out[0], out[1], out[2], out[3]


def code_name(variant) -> str:
    """The name of ``variant``'s compiled code, as its symbols carry it (:class:`.jit.Family`):
    the variant's name and the digest of its key, e.g. ``ED_20b1f86191119ec7``."""
    return Family(variant.name, variant.key).suffix[2:]


class Kernels:
    """The entry points of one variant (see the module docstring), their layout and ``code``
    (:func:`code_name`)."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


@lru_cache(maxsize=None)
def build(variant) -> Kernels:
    """Compile (or load from the cache) the kernels of ``variant``."""
    fields = kernel_fields(variant)
    fam = Family(variant.name, variant.key)   # every closure below is named into it (.jit)
    P = namedtuple(f'Parameters{fam.suffix}', fields)
    NP = len(fields)
    NS = len(variant.state)
    NX = 4 + NS                         # state rows: alpha, beta, v_alpha, v_beta, variant's
    IDT, I_L1, I_L2, I_R_AREA, I_V_MAX, I_T_MAX, I_E_T, I_V_TAR_MAX = (fields.index(f) for f in (
        'dt', 'l1', 'l2', 'r_area', 'v_max', 't_max', 'E_t', 'v_tar_max'))
    I_SIGMA_V, I_SIGMA_X, I_KEY = (fields.index(f) for f in ('sigma_v', 'sigma_x', 'noise_key'))
    dissipation, rates = variant.dissipation, variant.rates
    HAS_BIAS = variant.bias_rate is not None
    bias_rate = variant.bias_rate if HAS_BIAS else _no_bias
    load_p = loader(NP, P, fam)
    load_s = loader(NS, None, fam)
    store_s = storer(NS, fam)
    columns = trace_columns(variant, 1)   # where trace_after writes (trace_columns)
    C_U, C_OBJ = columns.index('U'), columns.index('x_0')

    # --- observers, shared by both loops ------------------------------------------------
    @fam.helper
    def trace_after(row, p, U, f, speed, follow, nearest, n, ox, oxo, oy, oyo, ob, obo,
                    stride):
        """Eq. (9)'s observables and the objects of the step whose state ``row`` holds;
        object i's x, y, b at ox[oxo + i * stride], oy[oyo + ...], ob[obo + ...]."""
        r1, r2, _, _, _, _ = hand(row[1], row[2], p.l1, p.l2)
        row[C_U], row[C_U + 1], row[C_U + 2] = U, f, speed
        row[C_U + 3], row[C_U + 4] = follow, nearest
        for i in range(n):
            x, y = ox[oxo + i * stride], oy[oyo + i * stride]
            row[C_OBJ + 3 * i] = x
            row[C_OBJ + 3 * i + 1] = y
            row[C_OBJ + 3 * i + 2] = norm(r1 - x, r2 - y)
            row[C_OBJ + 3 * n + i] = ob[obo + i * stride]

    @fam.equation
    def limit(p, method):
        """f_limit (1/s) of the arm's parameters and scheme (:mod:`.stability`)."""
        return f_limit(p.kappa_v, p.s_v, p.dt, INTERVAL[method])

    @fam.equation
    def hist_bin(R, p, nb):
        """The bin of a distance R (m) in rho(R_i)'s histogram of nb bins over [0, r_area + L]
        (scalars only: see following.tracker_step). Clamped before the conversion: a NaN R
        (a non-finite state) goes to the last bin, as R beyond the range; int(NaN) would be
        INT64_MIN, an index outside the histogram (numba checks no bounds)."""
        x = R / (p.r_area + p.l1 + p.l2) * nb
        return int(x) if x < nb else nb - 1

    # --- the readable loop: one arm ---------------------------------------------------------
    @fam.helper
    def arm_rhs(p, a, b, va, vb, s, tx, ty, bias, n, sc):
        """Eqs. (1)-(5) and the variant's for one arm; sc: scratch rows (SCRATCH_ROWS, n).
        Returns (da, db, dva, dvb, ds, U, f, v_arm x, v_arm y, nearest, dU/dalpha,
        dU/dbeta)."""
        r1, r2, j0, j1, j2, j3 = hand(a, b, p.l1, p.l2)
        best = 1e300
        nearest = 0
        acc = 1.0
        for i in range(n):
            dx, dy = r1 - tx[i], r2 - ty[i]
            best, nearest = closer(dx * dx + dy * dy, best, i, nearest)
            t2, g = well(dx, dy, bias[i], p.s_R, p.kappa_R)
            sc[0, i], sc[1, i], sc[2, i], sc[3, i], sc[4, i] = t2, g, acc, dx, dy
            acc = acc * t2
        gx, gy, suf = 0.0, 0.0, 1.0
        for i in range(n - 1, -1, -1):
            gx, gy, suf = gradient_term(gx, gy, suf, sc[1, i], sc[2, i], sc[3, i], sc[4, i],
                                        sc[0, i])
        U, dUa, dUb = potential(p.U_m, acc, gx, gy, j0, j1, j2, j3)
        f = dissipation(s, U, p)
        ds = rates(s, U, p)
        da, db, dva, dvb = arm_rates(va, vb, f, dUa, dUb, p.kappa_v, p.s_v)
        vx, vy = hand_velocity(j0, j1, j2, j3, da, db)
        return da, db, dva, dvb, ds, U, f, vx, vy, nearest, dUa, dUb

    @fam.helper
    def sense(p, step, tx, ty, mx, my, n):
        """The object positions the arm senses at ``step``: m_i + sigma_x (N, N) (:mod:`.noise`),
        exactly m_i when sigma_x = 0."""
        noisy = p.sigma_x > 0.0
        key = int(p.noise_key)
        for i in range(n):
            if noisy:
                zx, zy = normal_pair(key, step, 1 + i)
                mx[i], my[i] = tx[i] + p.sigma_x * zx, ty[i] + p.sigma_x * zy
            else:
                mx[i], my[i] = tx[i], ty[i]

    @fam.helper
    def kick(p, step, x):
        """Euler-Maruyama's noise term of the step: sigma_v sqrt(dt) N on v_alpha, v_beta."""
        if p.sigma_v > 0.0:
            za, zb = normal_pair(int(p.noise_key), step, 0)
            x[2] = x[2] + langevin_increment(p.sigma_v, p.dt, za)
            x[3] = x[3] + langevin_increment(p.sigma_v, p.dt, zb)

    @fam.helper
    def arm_step(p, method, x, sv, tx0, ty0, vx, vy, bias, n, sc, ks, ss, step):
        """Advance arm state ``x`` (4) and variant state ``sv`` (NS) by one step dt in place,
        with the objects at (tx0, ty0) as sensed at ``step`` (:func:`sense`) and the noise kick;
        ks (4, NS), ss (NS): scratch. Returns (U, f, |v_arm|, nearest) at the step's start."""
        h = p.dt
        tx, ty = sc[7], sc[8]
        sense(p, step, tx0, ty0, tx, ty, n)
        a, b, va, vb = x[0], x[1], x[2], x[3]
        k1 = arm_rhs(p, a, b, va, vb, load_s(sv, 0, 1), tx, ty, bias, n, sc)
        out = (k1[5], k1[6], norm(k1[7], k1[8]), k1[9])
        store_s(ks[0], 0, 1, k1[4])
        if method == EULER:
            x[0], x[1], x[2], x[3] = a + h * k1[0], b + h * k1[1], va + h * k1[2], \
                vb + h * k1[3]
            for r in range(NS):
                sv[r] = sv[r] + h * ks[0, r]
            kick(p, step, x)
            return out
        ox, oy = sc[5], sc[6]
        for i in range(n):
            ox[i] = tx[i] + 0.5 * h * vx[i]
            oy[i] = ty[i] + 0.5 * h * vy[i]
        for r in range(NS):
            ss[r] = sv[r] + 0.5 * h * ks[0, r]
        k2 = arm_rhs(p, a + 0.5 * h * k1[0], b + 0.5 * h * k1[1], va + 0.5 * h * k1[2],
                     vb + 0.5 * h * k1[3], load_s(ss, 0, 1), ox, oy, bias, n, sc)
        store_s(ks[1], 0, 1, k2[4])
        for r in range(NS):
            ss[r] = sv[r] + 0.5 * h * ks[1, r]
        k3 = arm_rhs(p, a + 0.5 * h * k2[0], b + 0.5 * h * k2[1], va + 0.5 * h * k2[2],
                     vb + 0.5 * h * k2[3], load_s(ss, 0, 1), ox, oy, bias, n, sc)
        store_s(ks[2], 0, 1, k3[4])
        for i in range(n):
            ox[i] = tx[i] + 1.0 * h * vx[i]
            oy[i] = ty[i] + 1.0 * h * vy[i]
        for r in range(NS):
            ss[r] = sv[r] + 1.0 * h * ks[2, r]
        k4 = arm_rhs(p, a + 1.0 * h * k3[0], b + 1.0 * h * k3[1], va + 1.0 * h * k3[2],
                     vb + 1.0 * h * k3[3], load_s(ss, 0, 1), ox, oy, bias, n, sc)
        store_s(ks[3], 0, 1, k4[4])
        w = h / 6.0
        x[0] = a + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        x[1] = b + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        x[2] = va + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        x[3] = vb + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        for r in range(NS):
            sv[r] = sv[r] + w * (ks[0, r] + 2.0 * ks[1, r] + 2.0 * ks[2, r] + ks[3, r])
        kick(p, step, x)
        return out

    @fam.helper
    def bias_step(p, bias, weights, n, nearest, follow):
        """Eq. (10)'s biases b_i, one Euler step of the variant's bias_rate."""
        for i in range(n):
            b = bias[i]
            bias[i] = b + p.dt * bias_rate(b, weights[i], i == nearest, follow,
                                           (i + n - 1) % n == nearest, p)

    @fam.equation       # called once, by ``reference``: inlined there
    def advance_arm(k, target, done, motion, method, P, arm, S, tx, ty, vx, vy, left, bias,
                    weights, rand, cursor, stats, counts, episodes, hist, trace, every):
        """Advance arm k until ``done[k] == target`` or its random buffer runs low."""
        n = tx.shape[1]
        p = load_p(P[k], 0, 1)
        sc = np.empty((SCRATCH_ROWS, n))
        ks, ss = np.empty((4, NS)), np.empty(NS)
        nrow, nbins = trace.shape[1], hist.shape[1]
        need = DRAWS_PER_SEGMENT * n
        flim = limit(p, method)
        gap = fl.gap_steps(p.tau_gap, p.dt)
        x, sv, ox, oy, ovx, ovy, olf, ob = arm[k], S[k], tx[k], ty[k], vx[k], vy[k], \
            left[k], bias[k]
        while done[k] < target:
            if cursor[k] + need > rand.shape[1]:
                return
            step = done[k]
            tr = nrow > 0 and step % every == 0 and step // every < nrow
            if tr:
                row = trace[k, step // every]
                row[0] = step * p.dt
                row[1], row[2], row[3], row[4] = x[0], x[1], x[2], x[3]
                for r in range(NS):
                    row[5 + r] = sv[r]
            U, f, speed, nearest = arm_step(p, method, x, sv, ox, oy, ovx, ovy, ob, n, sc,
                                            ks, ss, step)
            follow = is_following(U, f, speed, p.E_t, p.v_tar_max)
            stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS] = runaway_step(
                stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS], step, f, flim)
            held = criterion_holds(U, f, speed, p.E_t, p.v_tar_max, p.criterion_band,
                                   fl.held_before(stats[k, fl.IN_EPISODE], stats[k, fl.GAP]))
            stats[k, fl.N_STEPS], stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE], \
                stats[k, fl.GAP], change, at = fl.tracker_step(   # the tracker, its scalars
                    stats[k, fl.N_STEPS], stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE],
                    stats[k, fl.GAP], held, gap)
            if change != 0:
                fl.episode_event(stats, counts, episodes, k, at, change)
            counts[k, nearest] += 1 if held else 0
            if HAS_BIAS:
                bias_step(p, ob, weights[k], n, nearest, follow)
            if tr:
                trace_after(trace[k, step // every], p, U, f, speed, follow, nearest, n, ox, 0,
                            oy, 0, ob, 0, 1)
            cursor[k] = advance_objects(motion[k], p.dt, p.r_area, p.v_max, p.t_max, ox, oy,
                                        ovx, ovy, olf, rand[k], cursor[k])
            done[k] = step + 1
            if nbins > 0:   # rho(R_i) of the state after the step
                r1, r2, _, _, _, _ = hand(x[0], x[1], p.l1, p.l2)
                for i in range(n):
                    hist[k, hist_bin(norm(r1 - ox[i], r2 - oy[i]), p, nbins)] += 1

    @fam.entry(parallel=True)
    def reference(target, done, motion, method, P, arm, S, tx, ty, vx, vy, left, bias,
                  weights, rand, cursor, stats, counts, episodes, hist, trace, every):
        """The arms spread over the cores (numba's parallel loop; for a single arm too: its
        outlined body, whose arrays numba marks as not aliased, runs 1.5x faster here than
        the same loop on the calling thread, benchmarks/bench_core.py)."""
        for k in prange(arm.shape[0]):
            csr = flush_subnormals_on()      # on the thread that runs the arm
            advance_arm(k, target, done, motion, method, P, arm, S, tx, ty, vx, vy, left,
                        bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                        every)
            restore(csr)

    @fam.entry
    def step(P1, method, arm, S1, tx, ty, vx, vy, bias, weights, sc, ks, ss, obs, R, k):
        """Step k of one arm (the nodes' stepper); obs <- (U, f, |v_arm|, nearest,
        following) and R <- the distances R_i (m), at the start of the step."""
        csr = flush_subnormals_on()
        n = tx.shape[0]
        p = load_p(P1, 0, 1)
        r1, r2, _, _, _, _ = hand(arm[0], arm[1], p.l1, p.l2)
        for i in range(n):
            R[i] = norm(r1 - tx[i], r2 - ty[i])
        U, f, speed, nearest = arm_step(p, method, arm, S1, tx, ty, vx, vy, bias, n, sc,
                                        ks, ss, k)
        follow = is_following(U, f, speed, p.E_t, p.v_tar_max)
        if HAS_BIAS:
            bias_step(p, bias, weights, n, nearest, follow)
        obs[0], obs[1], obs[2], obs[3], obs[4] = U, f, speed, nearest, follow
        restore(csr)

    @fam.entry
    def rhs(P1, x, S1, tx, ty, bias, out, ds):
        """The right-hand side at one state, for inspection: out <- (d alpha/dt, d beta/dt,
        d v_alpha/dt, d v_beta/dt, U, f, v_arm x, v_arm y, nearest, dU/dalpha, dU/dbeta),
        ds <- the variant's state rates."""
        n = tx.shape[0]
        r = arm_rhs(load_p(P1, 0, 1), x[0], x[1], x[2], x[3], load_s(S1, 0, 1), tx, ty, bias,
                    n, np.empty((SCRATCH_ROWS, n)))
        out[0], out[1], out[2], out[3] = r[0], r[1], r[2], r[3]
        out[4], out[5], out[6], out[7], out[8], out[9], out[10] = r[5], r[6], r[7], r[8], \
            r[9], r[10], r[11]
        store_s(ds, 0, 1, r[4])

    # --- the SIMD loop: a block of BLOCK arms ------------------------------------------------
    # One flat buffer per block at compile-time offsets: row r of lane j at OFFSET + r*W + j,
    # object i of lane j at OFFSET + i*W + j. One array instead of thirty: no reference count
    # per call, and constant distances between accesses, so LLVM vectorises the lane loops.
    W = BLOCK
    KR = NX + 5                         # stage rows: NX derivatives, then U, f, vx, vy, nearest
    KU, KF, KVX, KVY, KN = NX, NX + 1, NX + 2, NX + 3, NX + 4
    R1, R2, J0, J1, J2, J3, BEST, ACC, GX, GY, SUF = range(11)
    PB = 0
    MOV = PB + NP * W                   # 1.0 where the lane's objects move
    FOL = MOV + W                       # 1.0 where Eq. (9) holds
    HX = FOL + W                        # hand after the step (histogram)
    HY = HX + W
    X = HY + W
    XS = X + NX * W                     # RK4 stage state
    SR = XS + NX * W                    # scratch rows R1..SUF
    K1 = SR + 11 * W
    K2, K3, K4 = K1 + KR * W, K1 + 2 * KR * W, K1 + 3 * KR * W
    OBS = K1 + 4 * KR * W               # U, f, |v_arm|, nearest at the start of the step
    FL, RA, RB = OBS + 4 * W, OBS + 5 * W, OBS + 6 * W   # f_limit, runaway record (.stability)
    TX = OBS + 7 * W                    # objects: N_MAX rows each from here on
    TY, VX, VY, BIAS, LEFT, SX, SY, DX, DY, T2, G, PRE, RR, MX, MY = \
        (TX + N_MAX * W * (r + 1) for r in range(15))   # MX, MY: the sensed positions
    B_SIZE = MY + N_MAX * W

    @fam.helper
    def rates_block(B, n, XB, OX, OY, K):
        """The right-hand side of every lane: :func:`arm_rhs`, the lanes innermost."""
        for j in range(W):
            p = load_p(B, PB + j, W)
            r1, r2, j0, j1, j2, j3 = hand(B[XB + j], B[XB + W + j], p.l1, p.l2)
            B[SR + R1 * W + j], B[SR + R2 * W + j] = r1, r2
            B[SR + J0 * W + j], B[SR + J1 * W + j] = j0, j1
            B[SR + J2 * W + j], B[SR + J3 * W + j] = j2, j3
            B[SR + BEST * W + j], B[SR + ACC * W + j] = 1e300, 1.0
            B[K + KN * W + j] = 0.0
        for i in range(n):
            fi = float(i)
            for j in range(W):
                q = i * W + j
                p = load_p(B, PB + j, W)
                dx, dy = B[SR + R1 * W + j] - B[OX + q], B[SR + R2 * W + j] - B[OY + q]
                B[SR + BEST * W + j], B[K + KN * W + j] = closer(
                    dx * dx + dy * dy, B[SR + BEST * W + j], fi, B[K + KN * W + j])
                t2, g = well(dx, dy, B[BIAS + q], p.s_R, p.kappa_R)
                acc = B[SR + ACC * W + j]
                B[T2 + q], B[G + q], B[PRE + q], B[DX + q], B[DY + q] = t2, g, acc, dx, dy
                B[SR + ACC * W + j] = acc * t2
        for j in range(W):
            B[SR + GX * W + j], B[SR + GY * W + j], B[SR + SUF * W + j] = 0.0, 0.0, 1.0
        for i in range(n - 1, -1, -1):
            for j in range(W):
                q = i * W + j
                B[SR + GX * W + j], B[SR + GY * W + j], B[SR + SUF * W + j] = gradient_term(
                    B[SR + GX * W + j], B[SR + GY * W + j], B[SR + SUF * W + j], B[G + q],
                    B[PRE + q], B[DX + q], B[DY + q], B[T2 + q])
        for j in range(W):
            p = load_p(B, PB + j, W)
            j0, j1 = B[SR + J0 * W + j], B[SR + J1 * W + j]
            j2, j3 = B[SR + J2 * W + j], B[SR + J3 * W + j]
            U, dUa, dUb = potential(p.U_m, B[SR + ACC * W + j], B[SR + GX * W + j],
                                    B[SR + GY * W + j], j0, j1, j2, j3)
            s = load_s(B, XB + 4 * W + j, W)
            f = dissipation(s, U, p)
            store_s(B, K + 4 * W + j, W, rates(s, U, p))
            da, db, dva, dvb = arm_rates(B[XB + 2 * W + j], B[XB + 3 * W + j], f, dUa, dUb,
                                         p.kappa_v, p.s_v)
            vx, vy = hand_velocity(j0, j1, j2, j3, da, db)
            B[K + j], B[K + W + j], B[K + 2 * W + j], B[K + 3 * W + j] = da, db, dva, dvb
            B[K + KU * W + j], B[K + KF * W + j] = U, f
            B[K + KVX * W + j], B[K + KVY * W + j] = vx, vy

    @fam.helper
    def sense_block(B, n, step, noisy):
        """:func:`sense` for every lane (``noisy``: some lane has sigma_x > 0)."""
        if noisy:
            for i in range(n):
                for j in range(W):
                    q = i * W + j
                    sx = B[PB + I_SIGMA_X * W + j]
                    zx, zy = normal_pair(int(B[PB + I_KEY * W + j]), step, 1 + i)
                    B[MX + q] = B[TX + q] + sx * zx if sx > 0.0 else B[TX + q]
                    B[MY + q] = B[TY + q] + sx * zy if sx > 0.0 else B[TY + q]
        else:
            for i in range(n):
                for j in range(W):
                    q = i * W + j
                    B[MX + q], B[MY + q] = B[TX + q], B[TY + q]

    @fam.helper
    def kick_block(B, step, noisy):
        """:func:`kick` for every lane (``noisy``: some lane has sigma_v > 0)."""
        if noisy:
            for j in range(W):
                sv, h = B[PB + I_SIGMA_V * W + j], B[PB + IDT * W + j]
                za, zb = normal_pair(int(B[PB + I_KEY * W + j]), step, 0)
                va, vb = B[X + 2 * W + j], B[X + 3 * W + j]
                B[X + 2 * W + j] = va + langevin_increment(sv, h, za) if sv > 0.0 else va
                B[X + 3 * W + j] = vb + langevin_increment(sv, h, zb) if sv > 0.0 else vb

    @fam.helper
    def stage(B, n, c, K):
        """XS = X + c dt K and the sensed objects moved by c dt (RK4 stages)."""
        for r in range(NX):
            for j in range(W):
                B[XS + r * W + j] = B[X + r * W + j] + c * B[PB + IDT * W + j] * \
                    B[K + r * W + j]
        for i in range(n):
            for j in range(W):
                q = i * W + j
                B[SX + q] = B[MX + q] + c * B[PB + IDT * W + j] * B[VX + q]
                B[SY + q] = B[MY + q] + c * B[PB + IDT * W + j] * B[VY + q]

    @fam.helper
    def step_block(B, n, method, step, noisy_x, noisy_v):
        """Step ``step`` of every lane, as :func:`arm_step`; observables to the OBS rows."""
        sense_block(B, n, step, noisy_x)
        rates_block(B, n, X, MX, MY, K1)
        for j in range(W):
            B[OBS + j], B[OBS + W + j] = B[K1 + KU * W + j], B[K1 + KF * W + j]
            B[OBS + 2 * W + j] = norm(B[K1 + KVX * W + j], B[K1 + KVY * W + j])
            B[OBS + 3 * W + j] = B[K1 + KN * W + j]
        if method == EULER:
            for r in range(NX):
                for j in range(W):
                    B[X + r * W + j] = B[X + r * W + j] + B[PB + IDT * W + j] * \
                        B[K1 + r * W + j]
            kick_block(B, step, noisy_v)
            return
        stage(B, n, 0.5, K1)
        rates_block(B, n, XS, SX, SY, K2)
        stage(B, n, 0.5, K2)
        rates_block(B, n, XS, SX, SY, K3)
        stage(B, n, 1.0, K3)
        rates_block(B, n, XS, SX, SY, K4)
        for r in range(NX):
            for j in range(W):
                q = r * W + j
                w = B[PB + IDT * W + j] / 6.0
                B[X + q] = B[X + q] + w * (B[K1 + q] + 2.0 * B[K2 + q] + 2.0 * B[K3 + q] +
                                           B[K4 + q])
        kick_block(B, step, noisy_v)

    @fam.helper
    def advance_block(k0, m, target, done, motion, method, P, arm, S, tx, ty, vx, vy, left,
                      bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                      every):
        """Advance arms k0..k0+m-1 together until they reach ``target`` steps or one of them
        runs low on random numbers (the engine refills and calls again)."""
        n = tx.shape[1]
        B = np.zeros(B_SIZE)
        for j in range(W):
            k = k0 + (j if j < m else 0)     # padding lanes: copies of lane 0, objects at rest
            for r in range(NP):
                B[PB + r * W + j] = P[k, r]
            B[FL + j] = limit(load_p(B, PB + j, W), method)
            B[RA + j], B[RB + j] = stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS]
            B[MOV + j] = 1.0 if j < m and (motion[k] == M_PV or motion[k] == M_CV) else 0.0
            for r in range(4):
                B[X + r * W + j] = arm[k, r]
            for r in range(NS):
                B[X + (4 + r) * W + j] = S[k, r]
            for i in range(n):
                q = i * W + j
                B[TX + q], B[TY + q], B[VX + q], B[VY + q] = tx[k, i], ty[k, i], vx[k, i], \
                    vy[k, i]
                B[BIAS + q], B[LEFT + q] = bias[k, i], left[k, i]
        noisy_x = noisy_v = False          # some lane has noise (.noise): else no draws at all
        for j in range(W):
            noisy_x = noisy_x or B[PB + I_SIGMA_X * W + j] > 0.0
            noisy_v = noisy_v or B[PB + I_SIGMA_V * W + j] > 0.0
        nrow, nbins = trace.shape[1], hist.shape[1]
        need = DRAWS_PER_SEGMENT * n
        step = done[k0]
        while step < target:
            low = False
            for j in range(m):
                low = low or cursor[k0 + j] + need > rand.shape[1]
            if low:
                break
            tr = nrow > 0 and step % every == 0 and step // every < nrow
            if tr:
                for j in range(m):
                    row = trace[k0 + j, step // every]
                    row[0] = step * B[PB + IDT * W + j]
                    for r in range(4 + NS):
                        row[1 + r] = B[X + r * W + j]
            step_block(B, n, method, step, noisy_x, noisy_v)
            for j in range(W):      # Eq. (9) for every lane
                B[FOL + j] = 1.0 if is_following(
                    B[OBS + j], B[OBS + W + j], B[OBS + 2 * W + j],
                    B[PB + I_E_T * W + j], B[PB + I_V_TAR_MAX * W + j]) else 0.0
            for j in range(W):      # the runaway record (.stability)
                B[RA + j], B[RB + j] = runaway_step(B[RA + j], B[RB + j], float(step),
                                                    B[OBS + W + j], B[FL + j])
            for j in range(m):
                k = k0 + j
                follow = B[FOL + j] == 1.0
                nearest = int(B[OBS + 3 * W + j])
                p = load_p(B, PB + j, W)
                held = criterion_holds(B[OBS + j], B[OBS + W + j], B[OBS + 2 * W + j], p.E_t,
                                       p.v_tar_max, p.criterion_band,
                                       fl.held_before(stats[k, fl.IN_EPISODE],
                                                      stats[k, fl.GAP]))
                stats[k, fl.N_STEPS], stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE], \
                    stats[k, fl.GAP], change, at = fl.tracker_step(   # as in advance_arm
                        stats[k, fl.N_STEPS], stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE],
                        stats[k, fl.GAP], held, fl.gap_steps(p.tau_gap, p.dt))
                if change != 0:
                    fl.episode_event(stats, counts, episodes, k, at, change)
                counts[k, nearest] += 1 if held else 0
                if HAS_BIAS:
                    for i in range(n):
                        q = i * W + j
                        b = B[BIAS + q]
                        B[BIAS + q] = b + p.dt * bias_rate(b, weights[k, i], i == nearest,
                                                           follow, (i + n - 1) % n == nearest,
                                                           p)
                if tr:
                    trace_after(trace[k, step // every], p, B[OBS + j], B[OBS + W + j],
                                B[OBS + 2 * W + j], follow, nearest, n, B, TX + j, B, TY + j,
                                B, BIAS + j, W)
            events = 0
            for i in range(n):      # the objects, as advance_objects: straight steps first,
                for j in range(W):  # then (rarely) reflections and new segments
                    q = i * W + j
                    x, y, lf, r = move_object(B[TX + q], B[TY + q], B[VX + q], B[VY + q],
                                              B[LEFT + q], B[PB + IDT * W + j])
                    mv = B[MOV + j] == 1.0
                    B[TX + q] = x if mv else B[TX + q]
                    B[TY + q] = y if mv else B[TY + q]
                    B[LEFT + q] = lf if mv else B[LEFT + q]
                    B[RR + q] = r
                    events += 1 if mv and (lf <= 0.0 or r > B[PB + I_R_AREA * W + j]) else 0
            if events > 0:          # in object order per arm, as advance_objects
                for j in range(m):
                    if B[MOV + j] != 1.0:
                        continue
                    k = k0 + j
                    r_area = B[PB + I_R_AREA * W + j]
                    for i in range(n):
                        q = i * W + j
                        if B[RR + q] > r_area:
                            B[TX + q], B[TY + q], B[VX + q], B[VY + q] = reflect(
                                B[TX + q], B[TY + q], B[VX + q], B[VY + q], B[RR + q], r_area)
                        if B[LEFT + q] <= 0.0:
                            c = cursor[k]
                            B[VX + q], B[VY + q], B[LEFT + q] = draw_segment(
                                motion[k], P[k, I_V_MAX], P[k, I_T_MAX], rand[k, c],
                                rand[k, c + 1], rand[k, c + 2])
                            cursor[k] = c + DRAWS_PER_SEGMENT
            if nbins > 0:           # rho(R_i) of the state after the step
                for j in range(W):
                    r1, r2, _, _, _, _ = hand(B[X + j], B[X + W + j], B[PB + I_L1 * W + j],
                                              B[PB + I_L2 * W + j])
                    B[HX + j], B[HY + j] = r1, r2
                for i in range(n):
                    for j in range(W):
                        q = i * W + j
                        B[RR + q] = norm(B[HX + j] - B[TX + q], B[HY + j] - B[TY + q])
                for j in range(m):
                    p = load_p(B, PB + j, W)
                    for i in range(n):
                        hist[k0 + j, hist_bin(B[RR + i * W + j], p, nbins)] += 1
            step += 1
        for j in range(m):
            k = k0 + j
            done[k] = step
            stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS] = int(B[RA + j]), int(B[RB + j])
            for r in range(4):
                arm[k, r] = B[X + r * W + j]
            for r in range(NS):
                S[k, r] = B[X + (4 + r) * W + j]
            for i in range(n):
                q = i * W + j
                tx[k, i], ty[k, i], vx[k, i], vy[k, i] = B[TX + q], B[TY + q], B[VX + q], \
                    B[VY + q]
                bias[k, i], left[k, i] = B[BIAS + q], B[LEFT + q]

    @fam.entry(parallel=True)
    def fast(target, done, motion, method, P, arm, S, tx, ty, vx, vy, left, bias, weights,
             rand, cursor, stats, counts, episodes, hist, trace, every):
        R = arm.shape[0]
        for blk in prange((R + W - 1) // W):
            csr = flush_subnormals_on()
            k0 = blk * W
            advance_block(k0, min(W, R - k0), target, done, motion, method, P, arm, S, tx, ty,
                          vx, vy, left, bias, weights, rand, cursor, stats, counts, episodes,
                          hist, trace, every)
            restore(csr)

    @fam.entry
    def fast_serial(target, done, motion, method, P, arm, S, tx, ty, vx, vy, left, bias,
                    weights, rand, cursor, stats, counts, episodes, hist, trace, every):
        """``fast`` on the calling thread: for one block, where a parallel region only adds
        the cost of waking the other threads."""
        csr = flush_subnormals_on()
        R = arm.shape[0]
        for blk in range((R + W - 1) // W):
            advance_block(blk * W, min(W, R - blk * W), target, done, motion, method, P, arm,
                          S, tx, ty, vx, vy, left, bias, weights, rand, cursor, stats, counts,
                          episodes, hist, trace, every)
        restore(csr)

    return Kernels(variant=variant, code=code_name(variant), fields=fields, parameters=P,
                   n_state=NS, reference=reference, fast=fast, fast_serial=fast_serial,
                   step=step, rhs=rhs)


RHS_FIELDS = ('d_alpha', 'd_beta', 'd_v_alpha', 'd_v_beta', 'U', 'f', 'v_arm_x', 'v_arm_y',
              'nearest', 'dU_alpha', 'dU_beta')


def evaluate(params, arm, state, tx, ty, bias=None) -> dict:
    """Eqs. (1)-(8) at one state (arm = alpha, beta, v_alpha, v_beta; the variant's state;
    the objects at (tx, ty) with biases b_i): the rates, U, f, the hand velocity, the
    nearest object and the gradient of U, as a dict (``RHS_FIELDS`` and ``'state_rates'``)."""
    k = build(params.variant_module)
    n = len(tx)
    out, ds = np.zeros(len(RHS_FIELDS)), np.zeros(k.n_state)
    k.rhs(np.array(kernel_vector(params)), np.asarray(arm, float), np.asarray(state, float),
          np.asarray(tx, float), np.asarray(ty, float),
          np.zeros(n) if bias is None else np.asarray(bias, float), out, ds)
    res = dict(zip(RHS_FIELDS, (float(v) for v in out)))
    res['nearest'] = int(res['nearest'])
    res['state_rates'] = tuple(float(v) for v in ds)
    return res
