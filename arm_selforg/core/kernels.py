"""The compiled loops of one variant on one arm kind: layout and loops only.

The physics is elsewhere, each piece once and importable on its own: the arm's kinematics,
its Eq. (5) and its limits in the arm kind (:mod:`.arms`); Eq. (3)'s U and its gradient
dU/dq = J^T dU/dr over a block (:mod:`.potential`, from the wells of :mod:`.equations`); the
dissipation in the variant's module (:mod:`.variants`); Euler and RK4 over a block
(:mod:`.integrators`); the criterion and the objects' motion in :mod:`.equations` /
:mod:`.objects`; the rows of a block (:mod:`.layout`). :func:`build` returns, for a
:class:`~arm_selforg.core.variants.Variant` and an arm kind, the entry points that run them:

* ``fast`` / ``fast_serial`` -- the SIMD loop: blocks of ``BLOCK`` arms advanced in lock-step,
  every quantity a row of one flat buffer with the arm index innermost, so that each stage is a
  loop over the lanes that LLVM vectorises (``fast`` spreads the blocks over the cores);
* ``reference`` -- one arm at a time, the same loop with blocks of one lane (numba ``prange``
  over the arms): another memory layout and no vector instructions, the same bits;
* ``step`` -- one step of one arm, for the nodes (:class:`.stepper.Stepper`);
* ``rhs`` -- the right-hand side at one state (:func:`evaluate`).

Every operation is exactly rounded (no fast-math, explicit FMA in :mod:`.mathfn`) and the
loops run with FTZ/DAZ set on the thread that advances an arm (a thread's floating-point mode
is its own), so every width gives the same bits (``test/test_core_kernels.py``) and an arm's
numbers do not depend on the arms beside it.

Order within a step (docs/CHOICES.md): the objects as the arm senses them (:mod:`.noise`,
exactly the objects without sensing noise); the arm kind's reflection of the joint velocities
off its limits (none on the paper's arm); the observables of Eq. (9) (U, f, |v_arm|, the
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

from . import arms
from . import following as fl
from .equations import criterion_holds, draw_segment, is_following, M_CV, M_PV, move_object, \
    reflect
from .jit import Family, equation
from .integrators import integrator_block
from .layout import N_MAX, Layout, loader, storer
from .mathfn import flush_subnormals_on, restore, sqrt
from .names import FIXED, INTEGRATORS
from .noise import langevin_increment, normal_pair
from .objects import DRAWS_PER_SEGMENT
from .params import kernel_fields, kernel_vector
from .potential import gradient_block
from .stability import STABILITY_INTERVAL, f_limit, runaway_step

BLOCK = 8
"""Arms per block: two AVX2 vectors of float64 (one AVX-512 vector)."""
INTERVAL = tuple(STABILITY_INTERVAL[name] for name in INTEGRATORS)
"""The stability interval of each integrator, by its code (.stability)."""
AXES = 'xyz'


def object_columns(arm) -> tuple[str, ...]:
    """An object's columns in a trace row: its point (x, y[, z], m), then R_i."""
    return tuple(AXES[:arm.DIM]) + ('R',)


def trace_columns(variant, n: int, arm=None) -> tuple[str, ...]:
    """Columns of a trace row: time, the joints' positions and velocities, the variant's
    state, Eq. (9)'s observables, then each object's point and R_i, then the biases b_i."""
    arm = arm or arms.planar()
    objects = tuple(f'{c}_{i}' for i in range(n) for c in object_columns(arm))
    return ('t',) + arm.COORDINATES + arm.SPEEDS + variant.state_names + \
        ('U', 'f', 'v_arm', 'following', 'nearest') + objects + \
        tuple(f'b_{i}' for i in range(n))


def rhs_fields(arm) -> tuple[str, ...]:
    """The names of :func:`evaluate`'s numbers (besides ``state_rates``)."""
    return tuple(f'd_{c}' for c in arm.COORDINATES + arm.SPEEDS) + ('U', 'f') + \
        tuple(f'v_arm_{a}' for a in AXES[:arm.DIM]) + ('nearest',) + \
        tuple(f'dU_{c}' for c in arm.COORDINATES)


