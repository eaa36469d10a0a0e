"""The model of Koglin, Sandor & Gros as small compiled functions (numba, no ROS).

Everything here is plain numpy-style scalar code compiled with numba; set NUMBA_DISABLE_JIT=1
to run it as ordinary Python. Units: lengths in m, angles in rad, time in s, energies in J
(the paper is dimensionless; we read its units as SI, docs/CHOICES.md).

State of one arm: ``arm = [alpha, beta, v_alpha, v_beta]`` and the dissipation state
``diss = [d0, d1]`` whose meaning depends on the variant:

============  ===========================  ==========================
variant       d0                           d1
============  ===========================  ==========================
ED  Eq. (6)   f0 (prefactor of f)          unused
TP  Eq. (7)   f  (the dissipation itself)  U_T (trailing potential)
AT  Eq. (8)   U_theta (adapting threshold) unused
DT  Eq. (10)  unused (f = f_0 constant)    unused; biases b_i separate
============  ===========================  ==========================

Model parameters travel as one float vector ``p`` indexed by the constants below.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# --- indices into the parameter vector p -----------------------------------------------------
L1, L2, U_M, E_T, MU, S_R, KAPPA_R, KAPPA_V, S_V, TAU_F, TAU_T, TAU_THETA, F_0, DT, \
    V_MAX, T_MAX, R_AREA, V_TAR_MAX, TAU_B_UP, TAU_B_DOWN, B_MAX = range(21)
N_P = 21

# --- codes ----------------------------------------------------------------------------------
ED, TP, AT, DT_VARIANT = 0, 1, 2, 3
VARIANT_CODE = {'ED': ED, 'TP': TP, 'AT': AT, 'DT': DT_VARIANT}
M_PV, M_CV, FIXED = 0, 1, 2
MOTION_CODE = {'M-PV': M_PV, 'M-CV': M_CV, 'fixed': FIXED}
EULER, RK4 = 0, 1
INTEGRATOR_CODE = {'euler': EULER, 'rk4': RK4}


def parameter_vector(params) -> np.ndarray:
    """Pack a validated :class:`~arm_selforg.core.params.Params` into the vector ``p``."""
    p = np.zeros(N_P)
    p[L1], p[L2] = params.l1, params.l2
    p[U_M], p[E_T], p[MU] = params.U_m, params.E_t, params.mu
    p[S_R], p[KAPPA_R] = params.s_R, params.kappa_R
    p[KAPPA_V], p[S_V] = params.kappa_v, params.s_v
    p[TAU_F], p[TAU_T], p[TAU_THETA], p[F_0] = params.tau_f, params.tau_T, params.tau_theta, \
        params.f_0
    p[DT] = params.dt
    p[V_MAX], p[T_MAX], p[R_AREA], p[V_TAR_MAX] = params.v_max, params.t_max, params.r_area, \
        params.v_tar_max
    p[TAU_B_UP], p[TAU_B_DOWN], p[B_MAX] = params.tau_b_up, params.tau_b_down, params.b_max
    return p


# --- Eqs. (1)-(2): kinematics -----------------------------------------------------------------
@njit(cache=True)
def hand_position(alpha, beta, l1, l2):
    """Hand position r = (r1, r2) in m, Eqs. (1)-(2)."""
    return (l1 * math.cos(alpha) - l2 * math.cos(beta - alpha),
            l1 * math.sin(alpha) + l2 * math.sin(beta - alpha))


@njit(cache=True)
def jacobian(alpha, beta, l1, l2):
    """dr/d(alpha, beta) as (dr1/da, dr2/da, dr1/db, dr2/db), m/rad."""
    s, c = math.sin(beta - alpha), math.cos(beta - alpha)
    return (-l1 * math.sin(alpha) - l2 * s, l1 * math.cos(alpha) - l2 * c, l2 * s, l2 * c)


# --- Eq. (4): squashing -----------------------------------------------------------------------
@njit(cache=True)
def squash(z, kappa, s):
    """T(z) = kappa tanh(z / s), Eq. (4)."""
    return kappa * math.tanh(z / s)


@njit(cache=True)
def tanhc(x):
    """tanh(x) / x, finite and exact at x = 0."""
    if abs(x) < 1e-4:
        return 1.0 - x * x / 3.0
    return math.tanh(x) / x


# --- Eq. (3): potential and its gradient ----------------------------------------------------
@njit(cache=True)
def potential_and_gradient(alpha, beta, tx, ty, bias, p, t2, pre):
    """U (J), dU/dalpha, dU/dbeta (J/rad), hand (x, y) and the nearest object index.

    ``tx, ty``: object positions (m); ``bias``: b_i of Eq. (10) (m, zeros for ED/TP/AT).
    ``t2``, ``pre``: scratch arrays of length n. The product over j != i is built from prefix
    and suffix products, so the gradient is exact with the hand exactly on an object.
    """
    n = tx.shape[0]
    l1, l2 = p[L1], p[L2]
    s_r, k_r = p[S_R], p[KAPPA_R]
    rx, ry = hand_position(alpha, beta, l1, l2)
    nearest = 0
    best = 1e300
    for i in range(n):
        dx, dy = rx - tx[i], ry - ty[i]
        d2 = dx * dx + dy * dy
        if d2 < best:
            best, nearest = d2, i
        t = k_r * math.tanh(math.sqrt(d2 + bias[i] * bias[i]) / s_r)
        t2[i] = t * t
    # pre[i] = prod_{j<i} T_j^2 ; suffix product accumulated in the second loop
    acc = 1.0
    for i in range(n):
        pre[i] = acc
        acc *= t2[i]
    u = p[U_M] * acc
    gx, gy = 0.0, 0.0
    suf = 1.0
    for i in range(n - 1, -1, -1):
        dx, dy = rx - tx[i], ry - ty[i]
        x = math.sqrt(dx * dx + dy * dy + bias[i] * bias[i]) / s_r
        th = math.tanh(x)
        # d(T_i^2)/dr = 2 kappa_R^2 sech^2(x) tanhc(x) / s_R^2 * (r - m_i)
        w = 2.0 * k_r * k_r * (1.0 - th * th) * tanhc(x) / (s_r * s_r) * pre[i] * suf
        gx += w * dx
        gy += w * dy
        suf *= t2[i]
    j = jacobian(alpha, beta, l1, l2)
    um = p[U_M]
    return u, um * (gx * j[0] + gy * j[1]), um * (gx * j[2] + gy * j[3]), rx, ry, nearest


# --- Eqs. (6)-(8): dissipation ------------------------------------------------------------
@njit(cache=True)
def dissipation(variant, d0, u, p):
    """The dissipation function f (1/s) for the current potential U (J)."""
    if variant == ED:
        return d0 * math.exp(-p[MU] * u)
    if variant == TP:
        return d0
    if variant == AT:
        return p[F_0] * (d0 - u) * math.exp(-p[MU] * u)
    return p[F_0]


@njit(cache=True)
def dissipation_rates(variant, d0, d1, u, p):
    """Time derivatives of the dissipation state (d0, d1)."""
    if variant == ED:
        return (p[E_T] - u) / p[TAU_F], 0.0
    if variant == TP:
        return (p[E_T] - d1) / p[TAU_F], (u - d1) / p[TAU_T]
    if variant == AT:
        return (p[E_T] - u) / p[TAU_THETA], 0.0
    return 0.0, 0.0


# --- Eq. (5): the arm as an adaptive mechanical system ----------------------------------------
@njit(cache=True)
def rates(variant, a, b, va, vb, d0, d1, tx, ty, bias, p, t2, pre):
    """Right-hand side of Eq. (5) for both angles plus the dissipation state.

    Returns (da, db, dva, dvb, dd0, dd1, U, f, vx, vy, nearest), where (vx, vy) is the hand
    velocity v_arm (m/s).
    """
    u, gu_a, gu_b, rx, ry, nearest = potential_and_gradient(a, b, tx, ty, bias, p, t2, pre)
    f = dissipation(variant, d0, u, p)
    ta = p[KAPPA_V] * math.tanh(va / p[S_V])
    tb = p[KAPPA_V] * math.tanh(vb / p[S_V])
    dd0, dd1 = dissipation_rates(variant, d0, d1, u, p)
    j = jacobian(a, b, p[L1], p[L2])
    vx = j[0] * ta + j[2] * tb
    vy = j[1] * ta + j[3] * tb
    return ta, tb, f * ta - gu_a, f * tb - gu_b, dd0, dd1, u, f, vx, vy, nearest


@njit(cache=True)
def step_arm(variant, method, arm, diss, tx, ty, vx_t, vy_t, bias, p, t2, pre, sx, sy):
    """Advance ``arm`` and ``diss`` in place by one step dt = p[DT].

    Objects are at (tx, ty) at the start of the step and move with (vx_t, vy_t); RK4's stages
    see them where that velocity puts them (sx, sy are scratch arrays). Returns the
    observables at the start of the step: (U, f, |v_arm|, nearest).
    """
    h = p[DT]
    a, b, va, vb, d0, d1 = arm[0], arm[1], arm[2], arm[3], diss[0], diss[1]
    k1 = rates(variant, a, b, va, vb, d0, d1, tx, ty, bias, p, t2, pre)
    u, f, speed, nearest = k1[6], k1[7], math.hypot(k1[8], k1[9]), k1[10]
    if method == EULER:
        arm[0] = a + h * k1[0]
        arm[1] = b + h * k1[1]
        arm[2] = va + h * k1[2]
        arm[3] = vb + h * k1[3]
        diss[0] = d0 + h * k1[4]
        diss[1] = d1 + h * k1[5]
        return u, f, speed, nearest
    n = tx.shape[0]
    for i in range(n):
        sx[i] = tx[i] + 0.5 * h * vx_t[i]
        sy[i] = ty[i] + 0.5 * h * vy_t[i]
    k2 = rates(variant, a + 0.5 * h * k1[0], b + 0.5 * h * k1[1], va + 0.5 * h * k1[2],
               vb + 0.5 * h * k1[3], d0 + 0.5 * h * k1[4], d1 + 0.5 * h * k1[5],
               sx, sy, bias, p, t2, pre)
    k3 = rates(variant, a + 0.5 * h * k2[0], b + 0.5 * h * k2[1], va + 0.5 * h * k2[2],
               vb + 0.5 * h * k2[3], d0 + 0.5 * h * k2[4], d1 + 0.5 * h * k2[5],
               sx, sy, bias, p, t2, pre)
    for i in range(n):
        sx[i] = tx[i] + h * vx_t[i]
        sy[i] = ty[i] + h * vy_t[i]
    k4 = rates(variant, a + h * k3[0], b + h * k3[1], va + h * k3[2], vb + h * k3[3],
               d0 + h * k3[4], d1 + h * k3[5], sx, sy, bias, p, t2, pre)
    w = h / 6.0
    arm[0] = a + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    arm[1] = b + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    arm[2] = va + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    arm[3] = vb + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    diss[0] = d0 + w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    diss[1] = d1 + w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])
    return u, f, speed, nearest


# --- Eq. (9): the following criterion -------------------------------------------------------
@njit(cache=True)
def is_following(u, f, speed, p):
    """Eq. (9): U < E_t, f < 0 and |v_arm| < v_tar_max."""
    return u < p[E_T] and f < 0.0 and speed < p[V_TAR_MAX]


# --- Eq. (10): distinguishable targets (our extension, docs/CHOICES.md) -----------------------
@njit(cache=True)
def step_bias(bias, weights, following, target, p):
    """Advance the biases b_i of Eq. (10) by one step (DT variant, docs/CHOICES.md).

    Object i *charges* while it is the object nearest to the hand (``target``) and either is
    followed (Eq. (9)) or is charging already (b_i above the latch b_max / 10):

        tau_b_up   db_i/dt = b_max w_i - b_i      (charging)
        tau_b_down db_i/dt = -b_i                  (otherwise)

    The latch matters: a growing b_i lifts U above E_t, which ends Eq. (9)'s following long
    before the well of object i is flat enough to let the arm go; without it b_i would stall
    there and the arm would stay on its first object for ever."""
    h = p[DT]
    latch = 0.1 * p[B_MAX]
    for i in range(bias.shape[0]):
        if i == target and (following or bias[i] > latch):
            bias[i] += h * (p[B_MAX] * weights[i] - bias[i]) / p[TAU_B_UP]
        else:
            bias[i] -= h * bias[i] / p[TAU_B_DOWN]
