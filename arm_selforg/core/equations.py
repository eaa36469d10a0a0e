"""The model of Koglin, Sandor & Gros, one scalar function per equation (compiled, no ROS).

Every path calls these: the per-arm loop and the SIMD lane loop of :mod:`.kernels` (hence the
ensemble engine and the experiments) and the nodes' stepper. They are inlined into their
callers (:func:`.jit.equation`) and use only the transcendentals of :mod:`.mathfn`, so every
path computes the same bits. The dissipation functions, Eqs. (6)-(8), are in
:mod:`.variants` (one module each); the arm's kinematics, Eqs. (1)-(2), in its arm kind
(:mod:`.arms`).

Units: lengths m, angles rad, time s, energies J (the paper is dimensionless; we read its
units as SI, docs/CHOICES.md). ``p`` is the parameter tuple of a kernel
(:func:`.params.kernel_fields`: the numeric parameters by their names, plus ``E_t``).
"""
from __future__ import annotations

from .jit import equation
from .mathfn import sincos, sqrt, tanh
from .names import M_CV, M_PV


# --- Eq. (4): the squashing function T --------------------------------------------------------
@equation
def squash(z, kappa, s):
    """T(z) = kappa tanh(z / s), Eq. (4)."""
    return kappa * tanh(z / s)


# --- Eq. (3), with the bias of Eq. (10): one object's well ----------------------------------
@equation
def well(d2, b, s_R, kappa_R):
    """Object i's factor of Eq. (3) and its slope.

    d2 = |r - m_i|^2 (m^2), b = b_i (m, Eq. (10); 0 for ED/TP/AT), R_i = sqrt(d2 + b^2).
    Returns (T^2(R_i), g) with g = d(T^2)/dR / R_i (1/m^2), so that
    d(T^2(R_i))/dr = g (r - m_i); finite and exact at R_i = 0 (tanh(x)/x -> 1)."""
    x = sqrt(d2 + b * b) / s_R
    th = tanh(x)
    t = kappa_R * th
    small = x < 1e-4
    tanhc = (1.0 - x * x / 3.0) if small else th / (1.0 if small else x)   # tanh(x) / x
    return t * t, 2.0 * kappa_R * kappa_R * (1.0 - th * th) * tanhc / (s_R * s_R)


@equation
def closer(d2, best, i, nearest):
    """The object nearest to the hand so far: (best squared distance, its index) after object
    i at squared distance d2 (ties keep the lower index)."""
    c = d2 < best
    return (d2 if c else best), (i if c else nearest)


@equation
def gradient_weight(g, prefix, suffix):
    """Object i's weight in Eq. (3)'s gradient, objects taken last to first:
    dU/dr = U_m sum_i w_i (r - m_i) with w_i = g_i prod_{j<i} T_j^2 prod_{j>i} T_j^2 (the
    prefix and the suffix product; they make it exact on an object)."""
    return g * prefix * suffix


@equation
def potential(U_m, product):
    """U = U_m prod_i T^2(R_i) (J), Eq. (3). Its gradient dU/dq = J^T dU/dr (J/rad) is
    summed by the kernels from :func:`gradient_weight` and the arm's Jacobian."""
    return U_m * product


# --- Eq. (5): the arm as an adaptive mechanical system --------------------------------------
@equation
def joint_rates(v, f, dU, kappa_v, s_v):
    """Eq. (5) for one joint: (dq/dt, dv/dt) = (T(v), f T(v) - dU/dq)."""
    t = squash(v, kappa_v, s_v)
    return t, f * t - dU


@equation
def norm(x, y):
    """sqrt(x^2 + y^2), the same operations on every path (libm's hypot is not)."""
    return sqrt(x * x + y * y)


# --- Eq. (9): the following criterion ---------------------------------------------------------
@equation
def is_following(U, f, v_arm, E_t, v_tar_max):
    """Eq. (9): U < E_t, f < 0 and |v_arm| < v_tar_max."""
    return U < E_t and f < 0.0 and v_arm < v_tar_max


@equation
def criterion_holds(U, f, v_arm, E_t, v_tar_max, band, held):
    """The following criterion of the metrics (docs/CHOICES.md, "Following criterion"):
    Eq. (9) with its thresholds E_t and v_tar_max widened by the factor (1 + band) while it
    held at the step before (``held``): hysteresis. band = 0 is Eq. (9) itself."""
    w = 1.0 + band if held else 1.0
    return is_following(U, f, v_arm, E_t * w, v_tar_max * w)


# --- the moving objects (section "Moving objects") --------------------------------------------
@equation
def move_object(x, y, vx, vy, left, h):
    """One step dt = h of an object in a straight line; the segment's remaining time is
    reduced by h. Returns (x, y, left, |m|): the caller reflects when |m| > r_area."""
    x1, y1 = x + h * vx, y + h * vy
    return x1, y1, left - h, sqrt(x1 * x1 + y1 * y1)


@equation
def reflect(x, y, vx, vy, r, r_area):
    """An object at (x, y), |m| = r > r_area, brought back into the disc: the velocity
    mirrored at the boundary normal, the position mirrored back inside. Returns (x, y, vx, vy)."""
    nx, ny = x / r, y / r
    vn = vx * nx + vy * ny
    back = 2.0 * r_area - r
    return nx * back, ny * back, vx - 2.0 * vn * nx, vy - 2.0 * vn * ny


@equation
def draw_segment(motion, v_max, t_max, u1, u2, u3):
    """A new segment from three uniform numbers in [0, 1): (vx, vy) (m/s) and its duration (s).

    M-PV: |v| = v_max u1, angle 2 pi u2; M-CV: each component v_max (2 u - 1); fixed: at rest.
    The duration is t_max u3 for both."""
    if motion == M_PV:
        s, c = sincos(6.283185307179586 * u2)
        return v_max * u1 * c, v_max * u1 * s, t_max * u3
    if motion == M_CV:
        return v_max * (2.0 * u1 - 1.0), v_max * (2.0 * u2 - 1.0), t_max * u3
    return 0.0, 0.0, t_max * u3