@equation
def _no_bias(b, w, nearest, following, next_up, p):
    return 0.0


def family(variant, arm=None) -> Family:
    """The family of the compiled code of ``variant`` on ``arm`` (:class:`.jit.Family`): its
    label names both, its key covers the core's source, the variant's and the arm's."""
    arm = arm or arms.planar()
    return Family(f'{variant.name}_{arm.name}', f'{variant.key}|{arm.key}')


def code_name(variant, arm=None) -> str:
    """The name of the compiled code of ``variant`` on ``arm``, as its symbols carry it
    (:class:`.jit.Family`): the names and the digest of the key, e.g.
    ``ED_planar_20b1f86191119ec7``."""
    return family(variant, arm).suffix[2:]


STEP_OBS = 6
"""The scalars at the head of the ``step`` entry's obs (U, f, |v_arm|, nearest, following,
limit contact); the hand (DIM) and the joint speeds (NQ) follow them."""


class Kernels:
    """The entry points of one variant on one arm (see the module docstring), their layout
    and ``code`` (:func:`code_name`)."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def build(variant, arm=None) -> Kernels:
    """Compile (or load from the cache) the kernels of ``variant`` on ``arm`` (an arm kind,
    :mod:`.arms`; default the paper's planar arm): one :class:`Kernels` per pair in a
    process, however the arm is given."""
    return _build(variant, arm or arms.planar())


@lru_cache(maxsize=None)
def _build(variant, arm) -> Kernels:
    fields = kernel_fields(variant, arm.module)
    fam = family(variant, arm)     # every closure below is named into it (.jit)
    P = namedtuple(f'Parameters{fam.suffix}', fields)
    NP, NS, NQ, DIM = len(fields), len(variant.state), arm.NQ, arm.DIM
    NX = 2 * NQ + NS                # state rows: joint positions, velocities, variant's state
    NK = DIM + DIM * NQ             # the kinematics: hand, Jacobian column by column
    I_SIGMA_V, I_SIGMA_X, I_KEY, IDT, I_E_T, I_V_TAR_MAX, I_R_AREA, I_V_MAX, I_T_MAX, I_BAND, \
        I_TAU_GAP = (fields.index(f) for f in (
            'sigma_v', 'sigma_x', 'noise_key', 'dt', 'E_t', 'v_tar_max', 'r_area', 'v_max',
            't_max', 'criterion_band', 'tau_gap'))
    dissipation, rates = variant.dissipation, variant.rates
    kinematics, object_point, arm_rates, span, contact, arm_reflect = arm.kinematics, \
        arm.object_point, arm.rates, arm.span, arm.contact, arm.reflect
    HAS_BIAS = variant.bias_rate is not None
    bias_rate = variant.bias_rate if HAS_BIAS else _no_bias
    load_p = loader(NP, P, fam)
    load_s, store_s = loader(NS, None, fam), storer(NS, fam)
    load_q, load_kin, store_q = loader(NQ, None, fam), loader(NK, None, fam), storer(NQ, fam)
    store_rates, store_kin, store_point = storer(2 * NQ, fam), storer(NK, fam), storer(DIM, fam)
    columns = trace_columns(variant, 1, arm)   # where trace_after writes
    C_U, C_OBJ = columns.index('U'), columns.index('x_0')
    OC = len(object_columns(arm))

    @fam.equation
    def limit(p, method):
        """f_limit (1/s) of the arm's parameters and scheme (:mod:`.stability`)."""
        return f_limit(p.kappa_v, p.s_v, p.dt, INTERVAL[method])

    @fam.equation
    def hist_bin(R, p, nb):
        """The bin of a distance R (m) in rho(R_i)'s histogram of nb bins over [0, span]
        (scalars only: see following.tracker_step). Clamped before the conversion: a NaN R
        (a non-finite state) goes to the last bin, as R beyond the range; int(NaN) would be
        INT64_MIN, an index outside the histogram (numba checks no bounds)."""
        x = R / span(p) * nb
        return int(x) if x < nb else nb - 1

    @fam.equation
    def distance(kin, m):
        """|r - m| (m) of the hand in ``kin`` and a point m, the sum in axis order."""
        d = kin[0] - m[0]
        s = d * d
        for c in range(1, DIM):
            d = kin[c] - m[c]
            s = s + d * d
        return sqrt(s)

    def blocks(W: int):
        """The loops over a block of W lanes, compiled into their own family (a width's
        closures are other code than another width's); a block of one lane has no vector
        loops, so its helpers are compiled once per argument types (:func:`.jit.helper`)."""
        sub = Family(f'{variant.name}_{arm.name}_w{W}', fam.key, literals=W > 1)
        L = Layout(W, NP, NX, NQ, DIM)
        PB, MOV, FOL, X, KIN, DU, K1, OBS, FL, RA, RB, CT = (
            L.PB, L.MOV, L.FOL, L.X, L.KIN, L.DU, L.K1, L.OBS, L.FL, L.RA, L.RB, L.CT)
        TX, TY, VX, VY, BIAS, LEFT, MX, MY, RR = (
            L.TX, L.TY, L.VX, L.VY, L.BIAS, L.LEFT, L.MX, L.MY, L.RR)
        KU, KF, KN, KV = L.KU, L.KF, L.KN, L.KV
        TS, TC, TI, TG, GG, LS, HD, EV, ES = L.TS, L.TC, L.TI, L.TG, L.GG, L.LS, L.HD, L.EV, \
            L.ES
        L_SIZE = L.size

        gradient = gradient_block(sub, L, NQ, DIM, load_p, object_point, store_point)

        @sub.helper
        def kinematics_block(B, XB):
            """The arm's kinematics of every lane at state rows XB into the KIN rows."""
            for j in range(W):
                store_kin(B, KIN + j, W, kinematics(load_q(B, XB + j, W), load_p(B, PB + j, W)))

        @sub.helper
        def rates_block(B, n, XB, OX, OY, K, fresh):
            """The right-hand side of every lane at state rows XB, objects at rows OX, OY,
            into the stage rows K: the arm's kinematics (``fresh``; else the KIN rows hold
            XB's already), Eq. (3)'s U and dU/dq = J^T dU/dr, the variant's f and state rates,
            the arm's Eq. (5), v_arm = J dq/dt."""
            if fresh:
                kinematics_block(B, XB)
            gradient(B, n, OX, OY, K)
            for j in range(W):
                p = load_p(B, PB + j, W)
                U = B[K + KU * W + j]
                sv = load_s(B, XB + 2 * NQ * W + j, W)
                f = dissipation(sv, U, p)
                store_s(B, K + 2 * NQ * W + j, W, rates(sv, U, p))
                store_rates(B, K + j, W, arm_rates(
                    load_q(B, XB + j, W), load_q(B, XB + NQ * W + j, W), f,
                    load_q(B, DU + j, W), load_kin(B, KIN + j, W), p))
                for c in range(DIM):       # v_arm = J dq/dt
                    v = B[KIN + (DIM + c) * W + j] * B[K + j]
                    for k in range(1, NQ):
                        v = v + B[KIN + (DIM + k * DIM + c) * W + j] * B[K + k * W + j]
                    B[K + (KV + c) * W + j] = v
                B[K + KF * W + j] = f

        @sub.helper
        def sense_block(B, n, step, noisy):
            """The object positions the arm senses at ``step``: m_i + sigma_x (N, N)
            (:mod:`.noise`), exactly m_i when sigma_x = 0 (``noisy``: some lane has
            sigma_x > 0)."""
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

        @sub.helper
        def kick_block(B, step, noisy):
            """Euler-Maruyama's noise term of the step, sigma_v sqrt(dt) N on each joint's
            velocity (``noisy``: some lane has sigma_v > 0). Joints 2k, 2k + 1 take normal
            pair 0 for k = 0 (:mod:`.noise`), pair N_MAX + k beyond (after the objects')."""
            if noisy:
                for j in range(W):
                    sv, h = B[PB + I_SIGMA_V * W + j], B[PB + IDT * W + j]
                    key = int(B[PB + I_KEY * W + j])
                    for k in range(0, NQ, 2):
                        za, zb = normal_pair(key, step, 0 if k == 0 else N_MAX + k // 2)
                        r = X + (NQ + k) * W + j
                        va = B[r]
                        B[r] = va + langevin_increment(sv, h, za) if sv > 0.0 else va
                        if k + 1 < NQ:
                            vb = B[r + W]
                            B[r + W] = vb + langevin_increment(sv, h, zb) if sv > 0.0 else vb

        integrate = integrator_block(sub, L, NX, IDT, rates_block)

        @sub.helper
        def step_block(B, n, method, step, noisy_x, noisy_v):
            """Step ``step`` of every lane: the sensed objects, Euler or RK4 of the rates,
            the noise kick; Eq. (9)'s observables at the step's start to the OBS rows, the
            arm kind's limit contact to the CT row. The step starts with the arm kind's
            reflection of the velocities off its limits (at the step's kinematics)."""
            sense_block(B, n, step, noisy_x)
            kinematics_block(B, X)
            for j in range(W):
                store_q(B, X + NQ * W + j, W, arm_reflect(
                    load_q(B, X + j, W), load_q(B, X + NQ * W + j, W), load_kin(B, KIN + j, W),
                    load_p(B, PB + j, W)))
            rates_block(B, n, X, MX, MY, K1, False)
            for j in range(W):
                B[CT + j] = contact(load_q(B, X + j, W), load_kin(B, KIN + j, W),
                                    load_p(B, PB + j, W))
                B[OBS + j], B[OBS + W + j] = B[K1 + KU * W + j], B[K1 + KF * W + j]
                v = B[K1 + KV * W + j]
                s = v * v
                for c in range(1, DIM):
                    v = B[K1 + (KV + c) * W + j]
                    s = s + v * v
                B[OBS + 2 * W + j] = sqrt(s)
                B[OBS + 3 * W + j] = B[K1 + KN * W + j]
            integrate(B, n, method)
            kick_block(B, step, noisy_v)

        @sub.helper
        def trace_after(row, B, j, p, follow, nearest, n):
            """Eq. (9)'s observables of lane j's step (its state at the step's start is in
            ``row``), each object's point and R_i, and the biases."""
            kin = kinematics(load_q(row, 1, 1), p)
            row[C_U], row[C_U + 1], row[C_U + 2] = B[OBS + j], B[OBS + W + j], \
                B[OBS + 2 * W + j]
            row[C_U + 3], row[C_U + 4] = follow, nearest
            for i in range(n):
                q = i * W + j
                m = object_point(B[TX + q], B[TY + q], p)
                for c in range(DIM):
                    row[C_OBJ + OC * i + c] = m[c]
                row[C_OBJ + OC * i + DIM] = distance(kin, m)
                row[C_OBJ + OC * n + i] = B[BIAS + q]

        @sub.helper
        def distances(B, n, j, p, out, o, stride):
            """R_i = |r - m_i| (m) of lane j's state and objects into out[o + i * stride]."""
            kin = kinematics(load_q(B, X + j, W), p)
            for i in range(n):
                q = i * W + j
                out[o + i * stride] = distance(kin, object_point(B[TX + q], B[TY + q], p))

        @sub.helper
        def load_block(B, k0, m, n, method, motion, P, arm_, S, tx, ty, vx, vy, left, bias,
                       stats):
            """Lanes j < m from arms k0 + j; padding lanes copy lane 0, objects at rest.
            Returns whether some lane senses noisy objects, and whether some lane's
            velocities are noisy (:mod:`.noise`: else no draws at all)."""
            for j in range(W):
                k = k0 + (j if j < m else 0)
                for r in range(NP):
                    B[PB + r * W + j] = P[k, r]
                B[FL + j] = limit(load_p(B, PB + j, W), method)
                B[RA + j], B[RB + j] = stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS]
                B[TS + j], B[TC + j], B[TI + j], B[TG + j], B[LS + j] = stats[k, fl.N_STEPS], \
                    stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE], stats[k, fl.GAP], \
                    stats[k, fl.LIMIT_STEPS]
                B[GG + j] = fl.gap_steps(B[PB + I_TAU_GAP * W + j], B[PB + IDT * W + j])
                B[MOV + j] = 1.0 if j < m and (motion[k] == M_PV or motion[k] == M_CV) else 0.0
                for r in range(2 * NQ):
                    B[X + r * W + j] = arm_[k, r]
                for r in range(NS):
                    B[X + (2 * NQ + r) * W + j] = S[k, r]
                for i in range(n):
                    q = i * W + j
                    B[TX + q], B[TY + q], B[VX + q], B[VY + q] = tx[k, i], ty[k, i], \
                        vx[k, i], vy[k, i]
                    B[BIAS + q], B[LEFT + q] = bias[k, i], left[k, i]
            noisy_x = noisy_v = False
            for j in range(W):
                noisy_x = noisy_x or B[PB + I_SIGMA_X * W + j] > 0.0
                noisy_v = noisy_v or B[PB + I_SIGMA_V * W + j] > 0.0
            return noisy_x, noisy_v

        @sub.helper
        def store_block(B, k0, m, n, arm_, S, tx, ty, vx, vy, left, bias, stats):
            """Lanes j < m back to arms k0 + j."""
            for j in range(m):
                k = k0 + j
                stats[k, fl.RUNAWAY_AT], stats[k, fl.RUNAWAY_STEPS] = int(B[RA + j]), \
                    int(B[RB + j])
                stats[k, fl.N_STEPS], stats[k, fl.N_CLOSE], stats[k, fl.IN_EPISODE], \
                    stats[k, fl.GAP], stats[k, fl.LIMIT_STEPS] = int(B[TS + j]), \
                    int(B[TC + j]), int(B[TI + j]), int(B[TG + j]), int(B[LS + j])
                for r in range(2 * NQ):
                    arm_[k, r] = B[X + r * W + j]
                for r in range(NS):
                    S[k, r] = B[X + (2 * NQ + r) * W + j]
                for i in range(n):
                    q = i * W + j
                    tx[k, i], ty[k, i], vx[k, i], vy[k, i] = B[TX + q], B[TY + q], \
                        B[VX + q], B[VY + q]
                    bias[k, i], left[k, i] = B[BIAS + q], B[LEFT + q]

        @sub.helper
        def bias_step(B, j, p, weights, k, n, nearest, follow):
            """Eq. (10)'s biases b_i of lane j (arm k), one Euler step of the variant's
            bias_rate."""
            for i in range(n):
                q = i * W + j
                b = B[BIAS + q]
                B[BIAS + q] = b + p.dt * bias_rate(b, weights[k, i], i == nearest, follow,
                                                   (i + n - 1) % n == nearest, p)

        @sub.helper
        def advance_block(k0, m, target, done, motion, method, P, arm_, S, tx, ty, vx, vy,
                          left, bias, weights, rand, cursor, stats, counts, episodes, hist,
                          trace, every):
            """Advance arms k0..k0+m-1 together until they reach ``target`` steps or one of
            them runs low on random numbers (the engine refills and calls again)."""
            n = tx.shape[1]
            B = np.zeros(L_SIZE)
            noisy_x, noisy_v = load_block(B, k0, m, n, method, motion, P, arm_, S, tx, ty, vx,
                                          vy, left, bias, stats)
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
                        for r in range(NX):
                            row[1 + r] = B[X + r * W + j]
                step_block(B, n, method, step, noisy_x, noisy_v)
                for j in range(W):      # Eq. (9), the metrics' criterion, the tracker
                    U, f, v_arm = B[OBS + j], B[OBS + W + j], B[OBS + 2 * W + j]
                    E_t, v_tar = B[PB + I_E_T * W + j], B[PB + I_V_TAR_MAX * W + j]
                    B[FOL + j] = 1.0 if is_following(U, f, v_arm, E_t, v_tar) else 0.0
                    held = criterion_holds(U, f, v_arm, E_t, v_tar, B[PB + I_BAND * W + j],
                                           fl.held_before(B[TI + j], B[TG + j]))
                    B[HD + j] = 1.0 if held else 0.0
                    B[TS + j], B[TC + j], B[TI + j], B[TG + j], B[EV + j], B[ES + j] = \
                        fl.tracker_step(B[TS + j], B[TC + j], B[TI + j], B[TG + j], held,
                                        B[GG + j])
                    B[LS + j] += B[CT + j]
                for j in range(W):      # the runaway record (.stability)
                    B[RA + j], B[RB + j] = runaway_step(B[RA + j], B[RB + j], float(step),
                                                        B[OBS + W + j], B[FL + j])
                for j in range(m):      # per arm: episodes, votes, biases, the trace
                    k = k0 + j
                    nearest = int(B[OBS + 3 * W + j])
                    if B[EV + j] != 0.0:    # rare: an episode starts or ends
                        fl.episode_event(stats, counts, episodes, k, int(B[ES + j]),
                                         int(B[EV + j]))
                    if B[HD + j] == 1.0:
                        counts[k, nearest] += 1
                    if HAS_BIAS or tr:
                        follow = B[FOL + j] == 1.0
                        p = load_p(B, PB + j, W)
                        if HAS_BIAS:
                            bias_step(B, j, p, weights, k, n, nearest, follow)
                        if tr:
                            trace_after(trace[k, step // every], B, j, p, follow, nearest, n)
                events = 0
                for i in range(n):      # the objects, as advance_objects: straight steps
                    for j in range(W):  # first, then (rarely) reflections and new segments
                        q = i * W + j
                        x, y, lf, r = move_object(B[TX + q], B[TY + q], B[VX + q], B[VY + q],
                                                  B[LEFT + q], B[PB + IDT * W + j])
                        mv = B[MOV + j] == 1.0
                        B[TX + q] = x if mv else B[TX + q]
                        B[TY + q] = y if mv else B[TY + q]
                        B[LEFT + q] = lf if mv else B[LEFT + q]
                        B[RR + q] = r
                        events += 1 if mv and (lf <= 0.0 or r > B[PB + I_R_AREA * W + j]) \
                            else 0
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
                                    B[TX + q], B[TY + q], B[VX + q], B[VY + q], B[RR + q],
                                    r_area)
                            if B[LEFT + q] <= 0.0:
                                c = cursor[k]
                                B[VX + q], B[VY + q], B[LEFT + q] = draw_segment(
                                    motion[k], P[k, I_V_MAX], P[k, I_T_MAX], rand[k, c],
                                    rand[k, c + 1], rand[k, c + 2])
                                cursor[k] = c + DRAWS_PER_SEGMENT
                if nbins > 0:           # rho(R_i) of the state after the step
                    for j in range(m):
                        p = load_p(B, PB + j, W)
                        distances(B, n, j, p, B, RR + j, W)
                        for i in range(n):
                            hist[k0 + j, hist_bin(B[RR + i * W + j], p, nbins)] += 1
                step += 1
            for j in range(m):
                done[k0 + j] = step
            store_block(B, k0, m, n, arm_, S, tx, ty, vx, vy, left, bias, stats)

        return sub, L, dict(rates_block=rates_block, step_block=step_block,
                            advance_block=advance_block, load_block=load_block,
                            store_block=store_block, bias_step=bias_step,
                            distances=distances)

    wide_fam, wide, WIDE = blocks(BLOCK)
    one_fam, one, ONE = blocks(1)
    advance_wide, advance_one = WIDE['advance_block'], ONE['advance_block']
    W8 = BLOCK

    @wide_fam.entry(parallel=True)
    def fast(target, done, motion, method, P, arm_, S, tx, ty, vx, vy, left, bias, weights,
             rand, cursor, stats, counts, episodes, hist, trace, every):
        R = arm_.shape[0]
        for blk in prange((R + W8 - 1) // W8):
            csr = flush_subnormals_on()
            k0 = blk * W8
            advance_wide(k0, min(W8, R - k0), target, done, motion, method, P, arm_, S, tx,
                         ty, vx, vy, left, bias, weights, rand, cursor, stats, counts,
                         episodes, hist, trace, every)
            restore(csr)

    @wide_fam.entry
    def fast_serial(target, done, motion, method, P, arm_, S, tx, ty, vx, vy, left, bias,
                    weights, rand, cursor, stats, counts, episodes, hist, trace, every):
        """``fast`` on the calling thread: for one block, where a parallel region only adds
        the cost of waking the other threads."""
        csr = flush_subnormals_on()
        R = arm_.shape[0]
        for blk in range((R + W8 - 1) // W8):
            advance_wide(blk * W8, min(W8, R - blk * W8), target, done, motion, method, P,
                         arm_, S, tx, ty, vx, vy, left, bias, weights, rand, cursor, stats,
                         counts, episodes, hist, trace, every)
        restore(csr)

    @one_fam.entry(parallel=True)
    def reference(target, done, motion, method, P, arm_, S, tx, ty, vx, vy, left, bias,
                  weights, rand, cursor, stats, counts, episodes, hist, trace, every):
        """The arms one by one, spread over the cores (numba's parallel loop; for a single
        arm too: its outlined body, whose arrays numba marks as not aliased, runs faster
        than the same loop on the calling thread, benchmarks/bench_core.py)."""
        for i in prange(arm_.shape[0]):
            csr = flush_subnormals_on()      # on the thread that runs the arm
            k = np.int64(i)     # the parallel body types i as uint64: one compile of both
            advance_one(k, 1, target, done, motion, method, P, arm_, S, tx, ty, vx, vy, left,
                        bias, weights, rand, cursor, stats, counts, episodes, hist, trace,
                        every)
            restore(csr)

    load_one, store_one, step_one = ONE['load_block'], ONE['store_block'], ONE['step_block']
    bias_one, distances_one, rates_one = ONE['bias_step'], ONE['distances'], ONE['rates_block']
    O_OBS, O_K1, O_CT = one.OBS, one.K1, one.CT
    ONE_SIZE, O_X, O_TX, O_TY, O_DU, O_BIAS = one.size, one.X, one.TX, one.TY, one.DU, one.BIAS
    KU1, KF1, KV1, KN1 = one.KU, one.KF, one.KV, one.KN

    NO_FORCE = (0.0,) * NQ

    @one_fam.entry
    def step(P1, method, arm_, S1, tx, ty, vx, vy, bias, weights, B, obs, R, k):
        """Step k of one arm (the nodes' stepper; 1-D arrays of one arm, ``B`` a block buffer
        of :attr:`Kernels.step_size`): obs <- (U, f, |v_arm|, nearest, following, limit
        contact, the hand (DIM, m), the joint speeds dq/dt (NQ, rad/s)) and R <- the
        distances R_i (m), at the start of the step (the hand and the joint speeds before the
        step's reflection off the limits: the arm kind's kinematics and rates at the stored
        state, what the nodes publish). Returns False, and leaves arm_, S1 and bias as they
        were, when the step would give non-finite numbers."""
        csr = flush_subnormals_on()
        n = tx.shape[0]
        one_row = (1, n)
        P2, a2, s2 = P1.reshape((1, P1.shape[0])), arm_.reshape((1, arm_.shape[0])), \
            S1.reshape((1, S1.shape[0]))
        tx2, ty2, vx2, vy2 = tx.reshape(one_row), ty.reshape(one_row), vx.reshape(one_row), \
            vy.reshape(one_row)
        b2, w2, left = bias.reshape(one_row), weights.reshape(one_row), np.zeros(one_row)
        stats = np.zeros((1, fl.N_STATS), np.int64)
        motion = np.full(1, FIXED, np.int64)    # the objects are the caller's: they rest
        noisy_x, noisy_v = load_one(B, 0, 1, n, method, motion, P2, a2, s2, tx2, ty2, vx2, vy2,
                                    left, b2, stats)
        p = load_p(P1, 0, 1)
        distances_one(B, n, 0, p, R, 0, 1)
        q0 = load_q(B, O_X, 1)
        kin = kinematics(q0, p)
        dq = arm_rates(q0, load_q(B, O_X + NQ, 1), 0.0, NO_FORCE, kin, p)
        for c in range(DIM):
            obs[STEP_OBS + c] = kin[c]
        for r in range(NQ):
            obs[STEP_OBS + DIM + r] = dq[r]
        step_one(B, n, method, k, noisy_x, noisy_v)
        U, f, speed, nearest = B[O_OBS], B[O_OBS + 1], B[O_OBS + 2], int(B[O_OBS + 3])
        follow = is_following(U, f, speed, p.E_t, p.v_tar_max)
        if HAS_BIAS:
            bias_one(B, 0, p, w2, 0, n, nearest, follow)
        ok = np.isfinite(U) and np.isfinite(f) and np.isfinite(speed)
        for r in range(NX):
            ok = ok and np.isfinite(B[O_X + r])
        for i in range(n):
            ok = ok and np.isfinite(B[O_BIAS + i])
        if ok:
            store_one(B, 0, 1, n, a2, s2, tx2, ty2, vx2, vy2, left, b2, stats)
        obs[0], obs[1], obs[2], obs[3], obs[4] = U, f, speed, nearest, follow
        obs[5] = B[O_CT]
        restore(csr)
        return ok

    @one_fam.entry
    def rhs(P1, arm_, S1, tx, ty, bias, out, ds):
        """The right-hand side at one state, for inspection: out <- :func:`rhs_fields`,
        ds <- the variant's state rates."""
        n = tx.shape[1]
        B = np.zeros(ONE_SIZE)
        z = np.zeros((1, n))
        load_one(B, 0, 1, n, 0, np.full(1, FIXED, np.int64), P1, arm_, S1, tx, ty, z, z, z, bias,
                 np.zeros((1, fl.N_STATS), np.int64))
        rates_one(B, n, O_X, O_TX, O_TY, O_K1, True)
        for r in range(2 * NQ):
            out[r] = B[O_K1 + r]
        out[2 * NQ], out[2 * NQ + 1] = B[O_K1 + KU1], B[O_K1 + KF1]
        for c in range(DIM):
            out[2 * NQ + 2 + c] = B[O_K1 + KV1 + c]
        out[2 * NQ + 2 + DIM] = B[O_K1 + KN1]
        for r in range(NQ):
            out[2 * NQ + 3 + DIM + r] = B[O_DU + r]
        for r in range(NS):
            ds[r] = B[O_K1 + 2 * NQ + r]

    return Kernels(variant=variant, arm=arm, code=code_name(variant, arm), fields=fields,
                   parameters=P, n_state=NS, reference=reference, fast=fast,
                   fast_serial=fast_serial, step=step, rhs=rhs, step_size=one.size)


def evaluate(params, arm, state, tx, ty, bias=None) -> dict:
    """The right-hand side at one state (arm = the joint positions, then their velocities;
    the variant's state; the objects at (tx, ty) with biases b_i): the rates, U, f, the hand
    velocity, the nearest object and the gradient of U, as a dict (:func:`rhs_fields` and
    ``'state_rates'``)."""
    kind = arms.of(params)
    k = build(params.variant_module, kind)
    n = len(tx)
    names = rhs_fields(kind)
    out, ds = np.zeros(len(names)), np.zeros(k.n_state)
    k.rhs(np.array([kernel_vector(params)]), np.asarray(arm, float).reshape(1, -1),
          np.asarray(state, float).reshape(1, -1), np.asarray(tx, float).reshape(1, n),
          np.asarray(ty, float).reshape(1, n),
          np.zeros((1, n)) if bias is None else np.asarray(bias, float).reshape(1, n), out, ds)
    res = dict(zip(names, (float(v) for v in out)))
    res['nearest'] = int(res['nearest'])
    res['state_rates'] = tuple(float(v) for v in ds)
    return res
